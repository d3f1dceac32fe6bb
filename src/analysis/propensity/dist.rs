//! The distributions a propensity study draws scene keys from, parsed from
//! `uniform:A:B`, `normal:MEAN:SD`, `lognormal:MEAN:SD` and `triangular:A:MODE:B`.

use rand::Rng;
use rand_distr::{Distribution, LogNormal, Normal, Triangular, Uniform};
use serde::{Deserialize, Serialize};

/// A distribution of one scene key's value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Dist {
    /// Uniform on [a, b), a < b.
    Uniform { a: f64, b: f64 },
    /// Normal (Gaussian) of this mean and standard deviation (sd > 0).
    Normal { mean: f64, sd: f64 },
    /// Log-normal whose *variable* (not its log) has this mean and standard deviation
    /// (mean > 0, sd > 0): ln X ~ N(m, s^2) with s^2 = ln(1 + (sd/mean)^2) and
    /// m = ln(mean) - s^2 / 2.
    Lognormal { mean: f64, sd: f64 },
    /// Triangular on [a, b] with its peak at `mode` (a < b, a <= mode <= b).
    Triangular { a: f64, mode: f64, b: f64 },
}

impl Dist {
    /// Parse `uniform:A:B`, `normal:MEAN:SD`, `lognormal:MEAN:SD` or `triangular:A:MODE:B`
    /// (numbers finite, SD > 0, A < B, A <= MODE <= B, a log-normal's MEAN > 0).
    pub fn parse(s: &str) -> Result<Dist, String> {
        let mut parts = s.trim().split(':');
        let kind = parts.next().unwrap_or_default().trim().to_ascii_lowercase();
        let nums: Vec<&str> = parts.collect();
        let want = match kind.as_str() {
            "uniform" | "normal" | "lognormal" => 2,
            "triangular" => 3,
            _ => {
                return Err(format!(
                    "`{kind}` is not a distribution: uniform:A:B, normal:MEAN:SD, \
                     lognormal:MEAN:SD or triangular:A:MODE:B"
                ))
            }
        };
        if nums.len() != want {
            return Err(format!("{kind} takes {want} numbers, got {}", nums.len()));
        }
        let mut v = Vec::with_capacity(want);
        for n in nums {
            let x: f64 = n
                .trim()
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| format!("`{}` is not a finite number", n.trim()))?;
            v.push(x);
        }
        let d = match kind.as_str() {
            "uniform" => Dist::Uniform { a: v[0], b: v[1] },
            "normal" => Dist::Normal { mean: v[0], sd: v[1] },
            "lognormal" => Dist::Lognormal { mean: v[0], sd: v[1] },
            _ => Dist::Triangular { a: v[0], mode: v[1], b: v[2] },
        };
        d.check()?;
        Ok(d)
    }

    fn check(&self) -> Result<(), String> {
        match *self {
            Dist::Uniform { a, b } if a >= b => Err(format!("uniform needs A < B (got {a} and {b})")),
            Dist::Normal { sd, .. } | Dist::Lognormal { sd, .. } if sd <= 0.0 => {
                Err(format!("the standard deviation must be > 0 (got {sd})"))
            }
            Dist::Lognormal { mean, .. } if mean <= 0.0 => Err(format!(
                "a log-normal variable is positive: its MEAN must be > 0 (got {mean})"
            )),
            Dist::Triangular { a, b, .. } if a >= b => {
                Err(format!("triangular needs A < B (got {a} and {b})"))
            }
            Dist::Triangular { a, mode, b } if !(a..=b).contains(&mode) => Err(format!(
                "triangular needs A <= MODE <= B (got {a}, {mode}, {b})"
            )),
            _ => Ok(()),
        }
    }

    /// The distribution's mean (the value the scene is checked at before any draw).
    pub fn mean(&self) -> f64 {
        match *self {
            Dist::Uniform { a, b } => 0.5 * (a + b),
            Dist::Normal { mean, .. } | Dist::Lognormal { mean, .. } => mean,
            Dist::Triangular { a, mode, b } => (a + mode + b) / 3.0,
        }
    }

    /// The (mu, sigma) of ln X for a log-normal of the variable's `mean` and `sd`.
    pub fn log_params(mean: f64, sd: f64) -> (f64, f64) {
        let s2 = (sd / mean).powi(2).ln_1p();
        (mean.ln() - 0.5 * s2, s2.sqrt())
    }

    /// One value drawn with `rng`.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        // The constructors cannot fail: `check` ran at parse time.
        match *self {
            Dist::Uniform { a, b } => Uniform::new(a, b).expect("a < b").sample(rng),
            Dist::Normal { mean, sd } => Normal::new(mean, sd).expect("sd > 0").sample(rng),
            Dist::Lognormal { mean, sd } => {
                let (m, s) = Dist::log_params(mean, sd);
                LogNormal::new(m, s).expect("sigma > 0").sample(rng)
            }
            Dist::Triangular { a, mode, b } => {
                Triangular::new(a, b, mode).expect("a <= mode <= b").sample(rng)
            }
        }
    }
}

impl std::fmt::Display for Dist {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Dist::Uniform { a, b } => write!(f, "uniform:{a}:{b}"),
            Dist::Normal { mean, sd } => write!(f, "normal:{mean}:{sd}"),
            Dist::Lognormal { mean, sd } => write!(f, "lognormal:{mean}:{sd}"),
            Dist::Triangular { a, mode, b } => write!(f, "triangular:{a}:{mode}:{b}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn parses_and_refuses() {
        assert_eq!(Dist::parse("uniform:0.1:0.2"), Ok(Dist::Uniform { a: 0.1, b: 0.2 }));
        assert_eq!(
            Dist::parse("triangular:1:2:3"),
            Ok(Dist::Triangular { a: 1.0, mode: 2.0, b: 3.0 })
        );
        for bad in [
            "uniform:0.2:0.1",
            "normal:1:0",
            "normal:1:-1",
            "lognormal:-1:1",
            "triangular:1:4:3",
            "triangular:3:3:3",
            "uniform:0.1",
            "uniform:a:1",
            "uniform:0:inf",
            "beta:1:2",
        ] {
            assert!(Dist::parse(bad).is_err(), "{bad}");
        }
    }

    /// The log-normal's MEAN:SD are those of the variable: the sample mean and standard
    /// deviation of 2e5 draws agree within 5 standard errors.
    #[test]
    fn lognormal_mean_and_sd_are_the_variables() {
        let d = Dist::Lognormal { mean: 2.0, sd: 0.8 };
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(7);
        let n = 200_000;
        let x: Vec<f64> = (0..n).map(|_| d.sample(&mut rng)).collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        assert!((mean - 2.0).abs() < 5.0 * 0.8 / (n as f64).sqrt(), "mean {mean}");
        assert!((var.sqrt() - 0.8).abs() < 0.01, "sd {}", var.sqrt());
        assert!(x.iter().all(|v| *v > 0.0));
    }
}
