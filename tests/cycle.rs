//! Periodic orbits by shooting: Van der Pol's limit cycle (a reference problem with a
//! published period), and the damped case-4 pad whose squeal cycle a long transient reaches.

mod common;

use nalgebra::{DMatrix, SVector};
use squeal::analysis::cycle::{self, floquet, shoot, Flow, ShootOptions};
use squeal::ode::{Dop853, Options, Stepper};

/// Van der Pol's period at mu = 1 (Hairer, Norsett & Wanner; Strogatz quotes 6.6633).
const VDP_PERIOD: f64 = 6.663_286_859_323_1;
const MU: f64 = 1.0;

fn vdp(y: &[f64]) -> [f64; 2] {
    [y[1], MU * (1.0 - y[0] * y[0]) * y[1] - y[0]]
}

/// Integrate `f` from `y0` to `t` with DOP853 at `rtol`.
fn integrate<const N: usize>(
    f: impl Fn(&SVector<f64, N>) -> SVector<f64, N>,
    y0: SVector<f64, N>,
    t: f64,
    rtol: f64,
) -> Result<SVector<f64, N>, String> {
    let opts = Options {
        rtol,
        atol: rtol,
        ..Options::default()
    };
    let mut st = Dop853::new(0.0, y0, opts);
    let mut g = |_t: f64, y: &SVector<f64, N>| f(y);
    while st.t() < t {
        st.step(&mut g, t).map_err(|e| format!("{e:?}"))?;
    }
    Ok(*st.y())
}

/// A start near the cycle and its period guess: the return time to the section v = 0
/// through (2.1, 0), from samples of the trajectory 0.01 apart.
fn guess(f: &mut VanDerPol) -> (Vec<f64>, f64) {
    let y0 = vec![2.1, 0.0];
    let samples: Vec<(f64, Vec<f64>)> = (0..=1000)
        .map(|k| {
            let t = 0.01 * k as f64;
            (
                t,
                if k == 0 {
                    y0.clone()
                } else {
                    f.flow(&y0, t).unwrap()
                },
            )
        })
        .collect();
    let t = cycle::return_time(&samples, &y0, &vdp(&y0)).unwrap();
    assert!((t - VDP_PERIOD).abs() < 0.5, "return time {t}");
    (y0, t)
}

/// Van der Pol's flow; with `variational`, the monodromy from its variational equations.
struct VanDerPol {
    variational: bool,
    rtol: f64,
}

impl Flow for VanDerPol {
    fn dim(&self) -> usize {
        2
    }
    fn field(&mut self, y: &[f64]) -> Result<Vec<f64>, String> {
        Ok(vdp(y).to_vec())
    }
    fn flow(&mut self, y0: &[f64], t: f64) -> Result<Vec<f64>, String> {
        let f = |y: &SVector<f64, 2>| SVector::<f64, 2>::from(vdp(y.as_slice()));
        let y = integrate(f, SVector::<f64, 2>::from_column_slice(y0), t, self.rtol)?;
        Ok(y.as_slice().to_vec())
    }
    fn flow_with_jacobian(
        &mut self,
        y0: &[f64],
        t: f64,
    ) -> Option<Result<(Vec<f64>, DMatrix<f64>), String>> {
        if !self.variational {
            return None;
        }
        // State (x, v, Phi column-major): dPhi/dt = J(x, v) Phi.
        let f = |z: &SVector<f64, 6>| {
            let (x, v) = (z[0], z[1]);
            let j = [[0.0, 1.0], [-2.0 * MU * x * v - 1.0, MU * (1.0 - x * x)]];
            let d = vdp(&[x, v]);
            let mut out = SVector::<f64, 6>::zeros();
            out[0] = d[0];
            out[1] = d[1];
            for c in 0..2 {
                for r in 0..2 {
                    out[2 + 2 * c + r] = j[r][0] * z[2 + 2 * c] + j[r][1] * z[3 + 2 * c];
                }
            }
            out
        };
        let z0 = SVector::<f64, 6>::from_column_slice(&[y0[0], y0[1], 1.0, 0.0, 0.0, 1.0]);
        Some(integrate(f, z0, t, self.rtol).map(|z| {
            (
                vec![z[0], z[1]],
                DMatrix::from_column_slice(2, 2, &z.as_slice()[2..]),
            )
        }))
    }
    fn scale(&self) -> Vec<f64> {
        vec![1.0, 1.0]
    }
}

