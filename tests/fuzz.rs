//! Fuzzing the scene parser on stable Rust (issue 10): property-based mutation (proptest) of
//! the bundled scenes through the full parse-and-validate path, `Scene::parse`. No input may
//! panic, and every rejection must name a key, a line or a byte offset. Inputs that once
//! failed are kept in tests/fuzz-corpus/ and replayed.
//!
//! The seed is fixed so CI is reproducible; set SQUEAL_FUZZ_SEED (a u64) to explore
//! elsewhere and SQUEAL_FUZZ_CASES to run more cases.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use proptest::strategy::ValueTree;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// Every bundled scene (scenes/**/*.toml), sorted, with its text.
fn bundled() -> Vec<(PathBuf, String)> {
    fn walk(d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "toml") {
                out.push(p);
            }
        }
    }
    let mut v = Vec::new();
    walk(&repo("scenes"), &mut v);
    v.sort();
    assert!(v.len() >= 9, "bundled scenes: {v:?}");
    v.into_iter()
        .map(|p| {
            let s = std::fs::read_to_string(&p).unwrap();
            (p, s)
        })
        .collect()
}

/// Whether a rejection names where: `file:line:col`, a key, or a byte offset.
fn names_a_place(msg: &str, path: &Path) -> bool {
    let rest = msg.strip_prefix(&path.display().to_string()).unwrap_or(msg);
    let line_col = rest.strip_prefix(':').is_some_and(|r| {
        let mut it = r.splitn(3, ':');
        let (l, c) = (it.next().unwrap_or(""), it.next().unwrap_or(""));
        !l.is_empty()
            && l.bytes().all(|b| b.is_ascii_digit())
            && !c.is_empty()
            && c.bytes().all(|b| b.is_ascii_digit())
    });
    line_col || rest.contains("key `") || rest.contains("byte ")
}

/// Parse `src` as the scene at `path`: Ok, or an error that names a place.
fn check(src: &str, path: &Path) -> Result<(), String> {
    let r = std::panic::catch_unwind(|| squeal::Scene::parse(src, path).map(|_| ()));
    match r {
        Err(_) => Err("Scene::parse panicked".into()),
        Ok(Ok(())) => Ok(()),
        Ok(Err(e)) => {
            let msg = e.to_string();
            if names_a_place(&msg, path) {
                Ok(())
            } else {
                Err(format!(
                    "rejection names no key, line or byte offset: {msg}"
                ))
            }
        }
    }
}

/// Values a number may be swapped for.
const EXTREMES: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "-1e308",
    "1e-308",
    "5e-324",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "+inf",
    "0.0",
    "-0.0",
    "1e400",
    "99999999999999999999",
    "-9223372036854775809",
    "1e20",
    "1e-20",
    "true",
    "\"x\"",
    "[]",
    "[1e7, 1e7, 1e7]",
    "[0.0, 0.0, 99.0]",
    "{}",
    "\"\"",
];

/// One mutation of a scene's text.
#[derive(Clone, Debug)]
enum Mutation {
    DeleteLine(usize),
    DuplicateLine(usize),
    /// Replace the n-th number with an extreme value.
    SwapNumber(usize, usize),
    /// Replace the n-th number with a long string of `len` characters.
    HugeString(usize, usize),
    /// Cut the text to this fraction (per mille) of its length.
    Truncate(u16),
    /// Flip one of the low 7 bits of an ASCII byte (the text stays valid UTF-8: invalid
    /// UTF-8 is left out until issue 10 item 12, byte offsets for it, is merged).
    FlipByte(usize, u8),
    /// Append a copy of the n-th table (its header and body).
    DuplicateTable(usize),
    /// Insert a line of text before the n-th line.
    InsertLine(usize, usize),
}

