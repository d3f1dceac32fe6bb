//! `squeal propensity`: the probability of instability against the closed form of a uniform
//! friction coefficient, reproducibility across --jobs, shards and Slurm array tasks, the
//! merge of propensity shards and its refusals, and bad input.

mod common;

use common::cli::{bin, listing, repo, run, stderr, Scratch};
use serde_json::Value;
use std::path::Path;

const CASE4: &str = "scenes/paper/case4.toml";
const MU: &str = "friction.mu=uniform:0.1:0.2";

/// Case 4's critical mu from the eigenvalue analysis (the loci's located root over mu).
fn critical_mu() -> (f64, f64) {
    let scene = squeal::Scene::load(&repo(CASE4)).unwrap();
    let mus: Vec<f64> = (0..=10).map(|k| 0.1 + 0.01 * k as f64).collect();
    let l = squeal::analysis::stability::loci(&scene.model, &mus);
    let c = &l.changes[0];
    assert_eq!(c.becomes, "unstable");
    (c.mu, c.mu_tolerance)
}

/// Run `squeal propensity` on case 4 with `extra` arguments into `out`; panics unless exit 0.
fn propensity(out: &Path, extra: &[&str]) -> String {
    let scene = repo(CASE4);
    let mut args = vec!["propensity", scene.to_str().unwrap(), "--dist", MU, "--out", out.to_str().unwrap()];
    args.extend(extra);
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    String::from_utf8(o.stdout).unwrap()
}

fn json(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("propensity.json")).unwrap()).unwrap()
}

fn read(dir: &Path, f: &str) -> Vec<u8> {
    std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(f).display()))
}

/// p equals (0.2 - mu_c) / 0.1 within its 95 % interval for two seeds, and draw by draw
/// the verdict is the closed form's: unstable above mu_c, neutral (undamped) below.
#[test]
fn uniform_mu_gives_the_closed_form_probability() {
    let (mu_c, tol) = critical_mu();
    assert!((mu_c - 0.1167842232).abs() < 1e-8, "{mu_c}");
    let exact = (0.2 - mu_c) / 0.1;
    let s = Scratch::new("prop-closed");
    for seed in ["1", "2"] {
        let out = s.join(seed);
        propensity(&out, &["--samples", "3000", "--seed", seed, "--no-figures"]);
        let j = json(&out);
        let r = &j["results"];
        let p = r["p_unstable"].as_f64().unwrap();
        let ci = [r["p_unstable_ci95"][0].as_f64().unwrap(), r["p_unstable_ci95"][1].as_f64().unwrap()];
        assert!(ci[0] <= exact && exact <= ci[1], "seed {seed}: closed form {exact} outside [{}, {}] (p {p})", ci[0], ci[1]);
        assert!(ci[1] - ci[0] < 0.03, "{ci:?}");
        assert_eq!(r["draws"], 3000);
        // Every draw: its mu from the CSV, its verdict the closed form's.
        let mut rd = csv::Reader::from_path(out.join("propensity.csv")).unwrap();
        let (mut unstable, mut resolved, mut n) = (0, 0, 0);
        for rec in rd.records() {
            let rec = rec.unwrap();
            let mu: f64 = rec[1].parse().unwrap();
            assert!((0.1..0.2).contains(&mu), "{mu}");
            n += 1;
            let v = &rec[2];
            if v == "unresolved" {
                // Only where the two modes merge, within their error discs of the root.
                assert!((mu - mu_c).abs() < 1e-4, "unresolved at mu {mu}");
                continue;
            }
            resolved += 1;
            if mu > mu_c + tol {
                assert_eq!(v, "unstable", "mu {mu}");
                assert_eq!(&rec[6], "mode-coupling");
            } else if mu < mu_c - tol {
                assert_eq!(v, "neutral", "mu {mu}");
            }
            unstable += usize::from(v == "unstable");
        }
        assert_eq!(n, 3000);
        assert_eq!(r["unstable"].as_u64().unwrap(), unstable as u64);
        assert_eq!(r["resolved"].as_u64().unwrap(), resolved as u64);
        assert_eq!(p, unstable as f64 / resolved as f64);
    }
    assert_ne!(read(&s.join("1"), "propensity.csv"), read(&s.join("2"), "propensity.csv"));
}

