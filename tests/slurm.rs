//! The job-array sweep on a live Slurm cluster (scripts/slurm/sweep.sbatch + merge.sbatch).
//!
//! Ignored by plain `cargo test`: they need a cluster. `.ci/run` runs them on a single-node
//! cluster that it starts (and stops) on this machine:
//!
//!     scripts/slurm/local-cluster.sh cargo test --release --test slurm -- --ignored
//!
//! Any other cluster works too when `sbatch` reaches it (and its nodes see this directory).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const SQUEAL: &str = env!("CARGO_BIN_EXE_squeal");
/// How long a submission may take from sbatch to the end of its merge job.
const TIMEOUT: Duration = Duration::from_secs(150);
/// The 9 x 9 grid of case 3 the issue asks for.
const GRID: [&str; 4] = ["--a1", "100:180:10", "--a2", "100:180:10"];

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh directory for one test (under the target dir, so the cluster's node sees it).
fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("slurm-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run `cmd`, panicking with its output unless it succeeds; returns stdout.
fn ok(cmd: &mut Command) -> String {
    let o = cmd
        .output()
        .unwrap_or_else(|e| panic!("{cmd:?}: cannot start: {e}"));
    assert!(
        o.status.success(),
        "{cmd:?}: {}\nstdout: {}\nstderr: {}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

/// Fail early, with what to do, when no cluster answers.
fn require_cluster() {
    let o = Command::new("sinfo").args(["-h", "-o", "%t"]).output();
    let up = matches!(&o, Ok(o) if o.status.success()
        && String::from_utf8_lossy(&o.stdout).lines()
            .any(|l| ["idle", "mix", "alloc", "comp"].contains(&l.trim())));
    assert!(
        up,
        "no Slurm cluster with a working node answers sinfo ({o:?}): run these tests under \
         scripts/slurm/local-cluster.sh cargo test --release --test slurm -- --ignored"
    );
}

/// `sbatch --parsable ARGS`, with the test's squeal binary; returns the job id.
fn sbatch(args: &[&str], squeal: &Path) -> String {
    let out = ok(Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .current_dir(repo())
        .env("SQUEAL_BIN", squeal));
    // --parsable prints `id` or `id;cluster`.
    out.trim().split(';').next().unwrap().to_string()
}

/// One line of `scontrol -o show job` per job (or array task): its KEY=VALUE fields.
fn jobs(id: &str) -> Vec<BTreeMap<String, String>> {
    ok(Command::new("scontrol").args(["-o", "show", "job", id]))
        .lines()
        .map(|l| {
            l.split_whitespace()
                .filter_map(|f| f.split_once('='))
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

fn done(state: &str) -> bool {
    !matches!(
        state,
        "PENDING"
            | "RUNNING"
            | "CONFIGURING"
            | "COMPLETING"
            | "REQUEUED"
            | "RESIZING"
            | "SUSPENDED"
    )
}

/// Wait until job `id` has ended; returns its state. A job that can never start (its
/// dependency can no longer be met) fails the test at once.
fn wait(id: &str) -> String {
    let t0 = Instant::now();
    loop {
        let j = jobs(id).remove(0);
        let state = j["JobState"].clone();
        if done(&state) {
            return state;
        }
        let reason = j.get("Reason").map(String::as_str).unwrap_or_default();
        assert_ne!(reason, "DependencyNeverSatisfied", "job {id}: {j:?}");
        assert!(
            t0.elapsed() < TIMEOUT,
            "job {id} still {state} ({reason}) after {TIMEOUT:?}"
        );
        std::thread::sleep(Duration::from_millis(250));
    }
}

/// The array tasks of job `id`: task id -> (state, exit code).
fn tasks(id: &str) -> BTreeMap<String, (String, String)> {
    jobs(id)
        .into_iter()
        .map(|j| {
            (
                j["ArrayTaskId"].clone(),
                (j["JobState"].clone(), j["ExitCode"].clone()),
            )
        })
        .collect()
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A single-machine sweep of case 3 over `grid` into `out` (never an array task's shard).
fn local_sweep(out: &Path, grid: &[&str]) {
    let mut c = Command::new(SQUEAL);
    c.args(["sweep", "scenes/paper/case3.toml"])
        .args(grid)
        .args(["--out", out.to_str().unwrap()])
        .current_dir(repo());
    for v in squeal::analysis::sweep::SLURM_VARS {
        c.env_remove(v);
    }
    ok(&mut c);
}

/// Submit the array sweep and its merge job; returns (array job, merge job).
fn submit(dir: &Path, out: &Path, grid: &[&str], squeal: &Path) -> (String, String) {
    let log = |name: &str| format!("--output={}/{name}", dir.display());
    let mut a = vec![
        "--array=1-4".to_string(),
        log("sweep-%A_%a.log"),
        "scripts/slurm/sweep.sbatch".into(),
        out.to_str().unwrap().into(),
        "scenes/paper/case3.toml".into(),
    ];
    a.extend(grid.iter().map(|s| s.to_string()));
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let array = sbatch(&a, squeal);
    let merge = sbatch(
        &[
            &format!("--dependency=afterany:{array}"),
            &log("merge-%j.log"),
            "scripts/slurm/merge.sbatch",
            out.to_str().unwrap(),
            "4",
        ],
        squeal,
    );
    (array, merge)
}

#[test]
#[ignore = "needs a Slurm cluster: scripts/slurm/local-cluster.sh cargo test --release --test slurm -- --ignored"]
fn array_sweep_merges_to_the_single_machine_bytes() {
    require_cluster();
    let dir = tmp("array");
    let (reference, out) = (dir.join("single"), dir.join("cluster"));
    local_sweep(&reference, &GRID);
    let t0 = Instant::now();
    let (array, merge) = submit(&dir, &out, &GRID, Path::new(SQUEAL));
    let state = wait(&merge);
    eprintln!(
        "array job {array} + merge job {merge}: {state} in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    let log = String::from_utf8_lossy(&read(&dir.join(format!("merge-{merge}.log")))).into_owned();
    assert_eq!(state, "COMPLETED", "merge job: {log}");
    let t = tasks(&array);
    assert_eq!(t.len(), 4, "{t:?}");
    for (k, (s, code)) in &t {
        assert_eq!(
            (s.as_str(), code.as_str()),
            ("COMPLETED", "0:0"),
            "task {k}"
        );
    }
    // Each task wrote its own shard directory, which records version and scene hash.
    for k in 1..=4 {
        let m = String::from_utf8(read(&out.join(format!("shard-{k}-of-4/sweep.json")))).unwrap();
        let m: serde_json::Value = serde_json::from_str(&m).unwrap();
        assert_eq!(m["shard"]["k"], k);
        assert_eq!(m["squeal_version"], env!("CARGO_PKG_VERSION"));
        let scene = std::fs::read_to_string(repo().join("scenes/paper/case3.toml")).unwrap();
        assert_eq!(
            m["scene_fingerprint"],
            squeal::analysis::sweep::fingerprint(&scene)
        );
    }
    let csv = read(&reference.join("sweep.csv"));
    assert_eq!(String::from_utf8_lossy(&csv).lines().count(), 1 + 81);
    assert!(
        read(&out.join("sweep.csv")) == csv,
        "the merged sweep.csv differs from the single-machine one"
    );
    assert_eq!(
        read(&out.join("sweep.json")),
        read(&reference.join("sweep.json"))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
#[ignore = "needs a Slurm cluster: scripts/slurm/local-cluster.sh cargo test --release --test slurm -- --ignored"]
fn a_failed_task_fails_the_merge_naming_its_shard() {
    require_cluster();
    let dir = tmp("failed");
    let out = dir.join("cluster");
    // Task 3 finds a broken scene (as if the file were edited under a running array).
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "name = \"broken\"\nmodel = \"pad3\"\nt_end = -1\n").unwrap();
    let wrapper = dir.join("squeal-task3-bad-scene");
    std::fs::write(
        &wrapper,
        format!(
            "#!/bin/sh\nif [ \"$1\" = sweep ] && [ \"$SLURM_ARRAY_TASK_ID\" = 3 ]; then\n  \
             shift 2\n  set -- sweep '{}' \"$@\"\nfi\nexec '{SQUEAL}' \"$@\"\n",
            bad.display()
        ),
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&wrapper, std::fs::Permissions::from_mode(0o755)).unwrap();
    let grid = ["--a1", "100:180:10", "--a2", "135"];
    let (array, merge) = submit(&dir, &out, &grid, &wrapper);
    let state = wait(&merge);
    let t = tasks(&array);
    assert_eq!(t["3"].0, "FAILED", "{t:?}");
    assert_eq!(t["3"].1, "2:0", "a bad scene exits 2: {t:?}");
    for k in ["1", "2", "4"] {
        assert_eq!(t[k].0, "COMPLETED", "task {k}: {t:?}");
    }
    let log = String::from_utf8_lossy(&read(&dir.join(format!("merge-{merge}.log")))).into_owned();
    assert_eq!(state, "FAILED", "merge job: {log}");
    assert!(
        log.contains("shards missing: 3/4 (shard-3-of-4)"),
        "the merge names the missing shard: {log}"
    );
    assert!(!out.join("sweep.csv").exists(), "no merged sweep.csv");
    let _ = std::fs::remove_dir_all(&dir);
}

// Without a cluster: the array task's environment, as Slurm sets it, on plain processes.

/// `squeal ARGS` as array task `id` of `--array=1-4`; returns (exit code, stderr).
fn as_task(id: Option<&str>, args: &[&str]) -> (i32, String) {
    let mut c = Command::new(SQUEAL);
    c.args(args).current_dir(repo());
    for v in squeal::analysis::sweep::SLURM_VARS {
        c.env_remove(v);
    }
    if let Some(id) = id {
        c.env("SLURM_ARRAY_TASK_ID", id)
            .env("SLURM_ARRAY_TASK_COUNT", "4")
            .env("SLURM_ARRAY_TASK_MIN", "1")
            .env("SLURM_ARRAY_TASK_MAX", "4")
            .env("SLURM_ARRAY_TASK_STEP", "1");
    }
    let o = c.output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn array_task_environment_picks_the_shard_and_its_directory() {
    let dir = tmp("env");
    let (single, out) = (dir.join("single"), dir.join("array"));
    let grid = ["--a1", "100:180:20", "--a2", "135"];
    local_sweep(&single, &grid);
    let sweep = |id: Option<&str>, extra: &[&str]| {
        let mut a = vec!["sweep", "scenes/paper/case3.toml"];
        a.extend(grid);
        a.extend(extra);
        as_task(id, &a)
    };
    let o = out.to_str().unwrap();
    for k in ["1", "2", "3", "4"] {
        assert_eq!(sweep(Some(k), &["--out", o]).0, 0);
    }
    let shards: Vec<String> = (1..=4).map(|k| format!("shard-{k}-of-4")).collect();
    assert_eq!(names(&out), shards);
    // A re-run of a task replaces its shard whole and leaves no temporary directory.
    let stale = out.join("shard-2-of-4/stale");
    std::fs::write(&stale, "from an earlier run").unwrap();
    assert_eq!(sweep(Some("2"), &["--out", o]).0, 0);
    assert!(!stale.exists());
    assert_eq!(names(&out), shards);
    let mut a = vec!["merge"];
    let paths: Vec<String> = shards.iter().map(|s| format!("{o}/{s}")).collect();
    a.extend(paths.iter().map(String::as_str));
    a.extend(["--out", o]);
    assert_eq!(as_task(None, &a).0, 0);
    assert_eq!(
        read(&out.join("sweep.csv")),
        read(&single.join("sweep.csv"))
    );
    assert_eq!(
        read(&out.join("sweep.json")),
        read(&single.join("sweep.json"))
    );
    // An explicit --shard wins over the environment and writes into --out itself.
    let explicit = dir.join("explicit");
    let e = explicit.to_str().unwrap();
    assert_eq!(sweep(Some("3"), &["--shard", "1/2", "--out", e]).0, 0);
    let m = String::from_utf8(read(&explicit.join("sweep.json"))).unwrap();
    let m: serde_json::Value = serde_json::from_str(&m).unwrap();
    assert_eq!(
        (m["shard"]["k"].as_u64(), m["shard"]["n"].as_u64()),
        (Some(1), Some(2))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_array_task_variables_exit_2_naming_them() {
    let dir = tmp("env-bad");
    let o = dir.join("out");
    let args = [
        "sweep",
        "scenes/paper/case3.toml",
        "--a1",
        "135",
        "--out",
        o.to_str().unwrap(),
    ];
    let (code, err) = as_task(Some("five"), &args);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("SLURM_ARRAY_TASK_ID=`five`"), "{err}");
    let (code, err) = as_task(Some("5"), &args);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("above SLURM_ARRAY_TASK_MAX=4"), "{err}");
    assert!(!o.exists(), "nothing written");
    let _ = std::fs::remove_dir_all(&dir);
}