const INSERTS: &[&str] = &[
    "[pad]",
    "[[contact]]",
    "mass = 1.0",
    "unknown = 1",
    "= 1",
    "k = [1e7, 1e7, 1e7]",
    "point = [-0.06, 0.0, 99.0]",
    "a.b.c = 1",
    "\"quoted key\" = 2",
    "x = \"unterminated",
    "[",
    "]]",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::DeleteLine),
        any::<usize>().prop_map(Mutation::DuplicateLine),
        (any::<usize>(), 0..EXTREMES.len()).prop_map(|(n, v)| Mutation::SwapNumber(n, v)),
        (any::<usize>(), 1usize..200_000).prop_map(|(n, l)| Mutation::HugeString(n, l)),
        (0u16..1000).prop_map(Mutation::Truncate),
        (any::<usize>(), 0u8..7).prop_map(|(n, b)| Mutation::FlipByte(n, b)),
        any::<usize>().prop_map(Mutation::DuplicateTable),
        (any::<usize>(), 0..INSERTS.len()).prop_map(|(n, k)| Mutation::InsertLine(n, k)),
    ]
}

/// Byte ranges of the numbers in `s` (a digit run with its sign, point and exponent).
fn numbers(s: &str) -> Vec<(usize, usize)> {
    let b = s.as_bytes();
    let mut v = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit() && (i == 0 || !b[i - 1].is_ascii_alphanumeric());
        if starts {
            let mut a = i;
            if a > 0 && (b[a - 1] == b'-' || b[a - 1] == b'+') {
                a -= 1;
            }
            let mut e = i;
            while e < b.len()
                && (b[e].is_ascii_digit()
                    || b[e] == b'.'
                    || b[e] == b'e'
                    || b[e] == b'E'
                    || ((b[e] == b'-' || b[e] == b'+') && matches!(b[e - 1], b'e' | b'E')))
            {
                e += 1;
            }
            v.push((a, e));
            i = e;
        } else {
            i += 1;
        }
    }
    v
}

fn apply(src: &str, m: &Mutation) -> String {
    let lines: Vec<&str> = src.lines().collect();
    let at = |n: usize, len: usize| if len == 0 { 0 } else { n % len };
    match *m {
        Mutation::DeleteLine(n) => {
            let k = at(n, lines.len());
            let mut l = lines.clone();
            if !l.is_empty() {
                l.remove(k);
            }
            l.join("\n")
        }
        Mutation::DuplicateLine(n) => {
            let k = at(n, lines.len());
            let mut l = lines.clone();
            if let Some(x) = lines.get(k) {
                l.insert(k, x);
            }
            l.join("\n")
        }
        Mutation::SwapNumber(n, v) | Mutation::HugeString(n, v) => {
            let nums = numbers(src);
            if nums.is_empty() {
                return src.to_string();
            }
            let (a, e) = nums[at(n, nums.len())];
            let with = match m {
                Mutation::SwapNumber(..) => EXTREMES[v].to_string(),
                _ => format!("\"{}\"", "9".repeat(v)),
            };
            format!("{}{with}{}", &src[..a], &src[e..])
        }
        Mutation::Truncate(per_mille) => {
            let mut k = src.len() * per_mille as usize / 1000;
            while !src.is_char_boundary(k) {
                k -= 1;
            }
            src[..k].to_string()
        }
        Mutation::FlipByte(n, bit) => {
            let mut b = src.as_bytes().to_vec();
            if b.is_empty() {
                return String::new();
            }
            let k = at(n, b.len());
            if b[k].is_ascii() {
                b[k] ^= 1 << bit;
            }
            String::from_utf8(b).expect("ASCII stays ASCII")
        }
        Mutation::DuplicateTable(n) => {
            let heads: Vec<usize> = (0..lines.len())
                .filter(|&i| lines[i].trim_start().starts_with('['))
                .collect();
            if heads.is_empty() {
                return src.to_string();
            }
            let h = at(n, heads.len());
            let end = heads.get(h + 1).copied().unwrap_or(lines.len());
            format!("{src}\n{}\n", lines[heads[h]..end].join("\n"))
        }
        Mutation::InsertLine(n, k) => {
            let mut l = lines.clone();
            l.insert(at(n, lines.len() + 1), INSERTS[k]);
            l.join("\n")
        }
    }
}

