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

/// report.html of `scenes/paper/CASE.toml` in a fresh directory.
fn write_report(case: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("squeal-browser-{}-{case}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_squeal"))
        .args(["report", &format!("scenes/paper/{case}.toml"), "--out"])
        .arg(&dir)
        .output()
        .expect("squeal runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir.join("report.html")
}

/// report.html of case 3, written once for all tests of this file.
fn report() -> &'static Path {
    static PAGE: OnceLock<PathBuf> = OnceLock::new();
    PAGE.get_or_init(|| write_report("case3"))
}

/// Headless Chromium on `page` with a fresh profile, no network and `extra` arguments.
fn headless(extra: &[String], page: &Path) -> std::process::Output {
    headless_url(extra, page, "")
}

/// As [`headless`], with `fragment` (e.g. `#frame=10`) after the file URL.
fn headless_url(extra: &[String], page: &Path, fragment: &str) -> std::process::Output {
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
        .arg(format!(
            "file://{}{fragment}",
            page.canonicalize().unwrap().display()
        ))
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
    assert!(
        dom.contains("id=\"mode-shapes\"") && dom.matches("fill-opacity").count() >= 8,
        "no mode-shape figure in the DOM"
    );
    let errors = element_text(&dom, "errors");
    assert!(errors.trim().is_empty(), "script errors: {errors}");
    assert!(!dom.contains("data-errors="), "script errors recorded");
    let drawn: u64 = element_text(&dom, "frames-drawn").parse().unwrap();
    let frame: u64 = element_text(&dom, "frame").parse().unwrap();
    // 3 s of virtual time at one frame per 33 ms tick: about 90 frames drawn.
    assert!(drawn >= 30, "only {drawn} frames drawn in 3 s");
    assert!(frame >= 29, "the frame counter stands at {frame}");
}

/// A screenshot of `page` (with `fragment`), 1100 x 1300, as RGB(A) pixels and channels.
fn screenshot(page: &Path, fragment: &str) -> (Vec<u8>, usize) {
    let dir = tempdir("shot");
    let shot = dir.join("report.png");
    headless_url(
        &[
            "--virtual-time-budget=1000".into(),
            // The verdict comes first: 1300 px hold it and the animation below it.
            "--window-size=1100,1300".into(),
            format!("--screenshot={}", shot.display()),
        ],
        page,
        fragment,
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    let _ = std::fs::remove_dir_all(dir);
    (buf, info.color_type.samples())
}

/// Pixels within `tol` of colour `c` in each channel.
fn count(buf: &[u8], channels: usize, c: [u8; 3], tol: i32) -> usize {
    buf.chunks(channels)
        .filter(|p| (0..3).all(|i| (p[i] as i32 - c[i] as i32).abs() <= tol))
        .count()
}

#[test]
fn contact_loss_is_drawn_in_red_and_contact_in_green() {
    let (green, red) = ([0, 158, 115], [213, 94, 0]);
    // Case 3 keeps both edges on the disc (paper Fig. 4): green only.
    let (c3, ch) = screenshot(report(), "#frame=2500");
    assert!(
        count(&c3, ch, green, 4) > 100,
        "no contact spring drawn green"
    );
    assert_eq!(
        count(&c3, ch, red, 4),
        0,
        "case 3 drawn with a lost contact"
    );
    // Case 1 hammers: at frame 3900 (0.148 s) both edges are off the disc: red only.
    let page = write_report("case1");
    let (c1, ch) = screenshot(&page, "#frame=3900");
    assert!(count(&c1, ch, red, 4) > 100, "lost contacts not drawn red");
    assert_eq!(
        count(&c1, ch, green, 4),
        0,
        "a contact drawn touching at frame 3900"
    );
    let _ = std::fs::remove_dir_all(page.parent().unwrap());
}

#[test]
fn the_error_check_sees_a_failing_script() {
    // The same page with a broken script appended: the check above would catch it.
    let dir = tempdir("broken");
    let page = dir.join("report.html");
    let html = std::fs::read_to_string(report()).unwrap();
    let broken = html.replace(
        "</body>",
        "<script>no_such_function_in_the_page();</script>\n</body>",
    );
    std::fs::write(&page, broken).unwrap();
    let out = headless(
        &["--virtual-time-budget=500".into(), "--dump-dom".into()],
        &page,
    );
    let dom = String::from_utf8(out.stdout).unwrap();
    assert!(
        element_text(&dom, "errors").contains("no_such_function_in_the_page"),
        "{}",
        element_text(&dom, "errors")
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_screenshot_shows_the_pad() {
    let (buf, channels) = screenshot(report(), "");
    assert!(channels >= 3);
    let px: Vec<&[u8]> = buf.chunks(channels).collect();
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
}

/// Case 4's page (unstable): the verdict, the spectrogram and the mode's animation are
/// there, and the animation of the mode (`#mode`) runs without script errors.
#[test]
fn the_verdict_spectrogram_and_mode_animation_are_shown() {
    static PAGE: OnceLock<PathBuf> = OnceLock::new();
    let page = PAGE.get_or_init(|| write_report("case4"));
    let out = headless_url(
        &["--virtual-time-budget=3000".into(), "--dump-dom".into()],
        page,
        "#mode",
    );
    let dom = String::from_utf8(out.stdout).unwrap();
    let errors = element_text(&dom, "errors");
    assert!(errors.trim().is_empty(), "script errors: {errors}");
    assert!(!dom.contains("data-errors="), "script errors recorded");
    assert!(
        dom.contains("Unstable: the pad squeals at 973.3 Hz"),
        "no verdict text in the DOM"
    );
    assert!(dom.contains("id=\"spectrogram\""), "no spectrogram in the DOM");
    assert!(dom.contains("<option value=\"mode\">mode 2 (973.3 Hz"), "no mode switch");
    let mode: u64 = element_text(&dom, "mode-frames").parse().unwrap();
    assert!(mode >= 30, "only {mode} frames of the mode drawn in 3 s");
}
