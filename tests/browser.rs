//! The report page in a real headless browser (issue 11): it loads without script errors,
//! its animation advances, and a screenshot shows the drawn pad.
//!
//! Needs Chromium (Debian's `chromium`; `.ci/run` installs it when missing). Without it these
//! tests fail with a message saying so: they are never skipped silently. Set
//! `SQUEAL_CHROMIUM` to use another binary.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The chromium binary, or a failure saying how to install it.
fn chromium() -> String {
    if let Ok(c) = std::env::var("SQUEAL_CHROMIUM") {
        return c;
    }
    for c in ["chromium", "chromium-browser", "google-chrome"] {
        if Command::new(c)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
        {
            return c.to_string();
        }
    }
    panic!(
        "the browser tests need Chromium: install it (`apt-get install -y chromium`, as .ci/run does) \
         or point SQUEAL_CHROMIUM at a Chromium binary"
    );
}

/// report.html of case 3, written once for all tests of this file.
fn report() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("squeal-browser-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let out = Command::new(env!("CARGO_BIN_EXE_squeal"))
            .args(["report", "scenes/paper/case3.toml", "--out"])
            .arg(&dir)
            .output()
            .expect("squeal runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        dir.join("report.html")
    })
}

/// Headless Chromium on `page` with a fresh profile, no network and `extra` arguments.
fn headless(extra: &[String], page: &Path) -> std::process::Output {
    let profile = tempdir("profile");
    let out = Command::new(chromium())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(format!("file://{}", page.canonicalize().unwrap().display()))
        .output()
        .expect("chromium starts");
    let _ = std::fs::remove_dir_all(&profile);
    assert!(
        out.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn tempdir(what: &str) -> PathBuf {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    let d = std::env::temp_dir().join(format!("squeal-chromium-{what}-{}-{k}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The text of the element `<TAG id="ID" ...>TEXT</TAG>` in a dumped DOM.
fn element_text<'a>(dom: &'a str, id: &str) -> &'a str {
    let at = dom
        .find(&format!("id=\"{id}\""))
        .unwrap_or_else(|| panic!("no #{id} in the DOM"));
    let open = at + dom[at..].find('>').unwrap() + 1;
    let close = open + dom[open..].find('<').unwrap();
    &dom[open..close]
}

#[test]
fn the_page_loads_without_script_errors_and_the_animation_advances() {
    let out = headless(
        &["--virtual-time-budget=3000".into(), "--dump-dom".into()],
        report(),
    );
    let dom = String::from_utf8(out.stdout).unwrap();
    assert!(dom.contains("id=\"pad-canvas\""), "no canvas in the DOM");
    let errors = element_text(&dom, "errors");
    assert!(errors.trim().is_empty(), "script errors: {errors}");
    assert!(!dom.contains("data-errors="), "script errors recorded");
    let drawn: u64 = element_text(&dom, "frames-drawn").parse().unwrap();
    let frame: u64 = element_text(&dom, "frame").parse().unwrap();
    // 3 s of virtual time at one frame per 33 ms tick: about 90 frames drawn.
    assert!(drawn >= 30, "only {drawn} frames drawn in 3 s");
    assert!(frame >= 29, "the frame counter stands at {frame}");
}

#[test]
fn a_screenshot_shows_the_pad() {
    let shot = tempdir("shot").join("report.png");
    headless(
        &[
            "--virtual-time-budget=1000".into(),
            "--window-size=1100,800".into(),
            format!("--screenshot={}", shot.display()),
        ],
        report(),
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    assert!(channels >= 3, "{:?}", info.color_type);
    let px: Vec<&[u8]> = buf[..info.buffer_size()].chunks(channels).collect();
    let near =
        |p: &[u8], c: [u8; 3], tol: i32| (0..3).all(|i| (p[i] as i32 - c[i] as i32).abs() <= tol);
    let white = px.iter().filter(|p| near(p, [255, 255, 255], 3)).count();
    // The pad's fill, rgba(204,121,167,0.55) over white, and the disc's grey.
    let pad = px.iter().filter(|p| near(p, [227, 181, 206], 8)).count();
    let disc = px.iter().filter(|p| near(p, [217, 217, 217], 3)).count();
    let n = px.len();
    assert!(
        white < n * 97 / 100,
        "the screenshot is blank: {white} of {n} pixels white"
    );
    assert!(
        pad > 20_000,
        "the pad is not drawn: {pad} pixels of its colour"
    );
    assert!(
        disc > 5_000,
        "the disc is not drawn: {disc} pixels of its colour"
    );
    let _ = std::fs::remove_dir_all(shot.parent().unwrap());
}