fn cases() -> u32 {
    std::env::var("SQUEAL_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(4000)
}

#[test]
fn mutated_scenes_never_panic_and_every_rejection_names_a_place() {
    let scenes = bundled();
    let seed = std::env::var("SQUEAL_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5ea1_2026);
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(seed),
        ..Config::default()
    };
    let t0 = std::time::Instant::now();
    let counts = std::cell::Cell::new((0u32, 0u32));
    let strategy = (0..scenes.len(), prop::collection::vec(mutation(), 1..4));
    let result = TestRunner::new(config).run(&strategy, |(k, muts)| {
        let (path, src) = &scenes[k];
        let mut text = src.clone();
        for m in &muts {
            text = apply(&text, m);
        }
        let ok = squeal::Scene::parse(&text, path).is_ok();
        let (a, r) = counts.get();
        counts.set(if ok { (a + 1, r) } else { (a, r + 1) });
        check(&text, path).map_err(TestCaseError::fail)
    });
    let (accepted, rejected) = counts.get();
    println!(
        "fuzz: {} cases (seed {seed:#x}) in {:.2} s: {accepted} accepted, {rejected} rejected",
        cases(),
        t0.elapsed().as_secs_f64()
    );
    if let Err(e) = result {
        panic!("{e}\n(save the minimal input to tests/fuzz-corpus/ and fix the parser)");
    }
    // Both outcomes must occur, or the mutations are not reaching the validator.
    assert!(
        rejected > 0 && accepted > 0,
        "{accepted} accepted, {rejected} rejected"
    );
}

/// The place check itself: it accepts the parser's located messages and rejects others.
#[test]
fn place_check_tells_located_from_unlocated_messages() {
    let p = Path::new("s.toml");
    assert!(names_a_place("s.toml:12:5: expected a number", p));
    assert!(names_a_place("s.toml: key `pad.mass`: must be positive", p));
    assert!(names_a_place("s.toml: invalid UTF-8 at byte 17", p));
    assert!(!names_a_place("s.toml: duplicate key", p));
    assert!(!names_a_place(
        "s.toml: cannot read: stream did not contain valid UTF-8",
        p
    ));
    assert!(!names_a_place("s.toml:12: no column", p));
}

/// Replays every input that once failed: none may panic, and every rejection names a place.
#[test]
fn corpus_replays() {
    let dir = repo("tests/fuzz-corpus");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "empty corpus in {}", dir.display());
    let mut bad = Vec::new();
    for p in &files {
        let src = std::fs::read_to_string(p).unwrap();
        if let Err(e) = check(&src, p) {
            bad.push(format!("{}: {e}", p.display()));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// Keys an override may name: real ones of every form, absent ones, malformed ones.
const KEYS: &[&str] = &[
    "friction.mu",
    "contact.k",
    "contact.k[0]",
    "contact.k[1]",
    "contact.k[2]",
    "contact.c[1]",
    "support.c[0]",
    "support.a1_deg",
    "springs[0].k",
    "springs[9].k",
    "springs.inner.k1.k",
    "springs.nope.k",
    "bodies[0].mass",
    "contacts[1].pretension",
    "solver.max_steps",
    "engine.substeps",
    "damping.alpha",
    "t_end",
    "disc.speed",
    "pad",
    "friction.law",
    "contact.k[1.5]",
    "a..b",
    "x[",
];

/// Values an override may take.
const VALUES: &[f64] = &[
    0.0,
    -1.0,
    0.3,
    1.5,
    9e15,
    1e308,
    -1e308,
    5e-324,
    f64::NAN,
    f64::INFINITY,
    9223372036854775808.0,
];

/// `--set` and sweep overrides on every bundled scene: no panic, and every rejection
/// names a place (the key at least), as a scene file's own errors do.
#[test]
fn overrides_never_panic_and_every_rejection_names_a_place() {
    let scenes = bundled();
    let mut accepted = 0;
    let mut rejected = 0;
    for (path, src) in &scenes {
        for (i, key) in KEYS.iter().enumerate() {
            for (j, &v) in VALUES.iter().enumerate() {
                // Pairs of overrides too: the key with the next one.
                let second = KEYS[(i + j + 1) % KEYS.len()];
                for set in [vec![(key.to_string(), v)], vec![(key.to_string(), v), (second.to_string(), 0.5)]] {
                    let r = std::panic::catch_unwind(|| squeal::Scene::parse_with(src, path, &set));
                    match r {
                        Err(_) => panic!("{}: parse_with({set:?}) panicked", path.display()),
                        Ok(Ok(_)) => accepted += 1,
                        Ok(Err(e)) => {
                            rejected += 1;
                            let msg = e.to_string();
                            assert!(names_a_place(&msg, path), "{set:?}: {msg}");
                        }
                    }
                }
            }
        }
    }
    assert!(accepted > 0 && rejected > 0, "{accepted} accepted, {rejected} rejected");
}

const BIN: &str = env!("CARGO_BIN_EXE_squeal");

/// Issue 22: the accepted part of the mutated corpus through every command that reads a
/// scene, with small budgets (t_end 0.5 ms by `--set`, two-point grids): each exits with a
/// documented code (0-4), never a panic or a signal, within its time; what it writes holds
/// no null and no NaN. SQUEAL_FUZZ_CLI_CASES sets the number of scenes (default 10).
#[test]
fn accepted_mutations_run_through_every_command() {
    let scenes = bundled();
    let n: usize = std::env::var("SQUEAL_FUZZ_CLI_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("fuzz-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let config = Config {
        cases: 20 * n as u32,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(0x22_2026),
        ..Config::default()
    };
    let mut runner = TestRunner::new(config);
    let strategy = (0..scenes.len(), prop::collection::vec(mutation(), 1..3));
    let mut picked = Vec::new();
    while picked.len() < n {
        let (k, muts) = strategy.new_tree(&mut runner).unwrap().current();
        let (path, src) = &scenes[k];
        let mut text = src.clone();
        for m in &muts {
            text = apply(&text, m);
        }
        if squeal::Scene::parse(&text, path).is_ok() {
            picked.push(text);
        }
    }
    let t0 = std::time::Instant::now();
    let mut codes = [0u32; 5];
    for (i, text) in picked.iter().enumerate() {
        let scene = dir.join(format!("m{i}.toml"));
        std::fs::write(&scene, text).unwrap();
        let sc = scene.to_str().unwrap();
        let out = dir.join(format!("out{i}"));
        let o = out.to_str().unwrap();
        let small = ["--set", "t_end=0.0005"];
        let runs: Vec<Vec<&str>> = vec![
            vec!["check", sc],
            vec!["run", sc, "--no-csv", "--out", o],
            vec!["report", sc, "--out", o],
            vec!["stability", sc, "--mu", "0.1:0.5:0.2", "--out", o],
            vec!["correlate", sc, "--out", o],
            vec!["compare", sc, "--out", o],
            vec!["cycle", sc, "--from", "0.0002", "--out", o],
            vec!["bifurcation", sc, "--param", "disc.speed=1:2:1", "--jobs", "1", "--out", o],
            vec!["sweep", sc, "--mu", "0.2,0.4", "--jobs", "1", "--out", o],
        ];
        for mut args in runs {
            args.extend(small);
            let started = std::time::Instant::now();
            let r = Command::new(BIN).args(&args).output().unwrap();
            let e = String::from_utf8_lossy(&r.stderr);
            let code = r.status.code().unwrap_or_else(|| panic!("{args:?}: killed by a signal: {e}"));
            assert!((0..=4).contains(&code), "{args:?}: exit {code}: {e}");
            assert!(!e.contains("panicked"), "{args:?}: {e}");
            assert!(code == 0 || e.contains("squeal: error: "), "{args:?}: exit {code} without a message");
            assert!(started.elapsed().as_secs() < 120, "{args:?} took {:?}", started.elapsed());
            codes[code as usize] += 1;
            if out.exists() {
                for f in std::fs::read_dir(&out).unwrap() {
                    let p = f.unwrap().path();
                    if p.extension().is_some_and(|x| x == "json") {
                        let t = std::fs::read_to_string(&p).unwrap();
                        assert!(!t.contains("null") && !t.contains("NaN"), "{args:?}: {}", p.display());
                    }
                }
                let _ = std::fs::remove_dir_all(&out);
            }
        }
    }
    println!(
        "fuzz through the CLI: {n} accepted mutations x 9 commands in {:.1} s; exit codes 0-4: {codes:?}",
        t0.elapsed().as_secs_f64()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
