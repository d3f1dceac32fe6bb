//! What `squeal fit` can match, by the names scripts rely on: eigenvalue targets
//! (`growth_rate`, `frequency_hz` of the least stable mode, `mode[K].growth_rate`,
//! `mode[K].frequency_hz` by stability.json's order, 1-based as printed), Table-1 statistics
//! of a time run (`CONTACT.mean`, `CONTACT.pp`, `dominant_hz.CONTACT`) and the critical
//! friction coefficient (`critical_mu`).

use crate::analysis::sensitivity::Sensitivity;
use crate::analysis::spectrum::ForceBuffer;
use crate::analysis::Statistics;
use crate::Scene;

/// One quantity a fit can match.
#[derive(Clone, Debug, PartialEq)]
pub enum Quantity {
    /// Growth rate (1/s) of the least stable mode.
    GrowthRate,
    /// Frequency (Hz) of the least stable mode.
    FrequencyHz,
    /// Growth rate of mode K (0-based here; `mode[K]` is 1-based as printed).
    ModeGrowth(usize),
    ModeFrequency(usize),
    /// Mean N/P0 of a contact over the run.
    Mean(String),
    /// Peak-to-peak N/P0 of a contact over the run.
    Pp(String),
    /// Dominant frequency (Hz) of a contact's force spectrum.
    Dominant(String),
    /// Critical friction coefficient of the Coulomb loci ([`CRITICAL_MU_GRID`]).
    CriticalMu,
}

/// A target as given: `NAME=VALUE[+-SD]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Target {
    /// The name as typed.
    pub name: String,
    pub quantity: Quantity,
    pub value: f64,
    /// Standard deviation of the value, if given (residuals are then in SDs).
    pub sd: Option<f64>,
}

/// The mu grid of the `critical_mu` loci: 0 to 1 in steps of 0.02 (the onset is then
/// located between grid values as a root).
pub const CRITICAL_MU_GRID: (f64, f64, usize) = (0.0, 1.0, 51);

impl Target {
    /// Parse `NAME=VALUE[+-SD]`; the error says what is wrong and lists the names.
    pub fn parse(s: &str) -> Result<Target, String> {
        let (name, v) = s.split_once('=').ok_or("expected NAME=VALUE[+-SD]")?;
        let name = name.trim();
        let quantity = quantity(name)?;
        let (val, sd) = match v.split_once("+-") {
            Some((a, b)) => (a, Some(b)),
            None => (v, None),
        };
        let value: f64 = val.trim().parse().map_err(|_| format!("`{}` is not a number", val.trim()))?;
        if !value.is_finite() {
            return Err(format!("the value of `{name}` must be finite"));
        }
        let sd = match sd {
            None => None,
            Some(t) => {
                let x: f64 = t.trim().parse().map_err(|_| format!("SD `{}` is not a number", t.trim()))?;
                if !(x.is_finite() && x > 0.0) {
                    return Err(format!("the SD of `{name}` must be positive and finite"));
                }
                Some(x)
            }
        };
        Ok(Target {
            name: name.to_string(),
            quantity,
            value,
            sd,
        })
    }

    /// The residual's scale: the SD, else |value| (a relative residual), else 1.
    pub fn scale(&self) -> f64 {
        self.sd
            .unwrap_or(if self.value != 0.0 { self.value.abs() } else { 1.0 })
    }

    /// Whether the target is an eigenvalue quantity (exact derivatives).
    pub fn is_eigen(&self) -> bool {
        matches!(
            self.quantity,
            Quantity::GrowthRate | Quantity::FrequencyHz | Quantity::ModeGrowth(_) | Quantity::ModeFrequency(_)
        )
    }

    /// Whether the target comes from a time run (its derivative by differences of runs).
    pub fn needs_run(&self) -> bool {
        matches!(self.quantity, Quantity::Mean(_) | Quantity::Pp(_) | Quantity::Dominant(_))
    }
}

const NAMES: &str = "growth_rate, frequency_hz, mode[K].growth_rate, mode[K].frequency_hz, \
    CONTACT.mean, CONTACT.pp, dominant_hz.CONTACT, critical_mu";

fn quantity(name: &str) -> Result<Quantity, String> {
    let bad = || format!("unknown target `{name}` (targets: {NAMES})");
    Ok(match name {
        "growth_rate" => Quantity::GrowthRate,
        "frequency_hz" => Quantity::FrequencyHz,
        "critical_mu" => Quantity::CriticalMu,
        _ => {
            if let Some(rest) = name.strip_prefix("mode[") {
                let (k, field) = rest.split_once("].").ok_or_else(bad)?;
                let k: usize = k.parse().map_err(|_| bad())?;
                if k == 0 {
                    return Err(format!("`{name}`: modes are numbered from 1, as printed"));
                }
                match field {
                    "growth_rate" => Quantity::ModeGrowth(k - 1),
                    "frequency_hz" => Quantity::ModeFrequency(k - 1),
                    _ => return Err(bad()),
                }
            } else if let Some(c) = name.strip_prefix("dominant_hz.") {
                Quantity::Dominant(c.to_string())
            } else if let Some(c) = name.strip_suffix(".mean") {
                Quantity::Mean(c.to_string())
            } else if let Some(c) = name.strip_suffix(".pp") {
                Quantity::Pp(c.to_string())
            } else {
                return Err(bad());
            }
        }
    })
}