/// The Van der Pol cycle by shooting (monodromy from the variational equations or from
/// differences of the flow): its period within 1e-9 of the reference and its trivial
/// multiplier within 1e-8 of 1, both asserted, with the orbit and its multipliers.
fn van_der_pol_cycle(variational: bool) -> (cycle::Orbit, cycle::Floquet) {
    let mut f = VanDerPol {
        variational,
        rtol: 1e-13,
    };
    // Start off the cycle (it crosses v = 0 at x = 2.0086) at the trajectory's return time.
    let (y0, t0) = guess(&mut f);
    let orbit = shoot(&mut f, &y0, t0, &ShootOptions::default()).unwrap();
    let fl = floquet(&orbit.monodromy).unwrap();
    assert!(
        (orbit.period - VDP_PERIOD).abs() < 1e-9,
        "period {} vs {VDP_PERIOD} ({orbit:?})",
        orbit.period
    );
    assert!(
        fl.trivial_error < 1e-8,
        "trivial multiplier off by {}",
        fl.trivial_error
    );
    eprintln!(
        "Van der Pol, {}: period error {:.2e}, |trivial - 1| = {:.2e}",
        if variational { "variational" } else { "differences" },
        orbit.period - VDP_PERIOD,
        fl.trivial_error
    );
    (orbit, fl)
}

#[test]
fn van_der_pol_period_and_trivial_multiplier_by_variational_equations() {
    let (orbit, fl) = van_der_pol_cycle(true);
    // The other multiplier is exp(integral of the divergence mu (1 - x^2) over a period):
    // the cycle attracts, and det M equals it (Liouville), so it is positive and < 1.
    let other = fl.multipliers[1 - fl.trivial];
    let det = orbit.monodromy.determinant();
    eprintln!("Van der Pol, variational: other multiplier {:.6e}", other.re);
    assert!(fl.stable && other.im == 0.0 && other.re > 0.0 && other.re < 1e-2);
    assert!((other.re - det).abs() < 1e-8 * det.abs().max(1e-12) + 1e-12);
}

#[test]
fn van_der_pol_by_finite_differences_of_the_flow() {
    let (_, fl) = van_der_pol_cycle(false);
    assert!(fl.stable);
}

#[test]
fn a_point_is_not_a_cycle() {
    // Started at the equilibrium (0, 0) the field vanishes: no section, a clear error.
    let mut f = VanDerPol {
        variational: true,
        rtol: 1e-12,
    };
    let e = shoot(&mut f, &[0.0, 0.0], 6.0, &ShootOptions::default()).unwrap_err();
    assert!(matches!(e, cycle::ShootError::Singular), "{e}");
    // Started with half the period, Newton slides towards the equilibrium: it is refused
    // (as a point, a singular Newton matrix at it, or a residual that never falls below
    // the tolerance relative to the shrinking orbit's size), never returned as a cycle.
    let e = shoot(
        &mut f,
        &[2.1, 0.0],
        0.5 * VDP_PERIOD,
        &ShootOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            cycle::ShootError::Point { .. }
                | cycle::ShootError::NoConvergence { .. }
                | cycle::ShootError::Singular
        ),
        "{e}"
    );
}

/// Range (max - min) of each contact force over the samples with t >= `from`.
struct Window {
    from: f64,
    min: Vec<f64>,
    max: Vec<f64>,
}

impl squeal::Observer for Window {
    fn sample(&mut self, t: f64, _: &[f64], f: &[f64]) -> std::io::Result<()> {
        if t >= self.from {
            for (j, v) in f.iter().enumerate() {
                self.min[j] = self.min[j].min(*v);
                self.max[j] = self.max[j].max(*v);
            }
        }
        Ok(())
    }
}

