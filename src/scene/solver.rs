//! `[solver]` and `[engine]`: the run settings of both backends, with their defaults and the
//! bounds on the work a scene may ask for.

use super::checks::Checker;
use super::schema::{File, MethodKind, SpringModeKind};
use super::SceneError;
use super::{DEFAULT_ENGINE_DT, DEFAULT_OUTPUT_DT, DEFAULT_RTOL};
use super::{MAX_FIXED_STEPS, MAX_SAMPLES};
use crate::settings::{Atol, EngineSettings, Method, SolverSettings, SpringMode};

/// `[solver]` and `[engine]`, with the bounds on the work a scene may ask for.
pub(super) fn settings(
    ck: &Checker,
    f: &File,
    t_end: f64,
) -> Result<(SolverSettings, EngineSettings), SceneError> {
    let sv = &f.solver;
    let output_dt = ck.opt(&sv.output_dt, "solver.output_dt", DEFAULT_OUTPUT_DT, true)?;
    let rtol = ck.opt(&sv.rtol, "solver.rtol", DEFAULT_RTOL, true)?;
    let solver = SolverSettings {
        method: match sv.method {
            None => Method::for_tolerance(rtol),
            Some(MethodKind::Dopri5) => Method::Dopri5,
            Some(MethodKind::Dop853) => Method::Dop853,
            Some(MethodKind::Rk4) => Method::Rk4,
        },
        rtol,
        atol: match (&sv.atol, &sv.atol_scale) {
            (Some(_), Some(c)) => {
                return Err(ck.err(
                    c.span(),
                    "solver.atol_scale",
                    "give solver.atol (one absolute tolerance for every state) or \
                     solver.atol_scale (a factor on each state's natural size), not both"
                        .into(),
                ))
            }
            (Some(a), None) => Atol::Scalar(ck.positive(a, "solver.atol")?),
            (None, Some(c)) => Atol::Natural(ck.positive(c, "solver.atol_scale")?),
            (None, None) => Atol::Natural(rtol),
        },
        dt: ck.opt(&sv.dt, "solver.dt", 1e-7, true)?,
        max_steps: match &sv.max_steps {
            None => 50_000_000,
            Some(v) if *v.get_ref() > 0 => *v.get_ref() as u64,
            Some(v) => {
                return Err(ck.err(
                    v.span(),
                    "solver.max_steps",
                    format!("must be positive (got {})", v.get_ref()),
                ))
            }
        },
        output_dt,
    };
    let ev = &f.engine;
    let engine = EngineSettings {
        dt: ck.opt(&ev.dt, "engine.dt", DEFAULT_ENGINE_DT, true)?,
        springs: match ev.springs {
            None | Some(SpringModeKind::Force) => SpringMode::Force,
            Some(SpringModeKind::Joint) => SpringMode::Joint,
        },
        half_step_start: ev.half_step_start.unwrap_or(true),
        substeps: match &ev.substeps {
            None => 1,
            Some(v) if (1..=64).contains(v.get_ref()) => *v.get_ref() as usize,
            Some(v) => {
                return Err(ck.err(
                    v.span(),
                    "engine.substeps",
                    format!("must be between 1 and 64 (got {})", v.get_ref()),
                ))
            }
        },
        scheme: ev.scheme.unwrap_or_default(),
    };
    let out_span = || sv.output_dt.as_ref().map_or(0..0, |v| v.span());
    if output_dt > t_end {
        return Err(ck.err(
            out_span(),
            "solver.output_dt",
            format!("output step {output_dt:e} s exceeds t_end = {t_end:e} s"),
        ));
    }
    // Bounds on the work a scene may ask for, so a typo cannot start an endless run.
    let samples = t_end / output_dt;
    if samples > MAX_SAMPLES {
        return Err(ck.err(out_span(), "solver.output_dt", format!("{output_dt:e} s over t_end = {t_end:e} s gives {samples:.3e} output samples; at most {MAX_SAMPLES:e}")));
    }
    for (dt, key, span) in [
        (
            engine.dt,
            "engine.dt",
            ev.dt.as_ref().map_or(0..0, |v| v.span()),
        ),
        (
            solver.dt,
            "solver.dt",
            sv.dt.as_ref().map_or(0..0, |v| v.span()),
        ),
    ] {
        let steps = t_end / dt;
        if steps > MAX_FIXED_STEPS {
            return Err(ck.err(span, key, format!("{dt:e} s over t_end = {t_end:e} s gives {steps:.3e} steps; at most {MAX_FIXED_STEPS:e}")));
        }
    }
    Ok((solver, engine))
}
