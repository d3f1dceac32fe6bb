//! Reliability regressions of issue 10 with the real binary and real files: concurrent runs
//! into one output directory, a full disk (a real tmpfs), a directory in the way, a killed
//! run, a closed stdout pipe, and summary.json's spectrum of a force that does not oscillate.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::cli::{listing, repo, run, stderr, Scratch, BIN};

/// A copy of a bundled scene with `key = value` lines replaced, written to `dest`.
fn scene_with(src: &str, edits: &[(&str, &str)], dest: &Path) -> PathBuf {
    let mut text = std::fs::read_to_string(repo(src)).unwrap();
    for (key, value) in edits {
        let line = text
            .lines()
            .find(|l| l.split('=').next().is_some_and(|k| k.trim() == *key))
            .unwrap_or_else(|| panic!("{src} has no `{key} =` line"))
            .to_string();
        text = text.replacen(&line, &format!("{key} = {value}"), 1);
    }
    std::fs::write(dest, text).unwrap();
    dest.to_path_buf()
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// The run's files agree: the CSV has one row per sample of summary.json, which names `scene`.
fn assert_consistent(dir: &Path, scene: &Path) {
    let s = summary(dir);
    let rows = std::fs::read_to_string(dir.join("timeseries.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(
        rows as u64,
        s["samples"].as_u64().unwrap(),
        "csv rows vs samples"
    );
    assert_eq!(
        s["scene_file"].as_str().unwrap(),
        scene.display().to_string()
    );
}

fn wait_for(path: &Path, limit: Duration) -> bool {
    let t0 = Instant::now();
    while !path.exists() {
        if t0.elapsed() > limit {
            return false;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    true
}

/// Issue 10 item 1: a second run into a busy --out fails at once (exit 1, naming the
/// directory) and touches nothing; the first run's files are its own and complete.
#[test]
fn second_run_into_a_busy_out_dir_fails_and_the_first_is_intact() {
    let s = Scratch::new("busy");
    let a = scene_with(
        "scenes/paper/case1.toml",
        &[("mu", "0.30"), ("t_end", "1.0")],
        &s.join("a.toml"),
    );
    let b = scene_with(
        "scenes/paper/case1.toml",
        &[("mu", "0.20")],
        &s.join("b.toml"),
    );
    let d = s.join("D");
    let first = Command::new(BIN)
        .args(["run", a.to_str().unwrap(), "--out", d.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    assert!(wait_for(&d.join(".squeal.lock"), Duration::from_secs(30)));
    // The first run locks before it stages (its staging directory may appear at any time
    // after the lock): what the busy run must not touch is everything but the first run's own.
    let own = format!(".squeal-staging-{}-", first.id());
    let others = |d: &Path| -> Vec<String> {
        listing(d).into_iter().filter(|n| !n.starts_with(&own)).collect()
    };
    let before = others(&d);
    let t0 = Instant::now();
    let second = run(&["run", b.to_str().unwrap(), "--out", d.to_str().unwrap()]);
    let took = t0.elapsed();
    let after = others(&d);
    let first = first.wait_with_output().unwrap();
    assert!(first.status.success(), "first run: {}", stderr(&first));
    assert_eq!(second.status.code(), Some(1), "{}", stderr(&second));
    let msg = stderr(&second);
    assert!(
        msg.contains(d.to_str().unwrap()) && msg.contains("in use"),
        "{msg}"
    );
    assert!(took < Duration::from_secs(2), "the busy run took {took:?}");
    assert_eq!(before, after, "the busy run touched the directory");
    assert_eq!(listing(&d), ["summary.json", "timeseries.csv"]);
    assert_consistent(&d, &a);
}

/// Issue 10 item 1 as reported: two runs started together into one --out. Each either
/// succeeds or fails with exit 1 as busy, and the directory holds exactly the files of one
/// successful run.
#[test]
fn two_runs_started_together_leave_one_consistent_run() {
    let s = Scratch::new("together");
    let a = scene_with(
        "scenes/paper/case1.toml",
        &[("mu", "0.30")],
        &s.join("a.toml"),
    );
    let b = scene_with(
        "scenes/paper/case1.toml",
        &[("mu", "0.20")],
        &s.join("b.toml"),
    );
    let d = s.join("D");
    let spawn = |scene: &Path| {
        Command::new(BIN)
            .args(["run", scene.to_str().unwrap(), "--out", d.to_str().unwrap()])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (pa, pb) = (spawn(&a), spawn(&b));
    let (oa, ob) = (
        pa.wait_with_output().unwrap(),
        pb.wait_with_output().unwrap(),
    );
    let mut winners = Vec::new();
    for (o, scene) in [(&oa, &a), (&ob, &b)] {
        match o.status.code() {
            Some(0) => winners.push(scene),
            Some(1) => assert!(stderr(o).contains("in use"), "{}", stderr(o)),
            c => panic!("exit {c:?}: {}", stderr(o)),
        }
    }
    assert!(!winners.is_empty(), "no run succeeded");
    assert_eq!(listing(&d), ["summary.json", "timeseries.csv"]);
    // With both successful (one after the other), the last to commit owns the directory.
    let owner = summary(&d)["scene_file"].as_str().unwrap().to_string();
    let owner = winners
        .iter()
        .find(|w| w.display().to_string() == owner)
        .expect("summary.json names a successful run");
    assert_consistent(&d, owner);
}

/// Unmounts on drop, so a failed assertion does not leave the mount behind.
struct Mount(PathBuf);

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// Issue 10 item 2: on a nearly full disk (a real 2 MiB tmpfs with a filler file) the run
/// exits 1 naming the file and the error, and leaves nothing behind.
#[test]
fn full_disk_leaves_nothing_and_names_the_path() {
    let s = Scratch::new("enospc");
    let t = s.join("T");
    std::fs::create_dir(&t).unwrap();
    let m = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=2m", "tmpfs", t.to_str().unwrap()])
        .output();
    let ok = m.as_ref().is_ok_and(|o| o.status.success());
    if !ok {
        println!(
            "SKIPPED: cannot mount a tmpfs here ({})",
            m.map(|o| stderr(&o)).unwrap_or_else(|e| e.to_string())
        );
        return;
    }
    let _mount = Mount(t.clone());
    // Case 3's timeseries.csv is about 1.9 MB: leave it 1 MiB.
    std::fs::write(t.join("filler"), vec![0u8; 1 << 20]).unwrap();
    let d = t.join("D");
    let o = run(&[
        "run",
        repo("scenes/paper/case3.toml").to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
    ]);
    let msg = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{msg}");
    assert!(
        msg.contains(d.join("timeseries.csv").to_str().unwrap()),
        "message names no path: {msg}"
    );
    assert!(msg.contains("No space left"), "{msg}");
    assert!(!msg.contains("panicked"), "{msg}");
    assert_eq!(listing(&t), ["filler"], "left behind on the full disk");

    // Into an existing directory holding an earlier run: that run's files stay as they were.
    std::fs::create_dir(&d).unwrap();
    std::fs::write(d.join("summary.json"), "earlier\n").unwrap();
    let o = run(&[
        "run",
        repo("scenes/paper/case3.toml").to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(listing(&d), ["summary.json"]);
    assert_eq!(
        std::fs::read_to_string(d.join("summary.json")).unwrap(),
        "earlier\n"
    );
}

/// Issue 10 item 2: `mkdir -p D/summary.json` in the way: exit 1 naming it, and neither
/// timeseries.csv nor a partial file is left (nor an earlier run's file replaced).
#[test]
fn directory_in_the_way_leaves_nothing() {
    let s = Scratch::new("in-the-way");
    let d = s.join("D");
    std::fs::create_dir_all(d.join("summary.json")).unwrap();
    let case3 = repo("scenes/paper/case3.toml");
    let o = run(&["run", case3.to_str().unwrap(), "--out", d.to_str().unwrap()]);
    let msg = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{msg}");
    assert!(
        msg.contains(d.join("summary.json").to_str().unwrap()),
        "{msg}"
    );
    assert_eq!(listing(&d), ["summary.json"]);
    assert!(listing(&d.join("summary.json")).is_empty());

    // An earlier run's timeseries.csv is kept as it was.
    std::fs::write(d.join("timeseries.csv"), "earlier\n").unwrap();
    let o = run(&["run", case3.to_str().unwrap(), "--out", d.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(listing(&d), ["summary.json", "timeseries.csv"]);
    assert_eq!(
        std::fs::read_to_string(d.join("timeseries.csv")).unwrap(),
        "earlier\n"
    );
}

/// An --out below a regular file cannot be created: exit 1 naming it.
#[test]
fn out_dir_below_a_file_is_an_io_error() {
    let s = Scratch::new("not-a-dir");
    std::fs::write(s.join("f"), "x").unwrap();
    let d = s.join("f/D");
    let o = run(&[
        "run",
        repo("scenes/paper/case3.toml").to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains(d.to_str().unwrap()), "{}", stderr(&o));
    assert_eq!(listing(&s.0), ["f"]);
}

/// A run killed by a signal (SIGKILL: no clean-up code runs) publishes none of its files;
/// the next run into the directory removes the stale staging directory and lock.
#[test]
fn killed_run_leaves_no_output_and_the_next_run_cleans_up() {
    let s = Scratch::new("killed");
    let a = scene_with(
        "scenes/paper/case1.toml",
        &[("t_end", "3.0")],
        &s.join("a.toml"),
    );
    let d = s.join("D");
    let mut child = Command::new(BIN)
        .args(["run", a.to_str().unwrap(), "--out", d.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    assert!(wait_for(&d.join(".squeal.lock"), Duration::from_secs(30)));
    std::thread::sleep(Duration::from_millis(200));
    child.kill().unwrap();
    assert!(!child.wait().unwrap().success());
    let left = listing(&d);
    assert!(
        left.iter()
            .all(|n| n == ".squeal.lock" || n.starts_with(".squeal-staging-")),
        "a killed run published {left:?}"
    );
    let case3 = repo("scenes/paper/case3.toml");
    let o = run(&["run", case3.to_str().unwrap(), "--out", d.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(listing(&d), ["summary.json", "timeseries.csv"]);
    assert_consistent(&d, &case3);
}

/// Issue 10 item 14: `squeal run case3 | head -1` ends quietly (no panic, no exit 101), and
/// the run's files are complete.
#[test]
fn closed_stdout_pipe_ends_quietly() {
    use std::io::{BufRead, BufReader};
    use std::os::unix::process::ExitStatusExt;
    let s = Scratch::new("pipe");
    let d = s.join("D");
    let case3 = repo("scenes/paper/case3.toml");
    let mut child = Command::new(BIN)
        .args(["run", case3.to_str().unwrap(), "--out", d.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    // The reader is dropped here: the pipe is closed, like `head -1` exiting.
    let o = child.wait_with_output().unwrap();
    assert!(first.starts_with("Case 3"), "{first}");
    let msg = stderr(&o);
    assert!(msg.is_empty(), "stderr: {msg}");
    assert!(
        o.status.success() || o.status.signal() == Some(libc::SIGPIPE),
        "{:?}",
        o.status
    );
    assert_consistent(&d, &case3);
}

/// Issue 10 item 11: a static run (case 3 without friction stays at its equilibrium) has no
/// null in summary.json and says its forces do not oscillate, with no dominant frequency.
#[test]
fn static_run_reports_no_oscillation_and_no_null() {
    let s = Scratch::new("static");
    let scene = scene_with(
        "scenes/paper/case3.toml",
        &[("mu", "0.0")],
        &s.join("s.toml"),
    );
    let d = s.join("D");
    let o = run(&["run", scene.to_str().unwrap(), "--out", d.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(d.join("summary.json")).unwrap();
    assert!(!text.contains("null"), "{text}");
    let sum = summary(&d);
    for c in ["leading", "trailing"] {
        let sp = &sum["spectrum"][c];
        assert_eq!(sp["oscillating"], false, "{c}: {sp}");
        assert!(sp.get("dominant_hz").is_none(), "{c}: {sp}");
        let a = sp["amplitude"].as_f64().unwrap();
        assert!(
            a < sp["oscillation_threshold"].as_f64().unwrap(),
            "{c}: {a}"
        );
    }
    // Case 3 itself squeals: its forces oscillate, with a dominant frequency.
    let d3 = s.join("D3");
    let case3 = repo("scenes/paper/case3.toml");
    let o = run(&[
        "run",
        case3.to_str().unwrap(),
        "--out",
        d3.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(d3.join("summary.json")).unwrap();
    assert!(!text.contains("null"), "{text}");
    let sp = &summary(&d3)["spectrum"]["leading"];
    assert_eq!(sp["oscillating"], true, "{sp}");
    assert!(sp["dominant_hz"].as_f64().unwrap() > 0.0, "{sp}");
}

/// The threshold on synthetic forces: a 1e-3 P0 tone at 1 kHz oscillates and is found
/// within a bin; a 1e-9 P0 ripple on a constant force does not.
#[test]
fn oscillation_threshold_on_synthetic_forces() {
    use squeal::analysis::spectrum::{ForceBuffer, OSCILLATION_THRESHOLD};
    use squeal::Observer;
    let scene = squeal::Scene::load(&repo("scenes/paper/case3.toml")).unwrap();
    let dt = 1e-6;
    for (amp, expect) in [(1e-3, true), (1e-9, false), (0.0, false)] {
        let mut buf = ForceBuffer::new(&scene.model, dt, 0.0, 1 << 16);
        for i in 0..20_000 {
            let t = i as f64 * dt;
            let f = 0.5 + amp * (2.0 * std::f64::consts::PI * 1000.0 * t).sin();
            buf.sample(t, &[0.0; 6], &[f, f]).unwrap();
        }
        for (name, sp) in buf.dominant() {
            assert_eq!(sp.oscillating, expect, "{name} amplitude {amp}: {sp:?}");
            assert_eq!(sp.oscillation_threshold, OSCILLATION_THRESHOLD);
            match sp.dominant_hz {
                Some(f) => assert!((f - 1000.0).abs() < sp.resolution_hz.unwrap(), "{f}"),
                None => assert!(!expect),
            }
        }
    }
}

/// An unwritable output directory (a read-only tmpfs: root ignores permission bits, not a
/// read-only mount): exit 1 naming the path, nothing written.
#[test]
fn read_only_out_dir_is_an_io_error_naming_the_path() {
    let s = Scratch::new("read-only");
    let t = s.join("T");
    std::fs::create_dir(&t).unwrap();
    let m = Command::new("mount")
        .args([
            "-t",
            "tmpfs",
            "-o",
            "ro,size=1m",
            "tmpfs",
            t.to_str().unwrap(),
        ])
        .output();
    if !m.as_ref().is_ok_and(|o| o.status.success()) {
        println!(
            "SKIPPED: cannot mount a tmpfs here ({})",
            m.map(|o| stderr(&o)).unwrap_or_else(|e| e.to_string())
        );
        return;
    }
    let _mount = Mount(t.clone());
    let case3 = repo("scenes/paper/case3.toml");
    for (out, named) in [
        (t.join("D"), t.join("D")),
        (t.clone(), t.join(".squeal.lock")),
    ] {
        let o = run(&[
            "run",
            case3.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{msg}");
        assert!(msg.contains(named.to_str().unwrap()), "{msg}");
        assert!(msg.contains("Read-only"), "{msg}");
        assert!(listing(&t).is_empty());
    }
}

/// `RunDir` as a library type: a commit replaces older files; a second lock on a held
/// directory is refused; a move that fails in the middle of the commit is taken back and
/// the older files are restored.
#[test]
fn run_dir_commits_all_or_nothing() {
    use squeal::output::{OutputError, RunDir};
    let s = Scratch::new("run-dir");
    let d = s.join("D");
    std::fs::create_dir(&d).unwrap();
    std::fs::write(d.join("a.csv"), "old a").unwrap();
    std::fs::write(d.join("b.svg"), "old b").unwrap();

    let dir = RunDir::create(&d).unwrap();
    assert!(matches!(RunDir::create(&d), Err(OutputError::Busy { .. })));
    std::fs::write(dir.file("a.csv"), "new a").unwrap();
    // A staged directory cannot replace the file b.svg: the rename fails after a.csv moved.
    std::fs::create_dir(dir.file("b.svg")).unwrap();
    let e = dir.commit().unwrap_err();
    assert!(
        e.to_string().contains(d.join("b.svg").to_str().unwrap()),
        "{e}"
    );
    assert_eq!(listing(&d), ["a.csv", "b.svg"]);
    assert_eq!(std::fs::read_to_string(d.join("a.csv")).unwrap(), "old a");
    assert_eq!(std::fs::read_to_string(d.join("b.svg")).unwrap(), "old b");

    let dir = RunDir::create(&d).unwrap();
    std::fs::write(dir.file("a.csv"), "new a").unwrap();
    std::fs::write(dir.file("c.json"), "new c").unwrap();
    assert_eq!(dir.shown(&dir.file("c.json")), d.join("c.json"));
    dir.commit().unwrap();
    assert_eq!(listing(&d), ["a.csv", "b.svg", "c.json"]);
    assert_eq!(std::fs::read_to_string(d.join("a.csv")).unwrap(), "new a");

    // Dropped without a commit: nothing of it stays, and a directory it made is removed.
    let fresh = s.join("E");
    let dir = RunDir::create(&fresh).unwrap();
    std::fs::write(dir.file("a.csv"), "x").unwrap();
    drop(dir);
    assert!(!fresh.exists());
}

/// A copy of bundled scene `src` with `key = value` set inside `[section]` (the line
/// replaced, or added under the header), written to `dest`.
fn scene_in(src: &str, edits: &[(&str, &str, &str)], dest: &Path) -> PathBuf {
    let mut lines: Vec<String> = std::fs::read_to_string(repo(src))
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();
    for (section, key, value) in edits {
        let header = format!("[{section}]");
        let start = lines
            .iter()
            .position(|l| l.trim() == header)
            .unwrap_or_else(|| panic!("{src} has no {header}"));
        let end = (start + 1..lines.len())
            .find(|&i| lines[i].trim_start().starts_with('['))
            .unwrap_or(lines.len());
        let new = format!("{key} = {value}");
        match (start + 1..end).find(|&i| lines[i].split('=').next().unwrap().trim() == *key) {
            Some(i) => lines[i] = new,
            None => lines.insert(start + 1, new),
        }
    }
    std::fs::write(dest, lines.join("\n") + "\n").unwrap();
    dest.to_path_buf()
}

/// 1-based line of the first `key = ` line after `[section]` in `path`.
fn line_in(path: &Path, section: &str, key: &str) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    let start = text
        .lines()
        .position(|l| l.trim() == format!("[{section}]"))
        .unwrap();
    start
        + 1
        + text
            .lines()
            .skip(start + 1)
            .position(|l| l.split('=').next().unwrap().trim() == key)
            .unwrap()
        + 1
}

/// Exit 2, the message names `key` at its line in `scene`, and holds every one of `words`.
fn assert_refused(o: &Output, scene: &Path, section: &str, key: &str, words: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    let at = format!("{}:{}:", scene.display(), line_in(scene, section, key));
    assert!(e.contains(&at), "no {at} in: {e}");
    assert!(e.contains(&format!("key `{section}.{key}`")), "{e}");
    for w in words {
        assert!(e.contains(w), "no `{w}` in: {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
}

/// Item 3: the finite blow-ups are refused before they run, exit 2, with the key,
/// its line and the limit computed; `check` refuses them alike.
#[test]
fn settings_that_cannot_be_accurate_are_refused_with_the_limit() {
    let d = Scratch::new("accuracy");
    let out = d.join("out");
    let out = out.to_str().unwrap();
    let case3 = "scenes/paper/case3.toml";
    let rk4 = scene_in(
        case3,
        &[("solver", "method", "\"rk4\""), ("solver", "dt", "1.0e-3")],
        &d.join("rk4.toml"),
    );
    for cmd in [
        vec!["run", rk4.to_str().unwrap(), "--out", out],
        vec!["check", rk4.to_str().unwrap()],
    ] {
        let o = run(&cmd);
        assert_refused(
            &o,
            &rk4,
            "solver",
            "dt",
            &["RK4", "at most", "h omega <= 1.414"],
        );
    }
    assert!(!Path::new(out).exists(), "a refused run created its --out");
    // The limit is the model's: RK4 at the stated largest step runs, and stays physical.
    let e = stderr(&run(&["check", rk4.to_str().unwrap()]));
    let limit = e
        .split("at most ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .unwrap()
        .to_string();
    // (The message rounds the limit to four digits: take 1 % under it.)
    let limit = format!("{:e}", 0.99 * limit.parse::<f64>().unwrap());
    let ok = scene_in(
        case3,
        &[("solver", "method", "\"rk4\""), ("solver", "dt", &limit)],
        &d.join("rk4-limit.toml"),
    );
    let o = run(&["run", ok.to_str().unwrap(), "--out", out, "--no-csv"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mean = summary(Path::new(out))["contacts"]["leading"]["mean"]
        .as_f64()
        .unwrap_or_else(|| panic!("{}", summary(Path::new(out))));
    assert!(
        mean.abs() < 10.0,
        "RK4 at its stated limit: mean N/P0 {mean}"
    );
    for (src, key, value, words) in [
        (case3, "rtol", "1.0", vec!["looser than 0.01"]),
        (
            "scenes/paper/case1.toml",
            "rtol",
            "1.0e3",
            vec!["looser than 0.01"],
        ),
        (
            case3,
            "atol",
            "1.0e9",
            vec!["looser than 1e-6", "P0/k = 1e-4 m"],
        ),
    ] {
        let s = scene_in(
            src,
            &[("solver", key, value)],
            &d.join(&format!("{key}.toml")),
        );
        let o = run(&["run", s.to_str().unwrap(), "--out", out]);
        assert_refused(&o, &s, "solver", key, &words);
    }
    // A contact k of 1e20 loses its pretension in round-off (item 5's rule); a stiff one
    // the engine can represent (1e12) is refused for the engine's step.
    let k20 = scene_in(
        case3,
        &[("contact", "k", "[1.0e20, 1.0e20]")],
        &d.join("k20.toml"),
    );
    let o = run(&[
        "run",
        k20.to_str().unwrap(),
        "--backend",
        "engine",
        "--out",
        out,
    ]);
    assert_refused(&o, &k20, "contact", "pretension", &["round-off"]);
    let k12 = scene_in(
        case3,
        &[
            ("contact", "k", "[1.0e12, 1.0e12]"),
            ("contact", "sigma", "1.0e11"),
        ],
        &d.join("k12.toml"),
    );
    let o = run(&[
        "run",
        k12.to_str().unwrap(),
        "--backend",
        "engine",
        "--out",
        out,
    ]);
    assert_refused(
        &o,
        &k12,
        "engine",
        "dt",
        &["leapfrog", "Hz", "must be at most"],
    );
}

/// Item 3: a run that leaves the physics while staying finite fails (exit 3) on both
/// backends with the same message: case 3 kicked off the disc at 1e4 m/s.
#[test]
fn a_run_that_leaves_the_physics_fails_on_both_backends() {
    let d = Scratch::new("physics");
    let s = scene_in(
        "scenes/paper/case3.toml",
        &[("initial", "perturbation", "{ vy = 1.0e4 }")],
        &d.join("kick.toml"),
    );
    let mut messages = Vec::new();
    for backend in ["ode", "engine"] {
        let out = d.join(backend);
        let o = run(&[
            "run",
            s.to_str().unwrap(),
            "--backend",
            backend,
            "--out",
            out.to_str().unwrap(),
        ]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(3), "{backend}: {e}");
        assert!(e.contains("the run left the physics at t = "), "{e}");
        assert!(!out.exists(), "{backend}: a failed run left {out:?}");
        messages.push(e);
    }
    assert_eq!(messages[0], messages[1], "both backends say the same");
}

/// `stderr` with every number replaced by `#` (times and forces differ between backends).
fn shape(e: &str) -> String {
    let mut out = String::new();
    let mut in_num = false;
    for ch in e.chars() {
        let numeric = ch.is_ascii_digit() || (in_num && matches!(ch, '.' | 'e' | '-'));
        if numeric {
            if !in_num {
                out.push('#');
            }
        } else {
            out.push(ch);
        }
        in_num = numeric;
    }
    out
}

/// Item 4: the cases where the ODE stops because the pad sticks (or is thrown off) fail the
/// same way on the engine: exit 3, the same message up to its numbers.
#[test]
fn the_engine_fails_like_the_ode_when_the_pad_sticks() {
    let d = Scratch::new("sticks");
    let cases = [
        ("scenes/paper/case3.toml", "friction", "mu", "2.0", "sticks"),
        ("scenes/paper/case1.toml", "friction", "mu", "2.0", "sticks"),
        ("scenes/paper/case1.toml", "disc", "speed", "0.0", "sticks"),
    ];
    for (i, (src, section, key, value, what)) in cases.iter().enumerate() {
        let s = scene_in(src, &[(section, key, value)], &d.join(&format!("{i}.toml")));
        let mut shapes = Vec::new();
        for backend in ["ode", "engine"] {
            let out = d.join(&format!("{i}-{backend}"));
            let o = run(&[
                "run",
                s.to_str().unwrap(),
                "--backend",
                backend,
                "--no-csv",
                "--out",
                out.to_str().unwrap(),
            ]);
            let e = stderr(&o);
            assert_eq!(
                o.status.code(),
                Some(3),
                "{src} {key} = {value}, {backend}: {e}"
            );
            assert!(e.contains(what), "{src} {key} = {value}, {backend}: {e}");
            shapes.push(shape(&e));
        }
        assert_eq!(shapes[0], shapes[1], "{src} {key} = {value}");
    }
}

/// Item 5: a pretension lost in round-off and a smooth switch wider than a tenth of the
/// pretension's compression are refused, naming the key; sigma just inside the rule runs.
#[test]
fn tiny_pretension_or_sigma_are_refused_with_the_reason() {
    let d = Scratch::new("resolution");
    let s = scene_in(
        "scenes/paper/prior-case1.toml",
        &[("contact", "pretension", "1.0e-11")],
        &d.join("p.toml"),
    );
    let o = run(&["check", s.to_str().unwrap()]);
    assert_refused(&o, &s, "contact", "pretension", &["P0/k", "round-off"]);
    let s = scene_in(
        "scenes/paper/case1.toml",
        &[("contact", "sigma", "1.0")],
        &d.join("s1.toml"),
    );
    let o = run(&["check", s.to_str().unwrap()]);
    assert_refused(
        &o,
        &s,
        "contact",
        "sigma",
        &["1/sigma = 1 m", "P0/k = 1e-4 m", "sigma >= 100000 1/m"],
    );
    for (sigma, code) in [("9.0e4", 2), ("1.1e5", 0)] {
        let s = scene_in(
            "scenes/paper/case2.toml",
            &[("contact", "sigma", sigma)],
            &d.join("s.toml"),
        );
        let o = run(&["check", s.to_str().unwrap()]);
        assert_eq!(
            o.status.code(),
            Some(code),
            "sigma = {sigma}: {}",
            stderr(&o)
        );
    }
}

/// Item 6: `check` runs every backend's checks: an output step the engine cannot sample
/// on is refused with its file:line:col, as `run --backend engine` refuses it.
#[test]
fn check_refuses_what_a_backend_refuses() {
    let d = Scratch::new("check");
    let s = scene_in(
        "scenes/paper/case3.toml",
        &[("solver", "output_dt", "1.5e-6")],
        &d.join("odt.toml"),
    );
    for cmd in [
        vec!["check", s.to_str().unwrap()],
        vec!["run", s.to_str().unwrap(), "--backend", "engine"],
        vec!["compare", s.to_str().unwrap()],
    ] {
        let o = run(&cmd);
        assert_refused(
            &o,
            &s,
            "solver",
            "output_dt",
            &["whole multiple of engine.dt"],
        );
    }
    // The ODE samples anywhere: the same scene runs there.
    let out = d.join("out");
    let o = run(&[
        "run",
        s.to_str().unwrap(),
        "--no-csv",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// sweep.csv rows of `dir` keyed by their swept values (index left out).
fn sweep_rows(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let mut rows: Vec<String> = text
        .lines()
        .skip(1)
        .map(|l| l.split_once(',').unwrap().1.to_string())
        .collect();
    rows.sort();
    rows
}

/// Item 8: a point that fails validation is a failed row with its reason wherever it is in
/// the grid; the sweep fails (exit 2) only when no point of the grid validates.
#[test]
fn a_sweep_point_fails_the_same_way_wherever_it_is() {
    let d = Scratch::new("sweep-order");
    let scene = repo("scenes/paper/case3.toml");
    let mut results = Vec::new();
    for values in ["1.5e7,1e7", "1e7,1.5e7"] {
        let out = d.join(values);
        let o = run(&[
            "sweep",
            scene.to_str().unwrap(),
            "--a1",
            "135",
            "--a2",
            "135",
            "--set",
            &format!("contact.k[0]={values}"),
            "--jobs",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(0), "{values}: {}", stderr(&o));
        let rows = sweep_rows(&out);
        let failed: Vec<&String> = rows.iter().filter(|r| r.contains("scene: ")).collect();
        assert_eq!(failed.len(), 1, "{values}: {rows:?}");
        assert!(failed[0].contains("equal lengths"), "{}", failed[0]);
        results.push(rows);
    }
    assert_eq!(results[0], results[1], "the same rows in either order");
    let o = run(&[
        "sweep",
        scene.to_str().unwrap(),
        "--set",
        "contact.k[0]=1.5e7,2e7",
        "--out",
        d.join("none").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("equal lengths"), "{}", stderr(&o));
}

/// Item 9: `--transient` outside [0, t_end) is refused, naming the argument.
#[test]
fn transient_outside_the_run_is_refused() {
    let d = Scratch::new("transient");
    let scene = repo("scenes/paper/case3.toml");
    let out = d.join("out");
    for v in ["-1", "nan", "inf", "0.01", "0.02"] {
        let arg = format!("--transient={v}");
        for cmd in ["run", "sweep"] {
            let mut args = vec![
                cmd,
                scene.to_str().unwrap(),
                &arg,
                "--out",
                out.to_str().unwrap(),
            ];
            if cmd == "sweep" {
                args.extend(["--mu", "0.3"]);
            }
            let o = run(&args);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{cmd} {arg}: {e}");
            assert!(e.contains("--transient"), "{cmd} {arg}: {e}");
            assert!(!out.exists(), "{cmd} {arg} created its --out");
        }
    }
    let o = run(&[
        "run",
        scene.to_str().unwrap(),
        "--transient=0.005",
        "--no-csv",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// A pad that reaches the disc speed under Coulomb friction chatters (sign(Vrel) flips
/// within every step): the ODE stops at the chatter, within a few thousand steps, not after
/// the 50-million-step budget, and the run reports that the pad sticks.
#[test]
fn coulomb_chatter_stops_the_run_at_once() {
    use squeal::run::{Discard, Diverged, RunError};
    let path = repo("scenes/paper/case3.toml");
    let src = std::fs::read_to_string(&path).unwrap();
    let set = [
        ("support.a1_deg".to_string(), 105.0),
        ("support.a2_deg".to_string(), 105.0),
    ];
    let scene = squeal::Scene::parse_with(&src, &path, &set).unwrap();
    let settings = squeal::simulation::scene_settings(&scene);
    assert_eq!(settings.solver.max_steps, 50_000_000);
    let sim = squeal::Simulation::new(&scene.model).settings(settings.clone());
    let y0 = sim.initial_state().unwrap();
    let err = squeal::ode::run(&scene.model, &settings, &y0, &mut Discard).unwrap_err();
    let RunError::Diverged {
        t, reason, state, ..
    } = err
    else {
        panic!("{err}")
    };
    let Diverged::Chatter { steps, .. } = reason else {
        panic!("{reason}")
    };
    assert!(steps <= squeal::ode::MAX_CRAWL, "{steps}");
    assert!((0.0075..0.0085).contains(&t), "t = {t}");
    let slip = scene.model.disc_speed - state[3];
    assert!(slip.abs() <= 1e-6 * scene.model.disc_speed, "slip {slip}");
    // The whole run (with the guard above the backend) names the sticking pad.
    let e = sim.run(squeal::Backend::Ode, &mut Discard).unwrap_err();
    assert!(matches!(e, RunError::Sticks { .. }), "{e}");
}

// ---- Issue 22: every command reads, locks and checks alike; merge refuses what it cannot
// trust; bounded work; no null. ----

/// Every command that reads a scene, with small budgets, writing into `out` (`check`
/// writes nothing).
fn commands<'a>(scene: &'a str, out: &'a str) -> Vec<Vec<&'a str>> {
    vec![
        vec!["check", scene],
        vec!["run", scene, "--no-csv", "--out", out],
        vec!["report", scene, "--out", out],
        vec!["stability", scene, "--out", out],
        vec!["compare", scene, "--out", out],
        vec!["correlate", scene, "--out", out],
        vec!["cycle", scene, "--from", "0.001", "--out", out],
        vec![
            "bifurcation",
            scene,
            "--param",
            "friction.mu=0.3:0.31:0.01",
            "--out",
            out,
        ],
        vec!["sweep", scene, "--mu", "0.3", "--out", out],
    ]
}

/// Run `args`, killed after `limit` (a hang is a failure, not a stuck test).
fn run_within(args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(BIN)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{args:?} still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.wait_with_output().unwrap()
}

/// Issue 22 item 1: one reader for every command: a FIFO is refused at once (it would
/// hang), /dev/zero and a 2 MB scene are refused by size, invalid UTF-8 names its line and
/// column; exit 2 and no output directory, on every command.
#[test]
fn every_command_reads_the_scene_through_the_one_reader() {
    let s = Scratch::new("reader");
    let fifo = s.join("fifo.toml");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let big = s.join("big.toml");
    let mut text = std::fs::read_to_string(repo("scenes/paper/case3.toml")).unwrap();
    text.push_str(&format!("# {}\n", "x".repeat(2_000_000)));
    std::fs::write(&big, text).unwrap();
    let bad = s.join("utf8.toml");
    let mut bytes = std::fs::read(repo("scenes/paper/case3.toml")).unwrap();
    bytes.extend_from_slice(b"# caf\xe9\n");
    std::fs::write(&bad, &bytes).unwrap();
    let lines = bytes.iter().filter(|&&b| b == b'\n').count();
    let out = s.join("out");
    for (scene, words) in [
        (fifo.clone(), "not a regular file".to_string()),
        (PathBuf::from("/dev/zero"), "not a regular file".into()),
        (big.clone(), "too large: 2".into()),
        (bad.clone(), format!("utf8.toml:{lines}:6: invalid UTF-8")),
    ] {
        for args in commands(scene.to_str().unwrap(), out.to_str().unwrap()) {
            let o = run_within(&args, Duration::from_secs(20));
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
            assert!(e.contains(&words), "{args:?}: {e}");
            assert!(!out.exists(), "{args:?} created its --out");
        }
    }
}

/// Issue 22 item 2: every command locks and checks its --out before any work: a busy
/// directory (another run holds its lock) fails at once with exit 1 "in use", `cycle` and
/// `bifurcation` too, and nothing is written into it.
#[test]
fn every_command_locks_its_output_directory_first() {
    let s = Scratch::new("busy");
    let out = s.join("out");
    let held = squeal::output::RunDir::create(&out).unwrap();
    let scene = repo("scenes/paper/case3.toml");
    for args in commands(scene.to_str().unwrap(), out.to_str().unwrap())
        .into_iter()
        .skip(1)
    {
        let t0 = Instant::now();
        let o = run_within(&args, Duration::from_secs(60));
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert!(e.contains("in use"), "{args:?}: {e}");
        assert!(t0.elapsed() < Duration::from_secs(5), "{args:?} computed first");
        let names = listing(&out);
        assert!(names.iter().all(|n| n.starts_with('.')), "{args:?}: {names:?}");
    }
    drop(held);
}

/// Issue 22 item 2: a read-only --out fails at once on `cycle` and `bifurcation` (they
/// used to compute for seconds first), naming the path.
#[test]
fn cycle_and_bifurcation_into_a_read_only_directory_fail_at_once() {
    let s = Scratch::new("ro-late");
    let t = s.join("T");
    std::fs::create_dir(&t).unwrap();
    let m = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", t.to_str().unwrap()])
        .output();
    if !m.as_ref().is_ok_and(|o| o.status.success()) {
        println!("SKIPPED: cannot mount a tmpfs here");
        return;
    }
    let _mount = Mount(t.clone());
    let scene = repo("scenes/cycle/case4-c30.toml");
    let d = t.join("D");
    for args in commands(scene.to_str().unwrap(), d.to_str().unwrap())
        .into_iter()
        .skip(1)
    {
        let t0 = Instant::now();
        let o = run_within(&args, Duration::from_secs(60));
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert!(e.contains(d.to_str().unwrap()) && e.contains("Read-only"), "{e}");
        assert!(t0.elapsed() < Duration::from_secs(5), "{args:?} computed first");
    }
}

/// Issue 22 item 3: `report --transient` is checked as `run`'s is.
#[test]
fn report_transient_outside_the_run_is_refused() {
    let d = Scratch::new("report-transient");
    let scene = repo("scenes/paper/case3.toml");
    let out = d.join("out");
    for v in ["-1", "nan", "inf", "0.01", "0.02"] {
        let arg = format!("--transient={v}");
        let o = run(&[
            "report",
            scene.to_str().unwrap(),
            &arg,
            "--out",
            out.to_str().unwrap(),
        ]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{arg}: {e}");
        assert!(e.contains("--transient") && e.contains("t_end = 0.01 s"), "{e}");
        assert!(!out.exists());
    }
}

/// A sweep of case 3 over mu in `shards` shards, written to `dir/shard-K-of-N` by `sweep
/// --shard`; returns the shard directories.
fn sharded_sweep(dir: &Path, shards: usize) -> Vec<PathBuf> {
    let scene = repo("scenes/paper/case3.toml");
    (1..=shards)
        .map(|k| {
            let d = dir.join(format!("s{k}"));
            let o = run(&[
                "sweep",
                scene.to_str().unwrap(),
                "--mu",
                "0.3:0.4:0.02",
                "--set",
                "t_end=0.001",
                "--shard",
                &format!("{k}/{shards}"),
                "--out",
                d.to_str().unwrap(),
            ]);
            assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
            d
        })
        .collect()
}

/// Issue 22 item 4: merge refuses an --out that is one of its shards (it would overwrite
/// it), a shard cell that is NaN or not a number, a hand-edited swept value, and a
/// truncated shard; each message names the directory or file and the field.
#[test]
fn merge_refuses_what_it_cannot_trust() {
    let s = Scratch::new("merge");
    let dirs = sharded_sweep(&s.0, 2);
    let args = |out: &Path, dirs: &[PathBuf]| {
        let mut a: Vec<String> = vec!["merge".into()];
        a.extend(dirs.iter().map(|d| d.display().to_string()));
        a.extend(["--out".into(), out.display().to_string()]);
        a
    };
    let merge = |out: &Path, dirs: &[PathBuf]| {
        let a = args(out, dirs);
        run(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let before = std::fs::read(dirs[0].join("sweep.csv")).unwrap();
    let o = merge(&dirs[0], &dirs);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("is also a shard"), "{}", stderr(&o));
    assert_eq!(std::fs::read(dirs[0].join("sweep.csv")).unwrap(), before);
    // The good merge works.
    let o = merge(&s.join("m"), &dirs);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));

    let csv = dirs[1].join("sweep.csv");
    let good = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = good.lines().next().unwrap().split(',').collect();
    let row: Vec<&str> = good.lines().nth(1).unwrap().split(',').collect();
    let pp = header.iter().position(|h| h.ends_with(".pp")).unwrap();
    for (cell, col, words) in [
        ("NaN", pp, "is not a finite number"),
        ("0.5x", pp, "is not a finite number"),
        ("0.9", 1, "is not grid point 1's value"),
    ] {
        let mut edited = row.clone();
        edited[col] = cell;
        std::fs::write(&csv, good.replacen(&row.join(","), &edited.join(","), 1)).unwrap();
        let o = merge(&s.join("m2"), &dirs);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{e}");
        assert!(
            e.contains(&format!("{}: line 2, column `{}`", csv.display(), header[col])),
            "{e}"
        );
        assert!(e.contains(words), "{e}");
        assert!(!s.join("m2").exists());
    }
    // A truncated shard names its directory and the point it lacks.
    let lines: Vec<&str> = good.lines().collect();
    std::fs::write(&csv, lines[..lines.len() - 1].join("\n") + "\n").unwrap();
    let o = merge(&s.join("m2"), &dirs);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains(&format!("{} (shard 2/2)", dirs[1].display())), "{e}");
    assert!(e.contains("is missing: truncated?"), "{e}");
    // A shard of another sweep names the field that differs.
    std::fs::write(&csv, &good).unwrap();
    let json = dirs[1].join("sweep.json");
    let m = std::fs::read_to_string(&json).unwrap();
    std::fs::write(&json, m.replace("\"transient_s\": 0.0", "\"transient_s\": 0.001")).unwrap();
    let o = merge(&s.join("m2"), &dirs);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("differ in transient_s"), "{e}");
    assert!(e.contains(&dirs[1].display().to_string()), "{e}");
}

/// Issue 22 item 5: a Slurm array task onto a full disk leaves no empty --out behind, and a
/// heat map that cannot be written is named by its final path, not the staging one.
#[test]
fn full_disk_sweeps_name_final_paths_and_leave_nothing() {
    let s = Scratch::new("enospc-sweep");
    let t = s.join("T");
    std::fs::create_dir(&t).unwrap();
    let m = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs", t.to_str().unwrap()])
        .output();
    if !m.as_ref().is_ok_and(|o| o.status.success()) {
        println!("SKIPPED: cannot mount a tmpfs here");
        return;
    }
    let _mount = Mount(t.clone());
    let avail = || {
        let o = Command::new("df")
            .args(["--output=avail", "-B1", t.to_str().unwrap()])
            .output()
            .unwrap();
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .nth(1)
            .unwrap()
            .trim()
            .parse::<usize>()
            .unwrap()
    };
    // Full: room for directories (no data blocks on a tmpfs), none for sweep.csv.
    std::fs::write(t.join("filler"), vec![0u8; avail()]).unwrap();
    let scene = repo("scenes/paper/case3.toml");
    let out = t.join("OUT");
    let o = Command::new(BIN)
        .args(["sweep", scene.to_str().unwrap(), "--mu", "0.3,0.35"])
        .args(["--set", "t_end=0.0005", "--out", out.to_str().unwrap()])
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "2")
        .output()
        .unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("No space left"), "{e}");
    assert_eq!(listing(&t), ["filler"], "left behind: {e}");
    // Room for sweep.csv and sweep.json (a page each), not for the heat maps: the map's
    // failure names OUT/map-*.svg.
    std::fs::remove_file(t.join("filler")).unwrap();
    std::fs::write(t.join("filler"), vec![0u8; avail() - 12 * 1024]).unwrap();
    let o = run(&[
        "sweep",
        scene.to_str().unwrap(),
        "--a1",
        "100,110",
        "--a2",
        "100,110",
        "--set",
        "t_end=0.0005",
        "--out",
        out.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(!e.contains(".squeal-staging"), "{e}");
    assert!(e.contains(&format!("{}/map-", out.display())), "{e}");
    assert_eq!(listing(&t), ["filler"], "left behind: {e}");
}

/// Issue 22 items 6-8: override keys and values: indices and entries of general scenes'
/// lists, absent pairs, messages in the shortest round-trip form, the same accept/reject
/// decision as the file itself.
#[test]
fn set_keys_reach_every_entry_and_decide_as_the_file_does() {
    let s = Scratch::new("set-keys");
    let case3 = repo("scenes/paper/case3.toml");
    let c3 = case3.to_str().unwrap();
    let check = |args: &[&str]| {
        let mut a = vec!["check"];
        a.extend(args);
        run(&a)
    };
    let o = check(&[c3, "--set", "contact.k[1.5]=3"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("`contact.k[1.5]` is not a scene key: the index `1.5` is not a whole number"), "{e}");
    // `contact.c[1]` on a scene without `c`: the other dashpot stays 0.
    let o = check(&[c3, "--set", "contact.c[1]=5"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("contact.c[1] = 5"));
    // An entry of a general scene by position or by (dotted) name, as the edited file gives.
    let two = repo("scenes/caliper/two-pad.toml");
    let edited = s.join("edited.toml");
    let src = std::fs::read_to_string(&two).unwrap();
    let at = src.find("name = \"inner.k2\"").unwrap();
    let k_at = at + src[at..].find("k = 2.0e7").unwrap();
    let mut e_src = src.clone();
    e_src.replace_range(k_at..k_at + "k = 2.0e7".len(), "k = 3.5e7");
    std::fs::write(&edited, &e_src).unwrap();
    let want = String::from_utf8_lossy(&check(&[edited.to_str().unwrap()]).stdout)
        .replace(edited.to_str().unwrap(), "");
    for key in ["springs[1].k=3.5e7", "springs.inner.k2.k=3.5e7"] {
        let o = check(&[two.to_str().unwrap(), "--set", key]);
        assert_eq!(o.status.code(), Some(0), "{key}: {}", stderr(&o));
        let got = String::from_utf8_lossy(&o.stdout).replace(two.to_str().unwrap(), "");
        let got: String = got.lines().filter(|l| !l.starts_with("set by")).collect::<Vec<_>>().join("\n");
        assert_eq!(got.trim_end(), want.trim_end(), "{key}");
    }
    let o = check(&[two.to_str().unwrap(), "--set", "springs.nope.k=1"]);
    assert!(stderr(&o).contains("no entry named `nope` in `springs` (names: inner.k1"), "{}", stderr(&o));
    // Values in messages: the shortest round-trip form, never 300 digits.
    let o = check(&[c3, "--set", "friction.mu=-1e300"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("-1e300") && e.len() < 400, "{e}");
    // A whole number for an integer key however written; a fraction is refused as such.
    let o = check(&[c3, "--set", "solver.max_steps=9e15"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = check(&[c3, "--set", "solver.max_steps=1.5"]);
    assert!(stderr(&o).contains("takes a whole number (got 1.5)"), "{}", stderr(&o));
    // An overflowing friction force blames friction.mu, not a contact stiffness.
    let out = s.join("b");
    let o = run(&["bifurcation", c3, "--param", "friction.mu=1e308:1e308:1", "--out", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("friction.mu") && !e.contains("contact.k"), "{e}");
    // mu = 9223372036854775808 (past i64): one decision with and without overrides.
    let big = s.join("big-mu.toml");
    let src3 = std::fs::read_to_string(&case3).unwrap();
    let line = src3.lines().find(|l| l.starts_with("mu = ")).unwrap();
    std::fs::write(&big, src3.replace(line, "mu = 9223372036854775808")).unwrap();
    let b = big.to_str().unwrap();
    let plain = check(&[b]).status.code();
    for extra in [&["--set", "t_end=0.005"][..], &["--set", "disc.speed=1"]] {
        let mut a = vec![b];
        a.extend(extra);
        let o = check(&a);
        assert_eq!(o.status.code(), plain, "{extra:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("too large"), "{}", stderr(&o));
    }
    let o = run(&["sweep", b, "--set", "t_end=0.0005", "--out", s.join("sw").to_str().unwrap()]);
    assert!(!stderr(&o).contains("u64"), "{}", stderr(&o));
}

/// Issue 23 item 6: `--set` on every command, recorded as `"overrides"` in its JSON.
#[test]
fn set_is_recorded_in_every_output_json() {
    let s = Scratch::new("set-json");
    let scene = repo("scenes/paper/case4.toml");
    let sc = scene.to_str().unwrap();
    for (cmd, extra, file) in [
        ("stability", vec![], "stability.json"),
        ("compare", vec![], "compare.json"),
        ("correlate", vec![], "correlate.json"),
        ("bifurcation", vec!["--param", "friction.mu=0.3:0.32:0.01"], "bifurcation.json"),
    ] {
        let out = s.join(cmd);
        let mut a = vec![cmd, sc, "--set", "support.c=2", "--set", "contact.c=1", "--out", out.to_str().unwrap()];
        a.extend(extra);
        let o = run(&a);
        // compare may disagree (exit 4) and still writes its file.
        assert!(matches!(o.status.code(), Some(0 | 4)), "{cmd}: {}", stderr(&o));
        let text = std::fs::read_to_string(out.join(file)).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(
            v["overrides"],
            serde_json::json!({"support.c": 2.0, "contact.c": 1.0}),
            "{cmd}"
        );
        assert!(!text.contains("null"), "{cmd}: null in {file}");
    }
}

/// Issue 22 item 10: stability.json never holds null (a stable scene: no onset, mechanism
/// or unstable frequency; they are left out).
#[test]
fn stability_json_holds_no_null() {
    let s = Scratch::new("no-null");
    for scene in ["scenes/paper/case1.toml", "scenes/paper/case3.toml"] {
        let out = s.join("o");
        let o = run(&["stability", repo(scene).to_str().unwrap(), "--mu", "0:0.5:0.1", "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let text = std::fs::read_to_string(out.join("stability.json")).unwrap();
        assert!(!text.contains("null"), "{scene}: {text}");
        serde_json::from_str::<serde_json::Value>(&text).unwrap();
    }
}

/// Issue 22 item 9: bounded work: a --mu grid whose stability.json would pass 64 MiB is
/// refused at once with the estimate; a support spring the adaptive ODE cannot cross
/// within its step budget is refused before the run, naming solver.max_steps.
#[test]
fn unbounded_work_is_refused_up_front() {
    let s = Scratch::new("bounded");
    let out = s.join("o");
    let case3 = repo("scenes/paper/case3.toml");
    let t0 = Instant::now();
    let o = run(&["stability", case3.to_str().unwrap(), "--mu", "0:0.999999:1e-6", "--out", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("MB of stability.json") && e.contains("at most"), "{e}");
    assert!(t0.elapsed() < Duration::from_secs(5));
    assert!(!out.exists());
    let t0 = Instant::now();
    let case1 = repo("scenes/paper/case1.toml");
    let o = run(&["run", case1.to_str().unwrap(), "--set", "support.k=1.7e19", "--no-csv", "--out", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("solver.max_steps") && e.contains("needs at least"), "{e}");
    assert!(t0.elapsed() < Duration::from_secs(5));
    // A budget the run exhausts although it passes the bound is a stop, not a divergence.
    let o = run(&["run", case3.to_str().unwrap(), "--set", "solver.max_steps=1000", "--no-csv", "--out", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(e.contains("simulation stopped at t =") && e.contains("too many steps (1000)"), "{e}");
}