#[test]
fn a_long_transient_settles_to_the_cycle_amplitude() {
    let scene = squeal::Scene::load(&common::scene_path("cycle/case4-c30.toml")).unwrap();
    let s = squeal::simulation::scene_settings(&scene);
    // The cycle from a 1.5 s transient, then a 4 s run from the start, its last 50 periods.
    let c = cycle::find_cycle(&scene.model, &s, 1.5).unwrap();
    assert!(c.floquet.stable, "{:?}", c.floquet);
    assert!(c.floquet.trivial_error < 1e-5, "{:?}", c.floquet);
    let t_end = 4.0;
    let mut long = s.clone();
    long.t_end = t_end;
    let nc = scene.model.contacts.len();
    let mut w = Window {
        from: t_end - 50.0 * c.orbit.period,
        min: vec![f64::INFINITY; nc],
        max: vec![f64::NEG_INFINITY; nc],
    };
    squeal::Simulation::new(&scene.model)
        .settings(long)
        .run(squeal::Backend::Ode, &mut w)
        .unwrap();
    for (j, (name, st)) in c.stats.contacts.iter().enumerate() {
        let pp = w.max[j] - w.min[j];
        eprintln!(
            "{name}: transient pp {pp:.6} vs cycle pp {:.6} (rel {:.1e})",
            st.pp,
            (pp - st.pp).abs() / st.pp
        );
        assert!(
            (pp - st.pp).abs() < 1e-3 * st.pp,
            "{name}: transient pp {pp} vs cycle pp {}",
            st.pp
        );
        assert!((w.min[j] - st.min).abs() < 1e-3 * st.pp, "{name} min");
    }
}

const BIN: &str = env!("CARGO_BIN_EXE_squeal");

