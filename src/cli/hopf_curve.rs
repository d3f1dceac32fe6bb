//! `squeal hopf-curve SCENE --param KEY=FROM:TO:STEP --free KEY2 [--out DIR]`: the Hopf
//! point (or undamped coupling onset) in KEY2 followed as KEY steps over its grid; writes
//! hopf_curve.csv, hopf_curve.json and hopf_curve.svg.

use super::{start, Failure};
use crate::analysis::bifurcation::hopf_curve::{self, Curve, CurveProblem};
use crate::analysis::bifurcation::scene_value;
use crate::output::write_atomic;
use crate::scene::Scene;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// hopf_curve.json.
#[derive(Serialize)]
struct Report<'a> {
    scene: &'a str,
    scene_file: String,
    param: &'a str,
    free: &'a str,
    /// Where the search in the free key started at the first grid value.
    free_start: f64,
    grid: &'a [f64],
    /// How each point is found and what its tolerance means.
    method: &'static str,
    #[serde(flatten)]
    curve: &'a Curve,
}

const METHOD: &str = "at each value of param, the stability change in free nearest the value \
    predicted from the curve so far is bracketed (steps doubling outward) and located as a root: \
    of Re(s) of the tracked critical pair (kind crossing, a Hopf point) or, when the system is \
    undamped, of the discriminant of the pair that couples (kind coupling); free_tolerance bounds \
    the error (bracket plus the eigenvalue error over the slope). first_lyapunov: Kuznetsov's \
    eq. 3.20 in the shooting's scaled state (1/s per squared scale unit), by central differences \
    of the right-hand side (value, and error as the difference of two steps); > 0 subcritical, \
    < 0 supercritical.";

/// hopf_curve.csv: `KEY, KEY2, frequency_hz, first_lyapunov` (the keys as typed), then the
/// tolerance, kind, unstable side and Lyapunov error. Empty cells: not defined (a coupling
/// has no first Lyapunov coefficient).
fn csv(key: &str, free: &str, c: &Curve) -> String {
    let mut o = format!(
        "{key},{free},frequency_hz,first_lyapunov,{free}_tolerance,kind,unstable_for,first_lyapunov_error\n"
    );
    for p in &c.points {
        let (l, le) = p
            .first_lyapunov
            .map_or((String::new(), String::new()), |l| {
                (format!("{}", l.value), format!("{}", l.error))
            });
        o.push_str(&format!(
            "{},{},{},{l},{},{},{},{le}\n",
            p.param, p.free, p.frequency_hz, p.free_tolerance, p.kind, p.unstable_for
        ));
    }
    o
}

pub(super) fn hopf_curve(
    path: &Path,
    param: &str,
    free: &str,
    out: Option<PathBuf>,
    set: &[String],
) -> Result<(), Failure> {
    let (key, values) = super::param_grid(param)?;
    let free = free.trim();
    if free.is_empty() || free.contains('=') {
        return Err(Failure::argument("--free", "expected one scene key, e.g. friction.mu"));
    }
    if free == key {
        return Err(Failure::argument("--free", format!("`{free}` is also the stepped key")));
    }
    // Read, --set and lock first (the one start of every command).
    let super::Started {
        scene: base,
        src,
        overrides,
        dir,
    } = start(path, set, out, "-hopf-curve")?;
    let free_start = scene_value(&src, free).unwrap_or(0.0);
    // An unknown key or a bad value fails here, naming the key (exit 2).
    Scene::parse_with(&src, path, &[(key.to_string(), values[0])])?;
    Scene::parse_with(&src, path, &[(free.to_string(), free_start)])?;
    let problem = CurveProblem {
        src,
        path: path.to_path_buf(),
        key: key.to_string(),
        values,
        free: free.to_string(),
        free_start,
    };
    let t0 = std::time::Instant::now();
    let c = hopf_curve::curve(&problem);
    let wall = t0.elapsed().as_secs_f64();
    if c.points.is_empty() {
        return Err(Failure::NoCycle {
            path: path.to_path_buf(),
            reason: format!("no Hopf curve: {}", c.end),
        });
    }
    let report = Report {
        scene: &base.name,
        scene_file: path.display().to_string(),
        param: key,
        free,
        free_start,
        grid: &problem.values,
        method: METHOD,
        curve: &c,
    };
    let mut json = serde_json::to_string_pretty(&report).expect("hopf curve serialises");
    json.push('\n');
    let json = overrides.finish(json);
    write_atomic(&dir.file("hopf_curve.csv"), csv(key, free, &c).as_bytes())
        .map_err(Failure::write(&dir.dest("hopf_curve.csv")))?;
    write_atomic(&dir.file("hopf_curve.json"), json.as_bytes())
        .map_err(Failure::write(&dir.dest("hopf_curve.json")))?;
    let title = format!("{}: Hopf curve, {free} against {key}", base.name);
    crate::report::hopf_curve::figure(&dir.file("hopf_curve.svg"), &title, key, free, &c)?;
    let shown = dir.path().to_path_buf();
    dir.commit()?;
    println!(
        "{}: {} of {} values of {key} with an onset in {free}, in {wall:.2} s; {}",
        base.name,
        c.points.len(),
        problem.values.len(),
        if c.end == "completed" { "completed".to_string() } else { format!("ends: {}", c.end) }
    );
    for p in &c.points {
        let l = p.first_lyapunov.map_or(String::new(), |l| {
            format!(", l1 = {} (+- {})", crate::text::num(l.value, 4), crate::text::num(l.error, 2))
        });
        println!(
            "  {key} = {}: {free} = {} (+- {}), {}, {} Hz{l}",
            crate::text::num(p.param, 8),
            crate::text::num(p.free, 10),
            crate::text::num(p.free_tolerance, 2),
            p.kind,
            crate::text::num(p.frequency_hz, 6)
        );
    }
    for k in &c.kind_changes {
        println!("  note: {}", k.note);
    }
    println!("wrote {}", shown.display());
    Ok(())
}
