//! Text for the terminal: the run summary table, the stability print-out and the loci
//! findings, and the backend comparison table. Numbers go through [`crate::text`].

use crate::analysis::compare::Comparison;
use crate::analysis::stability::{Analysis, Loci, Verdict};
use crate::mechanics::Exactness;
use crate::output::Summary;
use crate::report::labels::mechanism;
use crate::text::{fixed, list, num};
use std::fmt::Write;

/// Print each validity warning once on stderr (`squeal: warning: at t = ... s: ...`).
pub fn print_warnings(w: &[crate::analysis::validity::Warning]) {
    for w in w {
        eprintln!("squeal: warning: at t = {} s: {}", num(w.at_s, 6), w.message);
    }
}

/// A short table of a run's summary: cost, then mean/pp/min/max/in-contact per contact
/// and the contact-state fractions of each pad.
pub fn summary_table(s: &Summary) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{} [{}]: t_end = {} s, {} steps, {} RHS evaluations, {} s wall",
        s.scene,
        s.backend,
        num(s.t_end, 6),
        s.steps,
        s.rhs_evals,
        fixed(s.wall_s, 3)
    );
    let _ = writeln!(
        o,
        "{:<16} {:>8} {:>8} {:>8} {:>8} {:>10}",
        "contact", "mean", "pp", "min", "max", "in_contact"
    );
    for (name, c) in &s.contacts {
        let _ = writeln!(
            o,
            "{:<16} {:>8} {:>8} {:>8} {:>8} {:>10}",
            name,
            fixed(c.mean, 4),
            fixed(c.pp, 4),
            fixed(c.min, 4),
            fixed(c.max, 4),
            fixed(c.in_contact, 4)
        );
    }
    for (body, f) in &s.body_states {
        let _ = writeln!(
            o,
            "{body} states: both {}, leading only {}, trailing only {}, none {}",
            fixed(f.both, 4),
            fixed(f.leading_only, 4),
            fixed(f.trailing_only, 4),
            fixed(f.none, 4)
        );
    }
    o
}

/// The stability of one equilibrium: residual and contact forces, the modes, the verdict
/// and the accuracy of the linearisation.
pub fn stability(scene: &str, an: &Analysis) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{scene} at mu = {}: equilibrium residual {} P0, contact forces N/P0 [{}]",
        num(an.mu, 6),
        num(an.equilibrium_residual, 2),
        list(&an.contact_forces, 4)
    );
    let _ = writeln!(
        o,
        "{:>6} {:>14} {:>16} {:>14}",
        "mode", "frequency Hz", "growth 1/s", "damping ratio"
    );
    for (i, m) in an.modes.iter().enumerate() {
        let _ = writeln!(
            o,
            "{:>6} {:>14} {:>16} {:>14}",
            i + 1,
            fixed(m.frequency_hz, 3),
            num(m.growth_rate, 7),
            num(m.damping_ratio, 4)
        );
    }
    // The verdict, each claim beside its error bound (analysis::stability::spectrum).
    let bound = if an.growth_threshold.is_finite() {
        num(an.growth_threshold, 2)
    } else {
        "(none: first-order bound fails)".to_string()
    };
    match an.verdict {
        Verdict::Unstable => {
            let at = an
                .unstable_frequency_hz
                .map(|f| format!(" at {} Hz", fixed(f, 3)))
                .unwrap_or_default();
            let mech = an
                .mechanism
                .map(|m| format!(" ({})", mechanism(m)))
                .unwrap_or_default();
            let _ = writeln!(
                o,
                "UNSTABLE: growth rate {} 1/s (+- {bound}){at}{mech}",
                num(an.max_growth_rate, 7)
            );
        }
        Verdict::Stable => {
            let _ = writeln!(
                o,
                "stable: largest real part {} 1/s (+- {bound})",
                num(an.max_growth_rate, 7)
            );
        }
        Verdict::Neutral => {
            let _ = writeln!(
                o,
                "neutral: undamped, every mode on the imaginary axis (growth 0 exactly by the structure s^2 = eig(K)); no mode grows"
            );
        }
        Verdict::Unresolved => {
            let _ = writeln!(
                o,
                "UNRESOLVED: largest real part {} 1/s (+- {bound}): {}",
                num(an.max_growth_rate, 7),
                an.verdict_reason.as_deref().unwrap_or("")
            );
        }
    }
    for f in &an.friction {
        let _ = writeln!(
            o,
            "friction at {}: slip {} m/s, mu {}, dmu/dv {} s/m",
            f.contact,
            num(f.slip_speed, 6),
            num(f.mu, 6),
            num(f.dmu_dv, 4)
        );
    }
    let _ = writeln!(
        o,
        "Jacobian: {} (relative error {})",
        match an.jacobian {
            Exactness::Exact => "exact (dual numbers)",
            Exactness::FirstOrder => "exact (custom law partials)",
            Exactness::Estimated => "custom law by Richardson differences",
        },
        num(an.jacobian_rel_error, 2)
    );
    o
}