#[test]
fn the_cycle_command_writes_json_and_one_period_of_csv() {
    let scene = common::scene_path("cycle/case4-c30.toml");
    let dir = std::env::temp_dir().join(format!("squeal-cycle-{}", std::process::id()));
    let o = std::process::Command::new(BIN)
        .args([
            "cycle",
            scene.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
            "--plot",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("cycle.json")).unwrap()).unwrap();
    for key in [
        "period_s",
        "frequency_hz",
        "floquet_multipliers",
        "stable",
        "contacts",
        "contact_states",
        "stick_fraction",
        "start_state",
    ] {
        assert!(json.get(key).is_some(), "cycle.json lacks {key}");
    }
    let period = json["period_s"].as_f64().unwrap();
    assert!((json["frequency_hz"].as_f64().unwrap() * period - 1.0).abs() < 1e-12);
    assert_eq!(json["stable"], true);
    assert_eq!(json["floquet_multipliers"].as_array().unwrap().len(), 6);
    assert_eq!(json["contacts"]["leading"]["in_contact"], 1.0);
    // Both edges stay on the disc over the period: no impacts in it.
    for c in ["leading", "trailing"] {
        assert_eq!(json["impacts"][c]["count"], 0, "{c}");
    }
    assert_eq!(json["start_state"].as_array().unwrap().len(), 6);
    let csv = std::fs::read_to_string(dir.join("cycle.csv")).unwrap();
    let scene_model = squeal::Scene::load(&scene).unwrap().model;
    assert_eq!(csv.lines().next().unwrap(), scene_model.columns().join(","));
    // Rows at the output step 1 us from 0 to just below one period.
    let last: f64 = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        last < period && last > period - 1.01e-6,
        "{last} vs {period}"
    );
    assert!(std::fs::read_to_string(dir.join("cycle.svg"))
        .unwrap()
        .starts_with("<svg"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_early_start_follows_the_transient_on_to_the_same_cycle() {
    // At 0.5 s case4-c30's transient is still growing towards the cycle: the shooting stalls
    // there and restarts further along the trajectory until it converges.
    let scene = squeal::Scene::load(&common::scene_path("cycle/case4-c30.toml")).unwrap();
    let s = squeal::simulation::scene_settings(&scene);
    let late = cycle::find_cycle(&scene.model, &s, 2.0).unwrap();
    let early = cycle::find_cycle(&scene.model, &s, 0.5).unwrap();
    assert!(
        early.from > 0.5,
        "the shooting restarted later: {}",
        early.from
    );
    let rel = (early.orbit.period - late.orbit.period).abs() / late.orbit.period;
    eprintln!(
        "period from 0.5 s {} vs from 2 s {} (rel {rel:.1e}), shot at {} s",
        early.orbit.period, late.orbit.period, early.from
    );
    assert!(rel < 1e-9, "{rel}");
    assert!(early.floquet.stable && late.floquet.stable);
}

/// `squeal cycle` on `scene` with `args`: (exit code, cycle.json if written, stderr, stdout).
fn run_cycle(
    scene: &std::path::Path,
    name: &str,
    args: &[&str],
) -> (Option<i32>, Option<serde_json::Value>, String, String) {
    let dir = std::env::temp_dir().join(format!("squeal-cycle-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = std::process::Command::new(BIN)
        .arg("cycle")
        .arg(scene)
        .arg("--out")
        .arg(&dir)
        .args(args)
        .output()
        .unwrap();
    let json = std::fs::read_to_string(dir.join("cycle.json"))
        .ok()
        .map(|t| serde_json::from_str(&t).unwrap());
    let _ = std::fs::remove_dir_all(&dir);
    (
        o.status.code(),
        json,
        String::from_utf8_lossy(&o.stderr).into_owned(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
    )
}

#[test]
fn the_damped_scene_decays_to_the_equilibrium() {
    // Contact damping of 100 N s/m makes the equilibrium stable (growth -1.378 1/s): the
    // transient decays, exit 0, and cycle.json says so.
    let scene = common::scene_path("damping/case4-contact-damped.toml");
    let (code, json, err, out) = run_cycle(&scene, "decays", &[]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        out.contains("the transient decays to the equilibrium"),
        "{out}"
    );
    let json = json.expect("cycle.json");
    assert_eq!(json["verdict"], "decays");
    assert!(json["swing"].as_f64().unwrap() < json["decay_swing"].as_f64().unwrap());
    // Bad transients are refused up front: negative, or more samples than a t_end may ask.
    for bad in ["--from=-1", "--from=1e10"] {
        let (code, json, err, _) = run_cycle(&scene, "bad", &[bad]);
        assert_eq!(code, Some(2), "{bad}: {err}");
        assert!(err.contains("--from") && json.is_none(), "{bad}: {err}");
    }
}

#[test]
fn the_belt_stick_slip_cycle_matches_its_closed_form() {
    // The mass on the belt (scenes/benchmarks/belt-stick-slip.toml): k = 1e4 N/m, m = 1 kg,
    // V = 0.1 m/s, N = 2 P0 = 200 N, mu_s 0.6, mu_k 0.4 (tests/stick_slip.rs derives it).
    let scene = common::scene_path("benchmarks/belt-stick-slip.toml");
    let (code, json, err, _) = run_cycle(&scene, "belt", &[]);
    assert_eq!(code, Some(0), "{err}");
    let j = json.unwrap();
    let (k, m, v, n) = (1.0e4, 1.0, 0.1, 200.0);
    let omega = (k / m as f64).sqrt();
    let d = (0.6 - 0.4) * n / k;
    let stick = 2.0 * d / v;
    let period = stick + (std::f64::consts::PI + 2.0 * (v / omega).atan2(d)) / omega;
    let t = j["period_s"].as_f64().unwrap();
    let f = j["stick_fraction"].as_f64().unwrap();
    eprintln!(
        "belt: period {t} vs {period} (rel {:.1e}), stick fraction {f} vs {} (rel {:.1e})",
        (t - period).abs() / period,
        stick / period,
        (f - stick / period).abs() / (stick / period)
    );
    assert!((t - period).abs() < 1e-6 * period, "period {t} vs {period}");
    assert_eq!(j["stick_from"], "events");
    assert!(
        (f - stick / period).abs() < 1e-6 * stick / period,
        "stick {f}"
    );
    // Multipliers: the trivial 1, the stick phase's exact 0 (the velocity perturbation is
    // forgotten at slip -> stick), and the clamp's undamped vertical mode, a pair on the
    // unit circle: the cycle is neutral, not stable.
    let mu: Vec<(f64, f64)> = j["floquet_multipliers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|z| (z[0].as_f64().unwrap(), z[1].as_f64().unwrap()))
        .collect();
    assert_eq!(mu.len(), 4);
    let smallest = mu
        .iter()
        .map(|z| z.0.hypot(z.1))
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "belt multipliers {mu:?}, tolerance {}",
        j["floquet_tolerance"]
    );
    assert!(
        smallest < 1e-9,
        "the nontrivial multiplier {smallest} is not 0"
    );
    let tol = j["floquet_tolerance"].as_f64().unwrap();
    let pair: Vec<&(f64, f64)> = mu.iter().filter(|z| z.1 != 0.0).collect();
    assert_eq!(pair.len(), 2, "{mu:?}");
    assert!(
        (pair[0].0.hypot(pair[0].1) - 1.0).abs() <= tol,
        "{mu:?} {tol}"
    );
    assert!(tol < 1e-3, "{tol}");
    assert_eq!(j["stability"], "neutral");
}

#[test]
fn case4_c30_gives_the_same_stable_cycle_from_every_start() {
    let scene = squeal::Scene::load(&common::scene_path("cycle/case4-c30.toml")).unwrap();
    let s = squeal::simulation::scene_settings(&scene);
    let reference = cycle::find_cycle(&scene.model, &s, cycle::DEFAULT_FROM).unwrap();
    assert_eq!(reference.floquet.verdict, cycle::Verdict::Stable);
    for from in [0.01, 0.1, 0.5, 2.0] {
        let c = cycle::find_cycle(&scene.model, &s, from).unwrap();
        let rel = (c.orbit.period - reference.orbit.period).abs() / reference.orbit.period;
        eprintln!(
            "from {from}: period {} (rel {rel:.1e}), shot at {} s, {}",
            c.orbit.period,
            c.from,
            c.floquet.verdict.as_str()
        );
        assert!(rel < 1e-9, "from {from}: {rel}");
        assert_eq!(c.floquet.verdict, cycle::Verdict::Stable, "from {from}");
    }
}

#[test]
fn case4_c30_at_mu_025_settles_by_default() {
    // At mu = 0.25 the transient takes about 13 s to settle: the default finds it.
    let src = std::fs::read_to_string(common::scene_path("cycle/case4-c30.toml")).unwrap();
    assert!(src.contains("mu = 0.39"));
    let dir = std::env::temp_dir().join(format!("squeal-cycle-mu025-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("case4-c30-mu025.toml");
    std::fs::write(&p, src.replace("mu = 0.39", "mu = 0.25")).unwrap();
    let (code, json, err, out) = run_cycle(&p, "mu025", &[]);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(code, Some(0), "{err}");
    let j = json.unwrap();
    eprintln!("mu 0.25: {out}");
    assert_eq!(j["verdict"], "cycle");
    assert_eq!(j["stability"], "stable");
    assert!(
        j["shooting"]["from_s"].as_f64().unwrap() > 5.0,
        "{}",
        j["shooting"]
    );
}

/// Peak resident memory (VmHWM, kB) of a running child, polled until it exits.
fn peak_memory_kb(child: &mut std::process::Child) -> (u64, std::process::ExitStatus) {
    let status = format!("/proc/{}/status", child.id());
    let mut peak = 0;
    loop {
        if let Ok(t) = std::fs::read_to_string(&status) {
            if let Some(l) = t.lines().find(|l| l.starts_with("VmHWM:")) {
                let kb: u64 = l.split_whitespace().nth(1).unwrap().parse().unwrap();
                peak = peak.max(kb);
            }
        }
        if let Some(s) = child.try_wait().unwrap() {
            return (peak, s);
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

#[test]
fn a_long_period_is_streamed_with_bounded_memory() {
    // The belt with a 10 000 kg mass (omega = 1 rad/s) at V = 1 mm/s: a period of 11.6 s
    // (8 s stuck), which at the output step of 1e-5 s would be 1.16e6 rows. cycle.csv is
    // capped at 1e6 rows and every other buffer is per lap, so the peak memory stays below
    // 200 MB.
    let src =
        std::fs::read_to_string(common::scene_path("benchmarks/belt-stick-slip.toml")).unwrap();
    let src = src
        .replace("mass = 1.0                  # kg", "mass = 1.0e4")
        .replace("speed = 0.1                 # m/s", "speed = 0.001");
    assert!(src.contains("mass = 1.0e4") && src.contains("speed = 0.001"));
    let dir = std::env::temp_dir().join(format!("squeal-cycle-long-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("heavy-belt.toml");
    std::fs::write(&p, src).unwrap();
    let out = dir.join("out");
    let mut child = std::process::Command::new(BIN)
        .arg("cycle")
        .arg(&p)
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let (peak, status) = peak_memory_kb(&mut child);
    assert!(status.success(), "{status:?}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("cycle.json")).unwrap()).unwrap();
    let period = j["period_s"].as_f64().unwrap();
    let rows = std::fs::read_to_string(out.join("cycle.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!("heavy belt: period {period} s, {rows} rows, peak memory {peak} kB");
    assert!((period - 11.63).abs() < 0.01, "{period}");
    assert!((j["csv_dt_s"].as_f64().unwrap() - period / 1e6).abs() < 1e-12 * period);
    assert!(rows as f64 <= 1e6 + 1.0 && rows as f64 > 0.99e6, "{rows}");
    assert!(peak > 0 && peak < 200_000, "peak memory {peak} kB");
}

/// A segment's sensitivity by the variational equations against central differences of the
/// frozen-mode flow, from a state on the cycle, over a tenth and a whole period: the exact
/// Jacobian (case4-c30) and the stick-slip field's differenced one (the belt, slipping).
#[test]
fn variational_segments_agree_with_central_differences_of_the_flow() {
    use squeal::analysis::cycle::hybrid::Hybrid;
    for (file, expect) in [
        ("cycle/case4-c30.toml", 1e-6),
        ("benchmarks/belt-stick-slip.toml", 1e-6),
    ] {
        let scene = squeal::Scene::load(&common::scene_path(file)).unwrap();
        let s = squeal::simulation::scene_settings(&scene);
        let c = cycle::find_cycle(&scene.model, &s, cycle::DEFAULT_FROM).unwrap();
        let flow = cycle::ModelFlow::new(
            scene.model.clone(),
            cycle::model_flow::shooting_settings(&scene.model, &s),
            &c.start,
            std::f64::consts::TAU / c.orbit.period,
        );
        let h = Hybrid::new(&flow, None);
        let mut y = c.start.clone();
        let mode = h.initial_mode(&mut y);
        for frac in [0.1, 1.0] {
            // Within one mode only: stop short of the segment's first event.
            let tr = h.propagate(&y, &mode, frac * c.orbit.period, true).unwrap();
            let t = tr.events.first().map_or(frac * c.orbit.period, |e| 0.9 * e.t);
            let v = h.segment_variational(&y, &mode, t).unwrap();
            let d = h.segment_fd(&y, &mode, t).unwrap();
            // Entries compared in the components' scales.
            let sc = flow.scale_red();
            let mut worst: f64 = 0.0;
            let mut size: f64 = 0.0;
            for i in 0..v.nrows() {
                for j in 0..v.ncols() {
                    let k = sc[j] / sc[i];
                    worst = worst.max(((v[(i, j)] - d[(i, j)]) * k).abs());
                    size = size.max((v[(i, j)] * k).abs());
                }
            }
            eprintln!("{file}: t = {t:.4e} s, |var - fd| = {worst:.2e} of {size:.2e}");
            assert!(worst < expect * size.max(1.0), "{file} at {t}: {worst} of {size}");
        }
    }
}
