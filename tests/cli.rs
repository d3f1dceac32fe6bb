//! The command line: exit codes, error messages that name file, line and key, no output left
//! behind by a failed run, and byte-identical output for the same scene.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_squeal");

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("squeal-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn paper_text(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/scenes/paper/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// Case 3 with the line starting `from` replaced by `to`.
fn edited(from: &str, to: &str) -> String {
    let src = paper_text("case3");
    assert!(
        src.lines().any(|l| l.starts_with(from)),
        "no line starts with {from:?}"
    );
    src.lines()
        .map(|l| {
            if l.starts_with(from) {
                to.to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn line_of(src: &str, starts: &str) -> usize {
    src.lines().position(|l| l.starts_with(starts)).unwrap() + 1
}

struct Outcome {
    code: i32,
    stderr: String,
    out_dir: PathBuf,
}

fn run_scene(name: &str, text: &str, extra: &[&str]) -> Outcome {
    let d = scratch(name);
    let scene = d.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let out_dir = d.join("out");
    let o = Command::new(BIN)
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out_dir)
        .args(extra)
        .output()
        .unwrap();
    Outcome {
        code: o.status.code().unwrap_or(-1),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        out_dir,
    }
}

/// A bad scene: exit code 2, the message names the file, the key and (given) the line, and
/// no output was written.
fn assert_rejected(name: &str, text: &str, key: &str, line: Option<usize>, reason: &str) {
    let o = run_scene(name, text, &[]);
    assert_eq!(o.code, 2, "{name}: exit code {} ({})", o.code, o.stderr);
    assert!(
        o.stderr.contains("scene.toml"),
        "{name}: file not named: {}",
        o.stderr
    );
    assert!(
        o.stderr.contains(key),
        "{name}: key `{key}` not named: {}",
        o.stderr
    );
    if let Some(l) = line {
        assert!(
            o.stderr.contains(&format!("scene.toml:{l}:")),
            "{name}: line {l} not named: {}",
            o.stderr
        );
    }
    assert!(
        o.stderr.contains(reason),
        "{name}: reason {reason:?} not given: {}",
        o.stderr
    );
    assert!(
        !o.out_dir.exists(),
        "{name}: output directory created by a rejected scene"
    );
}

#[test]
fn malformed_toml_names_line_and_column() {
    let text = edited("mass = ", "mass = 0.8 kg");
    let o = run_scene("syntax", &text, &[]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    let l = line_of(&text, "mass = ");
    assert!(
        o.stderr.contains(&format!("scene.toml:{l}:")),
        "{}",
        o.stderr
    );
    assert!(!o.out_dir.exists());
}

#[test]
fn unknown_key_is_rejected() {
    let text = edited("mass = ", "mass = 0.8\nmas = 0.8");
    assert_rejected(
        "unknown",
        &text,
        "mas",
        Some(line_of(&text, "mas =")),
        "unknown field",
    );
}

#[test]
fn missing_key_is_rejected() {
    let text = edited("mass = ", "");
    assert_rejected("missing", &text, "mass", None, "missing field");
}

#[test]
fn wrong_type_is_rejected() {
    let text = edited("a1_deg = ", "a1_deg = \"ninety\"");
    assert_rejected(
        "type",
        &text,
        "a1_deg",
        Some(line_of(&text, "a1_deg")),
        "invalid type",
    );
}

#[test]
fn non_positive_mass_is_rejected() {
    let text = edited("mass = ", "mass = -0.8");
    assert_rejected(
        "mass",
        &text,
        "pad.mass",
        Some(line_of(&text, "mass =")),
        "must be positive",
    );
}

#[test]
fn non_positive_inertia_is_rejected() {
    let text = edited("inertia = ", "inertia = 0.0");
    assert_rejected(
        "inertia",
        &text,
        "pad.inertia",
        Some(line_of(&text, "inertia =")),
        "must be positive",
    );
}

#[test]
fn non_positive_stiffness_is_rejected() {
    let text = edited("k = [2.0e7", "k = [2.0e7, -1.0]");
    assert_rejected(
        "stiffness",
        &text,
        "support.k[1]",
        Some(line_of(&text, "k = [2.0e7")),
        "must be positive",
    );
}

#[test]
fn non_positive_free_length_is_rejected() {
    let text = edited("free_length = [0.005", "free_length = 0.0");
    assert_rejected(
        "free-length",
        &text,
        "contact.free_length[0]",
        Some(line_of(&text, "free_length = 0.0")),
        "must be positive",
    );
}

#[test]
fn non_positive_sigma_is_rejected() {
    let text = edited("sigma = ", "sigma = 0");
    assert_rejected(
        "sigma",
        &text,
        "contact.sigma",
        Some(line_of(&text, "sigma =")),
        "must be positive",
    );
}

#[test]
fn non_positive_time_span_is_rejected() {
    let text = edited("t_end = ", "t_end = -0.01");
    assert_rejected(
        "t_end",
        &text,
        "t_end",
        Some(line_of(&text, "t_end =")),
        "must be positive",
    );
}

#[test]
fn non_finite_numbers_are_rejected() {
    for (from, to, key) in [
        ("mass = ", "mass = nan", "pad.mass"),
        ("a1_deg = ", "a1_deg = inf", "support.a1_deg"),
        ("speed = ", "speed = -inf", "disc.speed"),
    ] {
        let text = edited(from, to);
        assert_rejected("nonfinite", &text, key, Some(line_of(&text, to)), "finite");
    }
}

#[test]
fn contact_spring_compressed_past_zero_length_is_rejected() {
    let text = edited("pretension = ", "pretension = 6.0e4");
    assert_rejected(
        "precompressed",
        &text,
        "contact.pretension",
        Some(line_of(&text, "pretension =")),
        "past its free length",
    );
}

#[test]
fn missing_scene_file_is_bad_input() {
    let o = Command::new(BIN)
        .args(["run", "/nonexistent/scene.toml"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/scene.toml"));
}

#[test]
fn bad_arguments_are_bad_input() {
    let o = Command::new(BIN)
        .args(["run", "x.toml", "--backend", "spice"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn diverging_run_stops_with_time_and_state_and_leaves_nothing() {
    // RK4 at 1 ms on a 1.4 kHz system is unstable (the state overflowed at exit 3 before
    // issue 10 item 3): now refused before it runs, exit 2, naming the step and its limit.
    let text = edited("method = ", "method = \"rk4\"\ndt = 1.0e-3")
        .replace("output_dt = 1.0e-6", "output_dt = 1.0e-3")
        .replace("t_end = 0.01", "t_end = 0.5");
    let o = run_scene("diverge", &text, &[]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("key `solver.dt`"), "{}", o.stderr);
    assert!(o.stderr.contains("must be at most"), "{}", o.stderr);
    assert!(
        !o.out_dir.exists(),
        "a diverged run left {:?}",
        std::fs::read_dir(&o.out_dir).map(|d| d.count())
    );
}

#[test]
fn too_many_steps_is_a_simulation_failure() {
    let text = edited("method = ", "method = \"dopri5\"\nmax_steps = 100");
    let o = run_scene("maxsteps", &text, &[]);
    assert_eq!(o.code, 3, "{}", o.stderr);
    assert!(o.stderr.contains("too many steps"), "{}", o.stderr);
    assert!(!o.out_dir.exists());
}

#[test]
fn failed_run_into_an_existing_directory_leaves_no_partial_file() {
    let text = edited("method = ", "method = \"dopri5\"\nmax_steps = 100");
    let d = scratch("existing");
    let scene = d.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let o = Command::new(BIN)
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&d)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3));
    let left: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, vec![std::ffi::OsString::from("scene.toml")]);
}

#[test]
fn run_writes_the_documented_files_and_the_same_bytes_twice() {
    let d = scratch("determinism");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper/case2.toml");
    let mut csvs = Vec::new();
    for i in 0..2 {
        let out = d.join(format!("run{i}"));
        let o = Command::new(BIN)
            .arg("run")
            .arg(&scene)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        csvs.push(std::fs::read(out.join("timeseries.csv")).unwrap());
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        for key in [
            "scene",
            "backend",
            "t_end",
            "wall_s",
            "steps",
            "rhs_evals",
            "contacts",
            "states",
        ] {
            assert!(summary.get(key).is_some(), "summary.json lacks {key}");
        }
        for c in ["leading", "trailing"] {
            for k in ["mean", "pp", "min", "max", "in_contact"] {
                assert!(summary["contacts"][c][k].is_f64(), "contacts.{c}.{k}");
            }
        }
        for k in ["both", "leading_only", "trailing_only", "none"] {
            assert!(summary["states"][k].is_f64());
        }
    }
    assert!(csvs[0] == csvs[1], "same scene, different bytes");
    let text = String::from_utf8(csvs.remove(0)).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,pad.x,pad.y,pad.theta,pad.vx,pad.vy,pad.omega,leading,trailing"
    );
    assert_eq!(lines.count(), 10_001, "0.01 s at 1e-6 s: 10 001 rows");
}

#[test]
fn check_describes_the_scene() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper/prior-case4.toml");
    let o = Command::new(BIN).arg("check").arg(&scene).output().unwrap();
    assert_eq!(o.status.code(), Some(0));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(
        s.contains("rotation locked") && s.contains("contact contact"),
        "{s}"
    );
    // Damping is described: the dashpots per element and Rayleigh's coefficients.
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/damping/case3-rayleigh.toml");
    let o = Command::new(BIN).arg("check").arg(&scene).output().unwrap();
    assert_eq!(o.status.code(), Some(0));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(
        s.contains("Rayleigh damping C = alpha M + beta K: alpha = "),
        "{s}"
    );
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/damping/case3-damped.toml");
    let o = Command::new(BIN).arg("check").arg(&scene).output().unwrap();
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(
        s.contains("dashpot c = 20 N s/m") && !s.contains("Rayleigh"),
        "{s}"
    );
}

#[test]
fn a_sticking_pad_is_reported_as_such() {
    // At (105, 100) the pad is flung up to the disc speed and sticks: Coulomb's sign(Vrel)
    // then chatters and the step budget runs out; the message says why.
    let text = edited("a1_deg = ", "a1_deg = 105")
        .replace("a2_deg = 135", "a2_deg = 100")
        .replace("rtol = 1.0e-10", "rtol = 1.0e-10\nmax_steps = 200000");
    let o = run_scene("stick", &text, &[]);
    assert_eq!(o.code, 3, "{}", o.stderr);
    assert!(
        o.stderr.contains("slides at the disc speed"),
        "{}",
        o.stderr
    );
    let fixed = text.replace(
        "law = \"coulomb\"",
        "law = \"regularised\"\nv_regularise = 1.0e-2",
    );
    let o = run_scene("stick-regularised", &fixed, &["--no-csv"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
}

#[test]
fn runs_that_would_never_end_are_rejected_up_front() {
    for (from, to, key) in [
        ("t_end = ", "t_end = 1e308", "solver.output_dt"),
        ("output_dt = ", "output_dt = 1e-12", "solver.output_dt"),
        ("dt = 1.0e-6", "dt = 1e-308", "engine.dt"),
    ] {
        let text = edited(from, to);
        assert_rejected("endless", &text, key, None, "at most");
    }
}

#[test]
fn sweep_grids_too_large_or_too_fine_are_bad_input() {
    let scene = format!("{}/scenes/paper/case3.toml", env!("CARGO_MANIFEST_DIR"));
    for args in [
        ["--a1", "90:180:1e-300", "--a2", "135"],
        ["--a1", "0:999999:1", "--a2", "0:999999:1"],
    ] {
        let o = Command::new(BIN)
            .arg("sweep")
            .arg(&scene)
            .args(args)
            .output()
            .unwrap();
        assert_eq!(
            o.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("too"),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

#[test]
fn a_support_spring_of_zero_length_is_bad_input() {
    let text = edited("free_length = [0.05", "free_length = [1e-308, 1e-308]");
    assert_rejected(
        "zero-length",
        &text,
        "support.free_length[0]",
        Some(line_of(&text, "free_length = [1e-308")),
        "zero length",
    );
}

/// `squeal stability` prints display names and readable numbers, never Rust Debug output.
#[test]
fn stability_text_has_no_debug_output() {
    let d = scratch("stability-text");
    let scene = format!("{}/scenes/paper/case4.toml", env!("CARGO_MANIFEST_DIR"));
    let o = Command::new(BIN)
        .args(["stability", &scene, "--mu", "0:0.3:0.05", "--out"])
        .arg(d.join("out"))
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("(mode coupling)"), "{s}");
    assert!(s.contains(", mode coupling at "), "{s}");
    for bad in ["Some(", "ModeCoupling", "e0 ", "e0\n", "-0.000", "-0 "] {
        assert!(!s.contains(bad), "stdout shows {bad:?}:\n{s}");
    }
}

/// Engine settings given to `compare` are checked by the scene's own validation: exit 2,
/// the key named, nothing run or written.
#[test]
fn compare_overrides_are_validated_as_scene_keys() {
    let scene = format!("{}/scenes/paper/case3.toml", env!("CARGO_MANIFEST_DIR"));
    for (args, key) in [
        (["--substeps", "65"], "engine.substeps"),
        (["--engine-dt", "0"], "engine.dt"),
        (["--springs", "rubber"], "--springs"),
    ] {
        let d = scratch("compare-overrides");
        let out = d.join("out");
        let o = Command::new(BIN)
            .args(["compare", &scene])
            .args(args)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(key), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "printed once: {err}");
        assert!(!out.exists(), "{args:?} wrote {out:?}");
    }
}

// ---------------------------------------------------------------------------------------
// Issue 11: run --set, compare's exit 4, errors once on stderr, the continuation message.

/// summary.json of `squeal run SCENE --no-csv` with `extra` arguments, as JSON.
fn summary_of(scene: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let o = Command::new(BIN)
        .arg("run")
        .arg(scene)
        .args(["--no-csv", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn run_set_gives_the_summary_of_the_edited_scene() {
    let d = scratch("run-set");
    let edited_scene = d.join("mu03.toml");
    std::fs::write(&edited_scene, edited("mu = 0.39", "mu = 0.3")).unwrap();
    let case3 = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper/case3.toml");
    let mut a = summary_of(&edited_scene, &d.join("a"), &[]);
    let mut b = summary_of(
        &case3,
        &d.join("b"),
        &["--set", "friction.mu=0.3", "--set", "t_end=0.01"],
    );
    // The overrides are recorded, in the order given.
    let set = b
        .as_object_mut()
        .unwrap()
        .remove("overrides")
        .expect("no `overrides` in summary.json");
    assert_eq!(set, serde_json::json!({"friction.mu": 0.3, "t_end": 0.01}));
    assert_eq!(
        serde_json::to_string(&set).unwrap(),
        r#"{"friction.mu":0.3,"t_end":0.01}"#
    );
    assert!(a.get("overrides").is_none());
    for v in [&mut a, &mut b] {
        let o = v.as_object_mut().unwrap();
        o.remove("wall_s");
        o.remove("scene_file");
    }
    assert_eq!(a, b, "run --set differs from the edited scene");
    // The run differs from the unedited scene's: the key took effect.
    let c = summary_of(&case3, &d.join("c"), &[]);
    assert_ne!(a["contacts"], c["contacts"]);
    // A bad --set is bad input naming the key or the value.
    for (arg, says) in [
        ("friction.mu", "expected KEY=VALUE"),
        ("friction.mu=0.1:0.2:0.05", "one value per key"),
        ("friction.nu=0.3", "friction.nu"),
    ] {
        let o = Command::new(BIN)
            .arg("run")
            .arg(&case3)
            .args(["--no-csv", "--out"])
            .arg(d.join("bad"))
            .args(["--set", arg])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "--set {arg}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(says), "--set {arg}: {e}");
        assert!(!d.join("bad").join("summary.json").exists());
    }
}

#[test]
fn compare_exits_4_when_the_backends_disagree() {
    let d = scratch("compare-4");
    let case2 = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper/case2.toml");
    let o = Command::new(BIN)
        .arg("compare")
        .arg(&case2)
        .args(["--springs", "joint", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(4),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let out = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        out.contains("only"),
        "the table says how long they agree: {out}"
    );
    assert_eq!(err.lines().count(), 1, "one error line: {err}");
    assert!(err.contains("disagree beyond the tolerance"), "{err}");
    // The comparison is still written, for a look at where they part.
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("compare.json")).unwrap()).unwrap();
    assert_eq!(j["agree"], false);
    // Agreeing backends exit 0.
    let o = Command::new(BIN)
        .arg("compare")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper/case3.toml"))
        .arg("--out")
        .arg(d.join("agree"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
}

#[test]
fn stability_continuation_names_the_fold_once_on_stderr() {
    let d = scratch("stability-fold");
    let o = Command::new(BIN)
        .arg("stability")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper/case1.toml"))
        .arg("--out")
        .arg(&d)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3));
    assert!(
        o.stdout.is_empty(),
        "stdout: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    // The --mu loci put the fold at 0.0027213; the message says the continuation got there.
    assert!(err.contains("up to mu = 0.002721"), "{err}");
    assert!(!err.contains("reached mu = 0.0000"), "{err}");
}

/// `squeal report case3 | head -1` and `squeal stability case4 --mu ... | head -1` end
/// quietly: no panic, nothing on stderr, and the page is complete.
#[test]
fn report_and_stability_into_a_closed_pipe_end_quietly() {
    use std::io::{BufRead, BufReader};
    use std::os::unix::process::ExitStatusExt;
    let d = scratch("pipe-report");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (args, first_line) in [
        (vec!["report", "scenes/paper/case3.toml"], "Case 3"),
        (
            vec!["stability", "scenes/paper/case4.toml", "--mu", "0:0.3:0.05"],
            "Case 4",
        ),
    ] {
        let out = d.join(args[0]);
        let mut child = Command::new(BIN)
            .current_dir(root)
            .args(&args)
            .arg("--out")
            .arg(&out)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .unwrap();
        let o = child.wait_with_output().unwrap();
        assert!(first.starts_with(first_line), "{first}");
        assert!(
            o.stderr.is_empty(),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            o.status.success() || o.status.signal() == Some(libc::SIGPIPE),
            "{:?}",
            o.status
        );
        if args[0] == "report" {
            let page = std::fs::read_to_string(out.join("report.html")).unwrap();
            assert!(page.trim_end().ends_with("</html>"));
        }
    }
}