/// What the loci over mu found: the onset of instability, where the equilibrium is lost,
/// and how many mu values had no equilibrium.
pub fn loci(l: &Loci) -> String {
    let mut o = String::new();
    match &l.onset {
        Some(on) => {
            let merging = on
                .merging_modes_hz
                .map(|m| {
                    format!(
                        ", merging the modes at {} and {} Hz",
                        fixed(m[0], 2),
                        fixed(m[1], 2)
                    )
                })
                .unwrap_or_default();
            let _ = writeln!(
                o,
                "loci: first instability at critical mu = {} (+- {}), {} at {} Hz{merging}",
                num(on.critical_mu, 6),
                num(on.mu_tolerance, 2),
                on.mechanism.map_or("unclassified mechanism", mechanism),
                fixed(on.frequency_hz, 2)
            );
        }
        None if l.unstable_from_start => {
            let _ = writeln!(o, "loci: unstable from the first mu");
        }
        None => {
            let _ = writeln!(o, "loci: no mode coupling over the mu range");
        }
    }
    if let Some(e) = &l.equilibrium_lost {
        let (a, b) = distinct(e.last_mu_with, e.first_mu_without);
        let _ = writeln!(
            o,
            "loci: the friction equilibrium is lost between mu = {a} and {b}; lowest mode there {} Hz (growth {} 1/s)",
            num(e.lowest_frequency_hz, 5),
            num(e.growth_rate_there, 4)
        );
    }
    let bad = l.points.iter().filter(|p| p.error.is_some()).count();
    if bad > 0 {
        let _ = writeln!(
            o,
            "loci: {bad} mu values without an equilibrium (see stability.json)"
        );
    }
    o
}

/// `a` and `b` to 6 significant digits, or as many more (up to 17) as it takes to tell them
/// apart: a bisection bracket should not print as two equal numbers.
fn distinct(a: f64, b: f64) -> (String, String) {
    (6..=17)
        .map(|sig| (num(a, sig), num(b, sig)))
        .find(|(x, y)| x != y)
        .unwrap_or_else(|| (num(a, 17), num(b, 17)))
}

/// The backend comparison: settings, cost, and per contact the differences of the
/// normalised forces and how long the backends agree within the tolerance.
pub fn comparison(c: &Comparison) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{}: engine (dt {} s, springs {}, {} substep(s)) vs ode, {} samples over {} s, tolerance {}",
        c.scene,
        num(c.engine_dt, 6),
        c.engine_springs,
        c.engine_substeps,
        c.samples,
        num(c.t_end, 6),
        num(c.tolerance, 6)
    );
    let _ = writeln!(
        o,
        "wall time: ode {} s ({} steps), engine {} s ({} steps, {} us/step incl. output)",
        fixed(c.ode.wall_s, 3),
        c.ode.steps,
        fixed(c.engine.wall_s, 3),
        c.engine.steps,
        fixed(1e6 * c.engine.wall_s / c.engine.steps.max(1) as f64, 3)
    );
    let _ = writeln!(
        o,
        "{:<10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>12}",
        "contact", "max|d|", "rms", "mean ode", "d mean", "pp ode", "d pp", "agree until"
    );
    for d in &c.contacts {
        let _ = writeln!(
            o,
            "{:<10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>11}s",
            d.contact,
            num(d.max_abs, 4),
            num(d.rms, 4),
            fixed(d.mean_ode, 4),
            num(d.mean_diff, 3),
            fixed(d.pp_ode, 4),
            num(d.pp_diff, 3),
            fixed(d.agree_until, 5)
        );
    }
    if c.agree {
        let _ = writeln!(
            o,
            "the backends agree within {} over the whole span",
            num(c.tolerance, 6)
        );
    } else {
        let _ = writeln!(
            o,
            "the backends agree within {} up to t = {} s only (of {} s)",
            num(c.tolerance, 6),
            num(c.agree_until, 6),
            num(c.t_end, 6)
        );
    }
    o
}