/// The same bytes for --jobs 1 and --jobs 2, for 3 merged shards, and for 3 "array tasks"
/// (Slurm variables set by hand) merged; a merge refuses missing, repeated and foreign
/// shards and an --out that is a shard.
#[test]
fn jobs_shards_and_array_tasks_give_the_same_bytes() {
    let s = Scratch::new("prop-bytes");
    let base = ["--samples", "600", "--seed", "7"];
    propensity(&s.join("j1"), &[&base[..], &["--jobs", "1"]].concat());
    propensity(&s.join("j2"), &[&base[..], &["--jobs", "2"]].concat());
    let files = ["propensity.csv", "propensity.json", "propensity-modes.svg", "propensity-histograms.svg", "propensity-correlation.svg"];
    for f in files {
        assert_eq!(read(&s.join("j1"), f), read(&s.join("j2"), f), "{f}");
    }
    for k in 1..=3 {
        let shard = format!("{k}/3");
        propensity(&s.join(&format!("s{k}")), &[&base[..], &["--shard", &shard, "--jobs", "1"]].concat());
        assert_eq!(json(&s.join(&format!("s{k}")))["shard"]["k"], k);
    }
    let merged = s.join("merged");
    let o = run(&["merge", s.join("s2").to_str().unwrap(), s.join("s1").to_str().unwrap(), s.join("s3").to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in files {
        assert_eq!(read(&s.join("j1"), f), read(&merged, f), "merged {f}");
    }
    // Array tasks: Slurm's variables, no --shard: OUT/shard-K-of-3/.
    let arr = s.join("array");
    for id in ["0", "1", "2"] {
        let o = bin()
            .args(["propensity", repo(CASE4).to_str().unwrap(), "--dist", MU, "--out", arr.to_str().unwrap()])
            .args(base)
            .env("SLURM_ARRAY_TASK_ID", id)
            .env("SLURM_ARRAY_TASK_MIN", "0")
            .env("SLURM_ARRAY_TASK_MAX", "2")
            .env("SLURM_ARRAY_TASK_COUNT", "3")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert_eq!(listing(&arr), ["shard-1-of-3", "shard-2-of-3", "shard-3-of-3"]);
    let shard = |k: usize| arr.join(format!("shard-{k}-of-3"));
    assert_eq!(read(&shard(2), "propensity.csv"), read(&s.join("s2"), "propensity.csv"));
    let m2 = s.join("merged-array");
    let o = run(&["merge", shard(1).to_str().unwrap(), shard(2).to_str().unwrap(), shard(3).to_str().unwrap(), "--out", m2.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read(&s.join("j1"), "propensity.json"), read(&m2, "propensity.json"));
    assert_eq!(read(&s.join("j1"), "propensity.csv"), read(&m2, "propensity.csv"));

    // Refusals: exit 2, naming the shard; nothing written.
    let refuse = |args: &[&str], want: &str| {
        let out = s.join("refused");
        let mut a = vec!["merge"];
        a.extend(args);
        a.extend(["--out", out.to_str().unwrap()]);
        let o = run(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    };
    let p = |d: &str| s.join(d).to_str().unwrap().to_string();
    let (s1, s2, s3) = (p("s1"), p("s2"), p("s3"));
    refuse(&[&s1, &s3], "1 of 3 shards missing: 2/3 (shard-2-of-3)");
    refuse(&[&s1, &s2, &s3, &s2], "shard 2/3 given twice");
    // Another seed's shard.
    propensity(&s.join("other"), &["--samples", "600", "--seed", "8", "--shard", "2/3"]);
    refuse(&[&s1, &p("other"), &s3], "differ in seed");
    // A full study is not a shard of this one.
    refuse(&[&s1, &s2, &s3, &p("j1")], "shard counts differ");
    // A hand-edited drawn value.
    let csv = std::fs::read_to_string(s.join("s3").join("propensity.csv")).unwrap();
    let line = csv.lines().nth(1).unwrap();
    let mu = line.split(',').nth(1).unwrap();
    std::fs::write(s.join("s3").join("propensity.csv"), csv.replacen(mu, "0.15", 1)).unwrap();
    refuse(&[&s1, &s2, &s3], "is not draw 2's value");
    std::fs::write(s.join("s3").join("propensity.csv"), csv.replacen(mu, "NaN", 1)).unwrap();
    refuse(&[&s1, &s2, &s3], "is not a finite number");
    std::fs::write(s.join("s3").join("propensity.csv"), &csv).unwrap();
    // Sweep and propensity shards together; --out a shard.
    let sw = s.join("sweep");
    let o = run(&["sweep", repo(CASE4).to_str().unwrap(), "--mu", "0.1,0.2", "--shard", "1/2", "--out", sw.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    refuse(&[&s1, sw.to_str().unwrap()], "not merged together");
    let o = run(&["merge", &s1, &s2, &s3, "--out", &s2]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("is also a shard"), "{}", stderr(&o));
}

/// Bad input: exit 2 with a message naming the argument; no output directory.
#[test]
fn bad_input_exits_2_naming_the_argument() {
    let s = Scratch::new("prop-bad");
    let out = s.join("out");
    let scene = repo(CASE4);
    let sc = scene.to_str().unwrap();
    for (args, want) in [
        (vec!["--dist", "friction.mu=uniform:0.2:0.1"], "--dist `friction.mu=uniform:0.2:0.1`: uniform needs A < B"),
        (vec!["--dist", "friction.mu=normal:0.3:0"], "standard deviation must be > 0"),
        (vec!["--dist", "contact.k=lognormal:-1:2"], "MEAN must be > 0"),
        (vec!["--dist", "friction.mu=triangular:0.1:0.3:0.2"], "A <= MODE <= B"),
        (vec!["--dist", "friction.mu=beta:1:2"], "is not a distribution"),
        (vec!["--dist", "friction.mu"], "expected KEY=DIST"),
        (vec!["--dist", "pad.colour=uniform:1:2"], "--dist `pad.colour`"),
        (vec!["--dist", "friction.law=uniform:1:2"], "--dist `friction.law`"),
        (vec!["--dist", MU, "--dist", "friction.mu=uniform:0.3:0.4"], "drawn twice"),
        (vec!["--dist", MU, "--set", "friction.mu=0.3"], "both drawn and a --set key"),
        (vec!["--dist", MU, "--shard", "4/3"], "--shard"),
    ] {
        let mut a = vec!["propensity", sc, "--samples", "10", "--seed", "1", "--out", out.to_str().unwrap()];
        a.extend(&args);
        let o = run(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "{args:?}");
    }
    let o = run(&["propensity", sc, "--dist", MU, "--samples", "0", "--seed", "1", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--samples"), "{}", stderr(&o));
    let o = bin()
        .args(["propensity", sc, "--dist", MU, "--samples", "10", "--seed", "1", "--out", out.to_str().unwrap()])
        .env("SLURM_ARRAY_TASK_ID", "x")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("SLURM_ARRAY_TASK_ID"), "{}", stderr(&o));
}

/// Draws the scene rejects (a normal mass below zero) are counted as invalid and left out
/// of p; every draw is counted once; a log-normal key has the mean and SD given (of the
/// variable), within 5 standard errors.
#[test]
fn invalid_draws_are_counted_apart_and_lognormal_has_the_given_moments() {
    let s = Scratch::new("prop-invalid");
    let out = s.join("mass");
    let o = run(&[
        "propensity", repo(CASE4).to_str().unwrap(), "--dist", "pad.mass=normal:0.8:0.5",
        "--dist", "contact.k=lognormal:1e7:2e6", "--samples", "2000", "--seed", "3", "--out",
        out.to_str().unwrap(), "--no-figures",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = json(&out)["results"].clone();
    let n = |k: &str| r[k].as_u64().unwrap();
    // P(mass <= 0) = Phi(-1.6) = 0.0548: about 110 of 2000.
    assert!(n("invalid") > 60 && n("invalid") < 170, "{r}");
    assert_eq!(
        n("resolved") + n("unresolved") + n("no_equilibrium") + n("invalid") + n("failed"),
        2000
    );
    assert_eq!(n("resolved"), n("stable") + n("neutral") + n("unstable"));
    assert_eq!(r["p_unstable"].as_f64().unwrap(), n("unstable") as f64 / n("resolved") as f64);
    let mut rd = csv::Reader::from_path(out.join("propensity.csv")).unwrap();
    let mut ks = Vec::new();
    for rec in rd.records() {
        let rec = rec.unwrap();
        let mass: f64 = rec[1].parse().unwrap();
        assert_eq!(&rec[3] == "invalid", mass <= 0.0, "mass {mass}: {}", &rec[3]);
        ks.push(rec[2].parse::<f64>().unwrap());
    }
    let mean = ks.iter().sum::<f64>() / ks.len() as f64;
    let sd = (ks.iter().map(|k| (k - mean).powi(2)).sum::<f64>() / (ks.len() - 1) as f64).sqrt();
    assert!((mean - 1e7).abs() < 5.0 * 2e6 / (2000f64).sqrt(), "mean {mean}");
    assert!((sd - 2e6).abs() < 0.15 * 2e6, "sd {sd}");
    assert!(ks.iter().all(|k| *k > 0.0));
}