/// Check the targets against the scene: contacts named, mode indices present.
pub fn check(targets: &[Target], scene: &Scene, modes: usize) -> Result<(), String> {
    for t in targets {
        let contact = match &t.quantity {
            Quantity::Mean(c) | Quantity::Pp(c) | Quantity::Dominant(c) => Some(c),
            _ => None,
        };
        if let Some(c) = contact {
            if !scene.model.contacts.iter().any(|ct| &ct.name == c) {
                let names: Vec<&str> = scene.model.contacts.iter().map(|c| c.name.as_str()).collect();
                return Err(format!("`{}`: no contact `{c}` (contacts: {})", t.name, names.join(", ")));
            }
        }
        if let Quantity::ModeGrowth(k) | Quantity::ModeFrequency(k) = t.quantity {
            if k >= modes {
                return Err(format!("`{}`: the scene has {modes} modes", t.name));
            }
        }
    }
    Ok(())
}

/// An eigenvalue target's value and its derivatives by free key (in `sens.keys` order), or
/// why it has none; `None` for a target that is not an eigenvalue quantity.
pub fn eigen(t: &Target, sens: &Sensitivity) -> Option<Result<(f64, Vec<f64>), String>> {
    let (k, growth) = match t.quantity {
        Quantity::GrowthRate => (sens.least_stable, true),
        Quantity::FrequencyHz => (sens.least_stable, false),
        Quantity::ModeGrowth(k) => (k, true),
        Quantity::ModeFrequency(k) => (k, false),
        _ => return None,
    };
    let m = sens.modes.get(k)?;
    let value = if growth { m.growth_rate } else { m.frequency_hz };
    if let Some(why) = &m.undefined {
        return Some(Err(format!("`{}`: {why}", t.name)));
    }
    let d = m
        .d
        .iter()
        .map(|(_, d)| if growth { d.growth_rate } else { d.frequency_hz })
        .collect();
    Some(Ok((value, d)))
}

/// The Table-1 statistics of one ODE run of `scene`: `(contact, mean, pp, dominant Hz)`.
pub fn run_statistics(scene: &Scene) -> Result<Vec<(String, f64, f64, Option<f64>)>, String> {
    let mut stats = Statistics::new(&scene.model, 0.0);
    let mut buf = ForceBuffer::for_scene(&scene, 0.0);
    crate::simulate(scene, crate::Backend::Ode, &mut (&mut stats, &mut buf))
        .map_err(|e| format!("time run: {e}"))?;
    let dom = buf.dominant();
    Ok(stats
        .contacts()
        .into_iter()
        .zip(dom)
        .map(|((name, c), (_, d))| (name, c.mean, c.pp, d.dominant_hz))
        .collect())
}

/// A time-run target's value from `stats` ([`run_statistics`]).
pub fn from_run(t: &Target, stats: &[(String, f64, f64, Option<f64>)]) -> Result<f64, String> {
    let (c, which) = match &t.quantity {
        Quantity::Mean(c) => (c, 0),
        Quantity::Pp(c) => (c, 1),
        Quantity::Dominant(c) => (c, 2),
        _ => return Err(format!("`{}` is not a time-run target", t.name)),
    };
    let row = stats
        .iter()
        .find(|r| &r.0 == c)
        .ok_or_else(|| format!("`{}`: no contact `{c}`", t.name))?;
    match which {
        0 => Ok(row.1),
        1 => Ok(row.2),
        _ => row
            .3
            .ok_or_else(|| format!("`{}`: the force does not oscillate (no dominant frequency)", t.name)),
    }
}

/// The critical mu of `scene`'s model over [`CRITICAL_MU_GRID`] (Coulomb friction).
pub fn critical_mu(scene: &Scene) -> Result<f64, String> {
    let (a, b, n) = CRITICAL_MU_GRID;
    let mus: Vec<f64> = (0..n).map(|i| a + (b - a) * i as f64 / (n - 1) as f64).collect();
    let l = crate::analysis::stability::loci(&scene.model, &mus);
    l.onset
        .map(|o| o.critical_mu)
        .ok_or_else(|| format!("no onset of instability for mu in [{a}, {b}]"))
}
