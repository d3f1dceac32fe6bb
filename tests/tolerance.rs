//! Absolute tolerances per component (src/mechanics/tolerance.rs): the natural sizes, and the
//! rounding floor, checked against what the integrator does on case 3 of the paper: above
//! the floor a tighter atol buys accuracy or costs nothing; below it, it costs evaluations
//! and buys no accuracy.

use squeal::mechanics::tolerance::{natural_sizes, rounding_floor};
use squeal::settings::{Atol, Method};
use squeal::{Backend, Observer, Scene, Simulation};
use std::path::Path;

/// Case 3 with `method`, `rtol` and `atol`.
fn case3(method: Method, rtol: f64, atol: Atol) -> Scene {
    let path = format!("{}/scenes/paper/case3.toml", env!("CARGO_MANIFEST_DIR"));
    let mut s = Scene::load(Path::new(&path)).unwrap();
    s.solver.method = method;
    s.solver.rtol = rtol;
    s.solver.atol = atol;
    s
}

/// Every sample's contact forces (N/P0), flattened.
#[derive(Default)]
struct Forces(Vec<f64>);

impl Observer for Forces {
    fn sample(&mut self, _t: f64, _state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        self.0.extend_from_slice(forces);
        Ok(())
    }
}

fn run(s: &Scene) -> (Vec<f64>, u64) {
    let mut f = Forces::default();
    let st = squeal::simulate(s, Backend::Ode, &mut f).unwrap();
    (f.0, st.rhs_evals)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn start(s: &Scene) -> Vec<f64> {
    Simulation::new(&s.model).initial_state().unwrap()
}

#[test]
fn natural_sizes_follow_the_compression_and_the_highest_frequency() {
    let s = case3(Method::Dop853, 1e-9, Atol::Natural(1e-9));
    let y0 = start(&s);
    let n = natural_sizes(&s.model, &y0);
    let d0 = s.model.pretension / s.model.contacts[0].spring.k;
    let w = s.model.bodies[0].half_width;
    assert_eq!(n[0], d0);
    assert_eq!(n[1], d0);
    assert_eq!(n[2], d0 / w);
    let omega = squeal::mechanics::limits::highest_frequency(&s.model, &y0, true);
    assert!(omega > 1e3, "omega {omega}");
    assert_eq!(n[3], d0 * omega);
    assert_eq!(n[5], d0 / w * omega);
}

/// The floor against the integrator (DOP853, rtol 1e-9, scalar atol from 100 times the
/// smallest velocity floor down to a hundredth of it). Above the floor a tighter atol buys
/// accuracy; below it, it costs evaluations and buys almost none.
#[test]
fn below_the_rounding_floor_a_tighter_atol_only_costs() {
    let rtol = 1e-9;
    let s = case3(Method::Dop853, rtol, Atol::Natural(rtol));
    let y0 = start(&s);
    let floor = rounding_floor(&s.model, &y0, rtol, 8.0);
    let vfloor = floor[3..6].iter().copied().fold(f64::INFINITY, f64::min);
    let (reference, _) = run(&case3(Method::Dop853, 1e-13, Atol::Natural(1e-13)));
    let mut rows = Vec::new();
    for a in [1e2, 1e1, 1.0, 1e-1, 1e-2] {
        let (f, evals) = run(&case3(Method::Dop853, rtol, Atol::Scalar(a * vfloor)));
        rows.push((a * vfloor, evals as f64, max_diff(&f, &reference)));
    }
    eprintln!("case 3, DOP853, rtol {rtol:e}: floors {floor:?}");
    for (a, e, err) in &rows {
        eprintln!("  scalar atol {a:.2e}: {e} evaluations, max |F - F_ref| {err:.2e} P0");
    }
    let (high, at, low) = (rows[0], rows[2], rows[4]);
    // Down to the floor: the error falls faster than the cost grows.
    let gain_above = (high.2 / at.2) / (at.1 / high.1);
    // Below it: the cost grows more than the error falls.
    let gain_below = (at.2 / low.2) / (low.1 / at.1);
    eprintln!("  accuracy per cost: above the floor {gain_above:.2}, below {gain_below:.2}");
    assert!(gain_above > 1.0, "above the floor: {gain_above}");
    assert!(gain_below < 0.7, "below the floor: {gain_below}");
    assert!(low.1 > 1.5 * at.1, "{} vs {} evaluations", low.1, at.1);
}

/// Per-component tolerances against the scalar at equal work: DOP853 with the natural
/// sizes at rtol 1e-10 takes fewer evaluations than the scalar atol = 1e-3 rtol at
/// rtol 1e-9, for a smaller error.
#[test]
fn per_component_atol_is_no_worse_at_equal_work() {
    let (reference, _) = run(&case3(Method::Dop853, 1e-13, Atol::Natural(1e-13)));
    let (fn_, en) = run(&case3(Method::Dop853, 1e-10, Atol::Natural(1e-10)));
    let (fs, es) = run(&case3(Method::Dop853, 1e-9, Atol::Scalar(1e-12)));
    let (errn, errs) = (max_diff(&fn_, &reference), max_diff(&fs, &reference));
    eprintln!("natural rtol 1e-10: {en} evaluations, {errn:.2e} P0; scalar: {es}, {errs:.2e} P0");
    assert!(en <= es && errn <= errs, "{en} {errn:e} vs {es} {errs:e}");
}

#[test]
#[ignore = "measurement: the work-precision table of docs/peers.md"]
fn work_precision_table() {
    let (reference, _) = run(&case3(Method::Dop853, 1e-13, Atol::Natural(1e-13)));
    for m in [Method::Dopri5, Method::Dop853] {
        for k in 6..=12 {
            let rtol = 10f64.powi(-k);
            for atol in [Atol::Natural(rtol), Atol::Scalar(rtol * 1e-3)] {
                let s = case3(m, rtol, atol);
                let t0 = std::time::Instant::now();
                let (f, evals) = run(&s);
                let dt = t0.elapsed().as_secs_f64();
                eprintln!(
                    "| {m:?} | {rtol:.0e} | {atol:?} | {evals} | {:.2e} | {:.3} |",
                    max_diff(&f, &reference),
                    dt * 1e3
                );
            }
        }
    }
}

/// The two ways of giving atol exclude each other, and the factor is bounded as the scalar is.
#[test]
fn atol_and_atol_scale_are_checked() {
    let path = format!("{}/scenes/paper/case3.toml", env!("CARGO_MANIFEST_DIR"));
    let src = std::fs::read_to_string(&path).unwrap();
    let parse = |ov: &[(&str, f64)]| {
        let ov: Vec<(String, f64)> = ov.iter().map(|(k, v)| (k.to_string(), *v)).collect();
        Scene::parse_with(&src, Path::new(&path), &ov)
    };
    let both = parse(&[("solver.atol", 1e-13), ("solver.atol_scale", 1e-9)]).err().unwrap();
    assert!(both.to_string().contains("solver.atol_scale") && both.to_string().contains("not both"), "{both}");
    assert_eq!(parse(&[]).unwrap().solver.atol, Atol::Natural(1e-10), "the default: rtol");
    assert_eq!(parse(&[("solver.atol", 1e-13)]).unwrap().solver.atol, Atol::Scalar(1e-13));
    let loose = parse(&[("solver.atol_scale", 0.5)]).unwrap();
    let e = squeal::simulation::check_scene(&loose, &[Backend::Ode]).err().unwrap().to_string();
    assert!(e.contains("atol_scale") && e.contains("0.01"), "{e}");
}

/// `run`'s warning: a scalar atol below some state's floor names those states and floors;
/// one above every floor, and the per-state tolerances, give none.
#[test]
fn a_scalar_atol_below_the_floor_is_warned_about() {
    use squeal::mechanics::tolerance::floor_warning;
    let tight = case3(Method::Dopri5, 1e-10, Atol::Scalar(1e-17));
    let y0 = start(&tight);
    let w = floor_warning(&tight.model, &y0, &tight.solver).expect("a warning");
    assert!(w.contains("`pad.vx`") && w.contains("rounding floor"), "{w}");
    assert!(!w.contains("`pad.x`"), "positions' floors are far below 1e-17 m: {w}");
    let fine = case3(Method::Dopri5, 1e-10, Atol::Scalar(1e-10));
    assert_eq!(floor_warning(&fine.model, &y0, &fine.solver), None);
    let natural = case3(Method::Dopri5, 1e-10, Atol::Natural(1e-10));
    assert_eq!(floor_warning(&natural.model, &y0, &natural.solver), None);
}
