//! Axis ticks for the plots: round steps (1, 2, 5 x 10^k), labels with just the precision
//! the step needs (`1300`, not `1300.0`), and a tick at the end of a time span.

use crate::text::num;

/// About this many ticks per axis.
const TARGET_TICKS: f64 = 6.0;

/// A round step (1, 2, 2.5 or 5 x 10^k) giving about `TARGET_TICKS` ticks over `lo..hi`.
pub fn step(lo: f64, hi: f64) -> f64 {
    let span = (hi - lo).abs();
    if !(span > 0.0 && span.is_finite()) {
        return 1.0;
    }
    let raw = span / TARGET_TICKS;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p)
}

/// Tick positions: the multiples of [`step`] within `lo..hi`; with `end`, `hi` itself is
/// a tick too (replacing a multiple closer to it than a third of a step).
pub fn ticks(lo: f64, hi: f64, end: bool) -> Vec<f64> {
    let s = step(lo, hi);
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return vec![lo];
    }
    let first = (lo / s - 1e-9).ceil() as i64;
    let last = (hi / s + 1e-9).floor() as i64;
    let mut t: Vec<f64> = (first..=last).map(|k| k as f64 * s).collect();
    if end {
        while t.last().is_some_and(|&v| hi - v < s / 3.0) {
            t.pop();
        }
        t.push(hi);
    }
    t
}

/// A tick label: `v` with enough significant digits for `step`, and no more.
pub fn label(v: f64, step: f64) -> String {
    if v.abs() < 1e-9 * step.abs() {
        return "0".into();
    }
    let digits = (v.abs().log10().floor() - step.abs().log10().floor()) as i64 + 2;
    num(v, digits.clamp(1, 10) as usize)
}

/// A symmetric log scale: linear within +-`c`, logarithmic beyond, mapping +-`m` to +-1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SymLog {
    pub c: f64,
    pub m: f64,
}

impl SymLog {
    /// `v` on the scale, in [-1, 1].
    pub fn to_unit(&self, v: f64) -> f64 {
        (v.signum() * (1.0 + v.abs() / self.c).log10() / (1.0 + self.m / self.c).log10())
            .clamp(-1.0, 1.0)
    }

    /// The value at `u` in [-1, 1].
    pub fn from_unit(&self, u: f64) -> f64 {
        u.signum() * self.c * (10f64.powf(u.abs() * (1.0 + self.m / self.c).log10()) - 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_reach_the_span_end() {
        assert_eq!(
            ticks(0.0, 300.0, true),
            vec![0.0, 50.0, 100.0, 150.0, 200.0, 250.0, 300.0]
        );
        // 10.0 ms: the multiples of 2 end at 10, already the end.
        assert_eq!(ticks(0.0, 10.0, true).last(), Some(&10.0));
        let t = ticks(0.0, 9.7, true);
        assert_eq!(t.last(), Some(&9.7));
        assert!(t.windows(2).all(|w| w[1] - w[0] > 0.5), "{t:?}");
        assert_eq!(
            ticks(970.0, 1300.0, false),
            vec![1000.0, 1100.0, 1200.0, 1300.0]
        );
    }

    #[test]
    fn labels_carry_no_needless_decimals() {
        assert_eq!(label(1300.0, 50.0), "1300");
        assert_eq!(label(0.3 * 3.0, 0.1), "0.9");
        assert_eq!(label(0.0025, 0.0005), "0.0025");
        assert_eq!(label(1e-17, 0.1), "0");
        assert_eq!(label(972.5, 2.5), "972.5");
    }

    #[test]
    fn symlog_round_trips_and_is_odd() {
        let s = SymLog { c: 0.55, m: 550.0 };
        assert_eq!(s.to_unit(550.0), 1.0);
        assert_eq!(s.to_unit(0.0), 0.0);
        for v in [-300.0, -1.0, 0.01, 8.7, 550.0] {
            assert!((s.from_unit(s.to_unit(v)) - v).abs() < 1e-9 * (1.0 + v.abs()));
            assert!((s.to_unit(-v) + s.to_unit(v)).abs() < 1e-15);
        }
        // Case 4's 8.7 1/s stands well apart from zero next to 550 1/s.
        assert!(s.to_unit(8.7) > 0.35);
    }
}
