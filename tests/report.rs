//! What a brake engineer sees (issue 11): SVG plots with titles, axis labels with units and
//! legends beside the data; the compare plot's difference panels; the loci zoom on the
//! coupling modes; and the self-contained report page.

use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("squeal-report-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    p
}

fn squeal(args: &[&str]) -> std::process::Output {
    let o = Command::new(env!("CARGO_BIN_EXE_squeal"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "squeal {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Every `<text x=..>CONTENT</text>` of an SVG: (x, content trimmed).
fn texts(svg: &str) -> Vec<(f64, String)> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find("<text") {
        let tag_end = i + rest[i..].find('>').unwrap();
        let tag = &rest[i..tag_end];
        let x = tag
            .split("x=\"")
            .nth(1)
            .and_then(|s| s.split('"').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or(f64::NAN);
        let close = tag_end + rest[tag_end..].find("</text>").unwrap();
        out.push((x, rest[tag_end + 1..close].trim().to_string()));
        rest = &rest[close..];
    }
    out
}

fn has_text(svg: &str, pred: impl Fn(&str) -> bool) -> bool {
    texts(svg).iter().any(|(_, t)| pred(t))
}

/// Stroke colours of the data lines (palette colours, not the black axes).
fn series_colours(svg: &str) -> Vec<String> {
    let mut c: Vec<String> = squeal::plot::PALETTE[..6]
        .iter()
        .map(|c| format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2))
        .filter(|c| {
            svg.contains(&format!(
                "<polyline fill=\"none\" opacity=\"1\" stroke=\"{c}\" stroke-width=\"1\""
            ))
        })
        .collect();
    c.dedup();
    c
}

#[test]
fn run_plots_have_titles_axis_units_and_one_series_per_panel() {
    let d = tmp("run");
    squeal(&[
        "run",
        "scenes/paper/case1.toml",
        "--plot",
        "--no-csv",
        "--out",
        d.to_str().unwrap(),
    ]);
    let f = read(&d.join("forces.svg"));
    assert!(has_text(&f, |t| t.starts_with("Case 1")), "title");
    assert!(has_text(&f, |t| t == "time (ms)"));
    assert!(has_text(&f, |t| t == "N3 / P0 (-)") && has_text(&f, |t| t == "N4 / P0 (-)"));
    // Case 1 runs 300 ms: the time axis has a tick at its end, and no tick label carries
    // needless decimals.
    assert!(has_text(&f, |t| t == "300"), "no tick at the span's end");
    assert!(
        !has_text(&f, |t| t.ends_with(".0")),
        "a tick label ends in .0"
    );
    let s = read(&d.join("spectrum.svg"));
    assert!(has_text(&s, |t| t == "frequency (Hz)") && has_text(&s, |t| t == "amplitude (N/P0)"));
    assert!(has_text(&s, |t| t.contains("dominant") && t.ends_with("Hz")));
    // The prior 2-DOF model: one contact force Fc.
    let p = tmp("prior");
    squeal(&[
        "run",
        "scenes/paper/prior-case4.toml",
        "--plot",
        "--no-csv",
        "--out",
        p.to_str().unwrap(),
    ]);
    let f = read(&p.join("forces.svg"));
    assert!(has_text(&f, |t| t == "Fc / P0 (-)"));
    assert_eq!(series_colours(&f).len(), 1);
    for x in [d, p] {
        let _ = std::fs::remove_dir_all(x);
    }
}

#[test]
fn compare_plot_has_difference_panels_distinct_styles_and_legends_outside() {
    let d = tmp("compare");
    squeal(&[
        "compare",
        "scenes/paper/case3.toml",
        "--plot",
        "--out",
        d.to_str().unwrap(),
    ]);
    let c = read(&d.join("compare.svg"));
    assert!(has_text(&c, |t| t.contains("ode vs engine")), "title");
    for panel in ["(a) leading edge (C3)", "(b) trailing edge (C4)"] {
        assert!(has_text(&c, |t| t == panel), "{panel}");
        assert!(
            has_text(&c, |t| t.starts_with(&format!("{panel}: difference engine - ode"))),
            "no difference panel under {panel}"
        );
    }
    assert!(has_text(&c, |t| t == "d N3 / P0 (-)") && has_text(&c, |t| t == "d N4 / P0 (-)"));
    // Case 3's difference (a few 1e-5) is far inside the tolerance (5e-3): the panel is
    // scaled to the data and its caption states the band instead of drawing it flat.
    assert!(
        has_text(&c, |t| t.contains("% of the tolerance +-0.005, off this scale")),
        "the band is neither drawn nor stated"
    );
    assert!(!has_text(&c, |t| t.starts_with("tolerance +-")));
    // Three series (ode, engine, difference), each its own colour in every panel.
    assert_eq!(series_colours(&c).len(), 3, "{:?}", series_colours(&c));
    // Legends sit right of the 1000 px data column, never over the curves (a difference
    // panel holds one trace and no band here: no legend).
    let legend: Vec<f64> = texts(&c)
        .into_iter()
        .filter(|(_, t)| t == "ode" || t == "engine" || t == "engine - ode")
        .map(|(x, _)| x)
        .collect();
    assert_eq!(legend.len(), 4, "a legend per force panel");
    assert!(
        legend.iter().all(|x| *x > 1000.0),
        "legend inside the data: {legend:?}"
    );
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn loci_zoom_on_both_coupling_modes_and_mark_critical_mu_and_fold() {
    let d = tmp("loci4");
    squeal(&[
        "stability",
        "scenes/paper/case4.toml",
        "--mu",
        "0:0.5:0.01",
        "--out",
        d.to_str().unwrap(),
    ]);
    let l = read(&d.join("loci.svg"));
    let j: serde_json::Value = serde_json::from_str(&read(&d.join("stability.json"))).unwrap();
    let on = &j["loci"]["onset"];
    let modes: Vec<f64> = on["merging_modes_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let cap = texts(&l)
        .into_iter()
        .map(|(_, t)| t)
        .find(|t| t.contains("zoom on the coupling modes"))
        .expect("no zoomed panel");
    let nums: Vec<f64> = cap
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter_map(|s| s.parse().ok())
        .collect();
    let (lo, hi) = (nums[nums.len() - 2], nums[nums.len() - 1]);
    let (a, b) = (modes[0].min(modes[1]), modes[0].max(modes[1]));
    let margin = 0.25 * (b - a);
    assert!(
        lo < a - margin && hi > b + margin,
        "zoom {lo}..{hi} vs modes {a}, {b}"
    );
    // The zoom is a zoom: far narrower than all modes (970-1300 Hz).
    assert!(hi - lo < 30.0, "{lo}..{hi}");
    let mu_c = on["critical_mu"].as_f64().unwrap();
    assert!(has_text(&l, |t| t
        == format!("critical mu = {}", squeal::text::num(mu_c, 6))));
    assert!(
        has_text(&l, |t| t == "friction coefficient mu (-)")
            && has_text(&l, |t| t == "frequency (Hz)")
    );
    assert!(has_text(&l, |t| t == "growth rate (1/s)"));
    // Case 1: the equilibrium ends at a fold near mu = 0.002721, marked in the plot, and
    // the mu axis spans the whole requested range, not only the points with an equilibrium.
    let d1 = tmp("loci1");
    squeal(&[
        "stability",
        "scenes/paper/case1.toml",
        "--mu",
        "0:0.01:0.0005",
        "--out",
        d1.to_str().unwrap(),
    ]);
    let l1 = read(&d1.join("loci.svg"));
    assert!(
        has_text(&l1, |t| t
            .starts_with("fold: no equilibrium past mu = 0.002721")),
        "fold"
    );
    assert!(has_text(&l1, |t| t == "0.01"), "mu axis ends at 0.01");
    for x in [d, d1] {
        let _ = std::fs::remove_dir_all(x);
    }
}

#[test]
fn heat_maps_centre_growth_on_zero_and_name_failure_classes() {
    let d = tmp("sweep");
    squeal(&[
        "sweep",
        "scenes/paper/case3.toml",
        "--a1",
        "100:180:20",
        "--a2",
        "100:180:20",
        "--jobs",
        "1",
        "--out",
        d.to_str().unwrap(),
    ]);
    let g = read(&d.join("map-max_growth_rate.svg"));
    assert!(
        has_text(&g, |t| t
            .starts_with("largest linear growth rate (1/s) over")),
        "title"
    );
    assert!(has_text(&g, |t| t == "a1 (deg)") && has_text(&g, |t| t == "a2 (deg)"));
    assert!(
        has_text(&g, |t| t.contains("blue stable, red unstable")),
        "diverging scale"
    );
    assert!(has_text(&g, |t| t == "0"), "the colour bar is centred on 0");
    // Points where the pad has no rest position at all are told apart from points without
    // an equilibrium with friction.
    assert!(
        has_text(&g, |t| t.starts_with("no rest position (")
            || t.starts_with("no equilibrium with friction (")),
        "failure class in the legend"
    );
    // The stability boundary is drawn and named.
    assert!(has_text(&g, |t| t == "growth = 0 (stability"), "no growth = 0 contour");
    assert!(g.contains("stroke=\"#000000\" stroke-width=\"2\""), "no contour segment");
    // The unstable point (a1 = 140, a2 = 160 in this grid) is red, stable points white.
    assert!(
        g.contains("fill=\"#B2182B\"") || g.contains("fill=\"#B3182B\""),
        "no saturated red cell"
    );
    let loss = read(&d.join("map-leading.loss.svg"));
    assert!(
        !loss.contains("blue stable"),
        "a loss fraction is not on the diverging scale"
    );
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn the_report_is_self_contained_bounded_and_deterministic() {
    let d = tmp("page");
    let o = squeal(&[
        "report",
        "scenes/paper/case3.toml",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("report.html"));
    let page = read(&d.join("report.html"));
    assert!(page.starts_with("<!DOCTYPE html>"));
    for banned in [
        "http:", "https:", "src=", "href=", "<link", "@import", "url(",
    ] {
        assert!(!page.contains(banned), "report.html references `{banned}`");
    }
    // The verdict comes first, before any section.
    let v = page.find("id=\"verdict\"").expect("no verdict block");
    assert!(v < page.find("<h2>").unwrap(), "the verdict is not first");
    assert!(page.contains("Stable: no mode grows"), "case 3 is (neutrally) stable");
    assert!(page.contains("id=\"window\"") && page.contains("id=\"validity\">Validity: no warning"));
    // Table 1 beside the paper's: case 3's leading edge, mean 0.54 and pp 0.34.
    assert!(page.contains("<th>paper mean</th>") && page.contains("<td>0.54</td><td>0.34</td>"));
    for part in [
        "<h2>Parameters</h2>",
        "id=\"parameters\"",
        "id=\"impacts\"",
        "<h2>Spectrograms</h2>",
        "id=\"spectrogram\"",
        "log amplitude axis",
        "id=\"view\"",
        "Statistics (Table 1 style)",
        "Force histories",
        "Spectra",
        "Eigenvalues",
        "Mode shapes",
        "id=\"pad-canvas\"",
        "id=\"time-slider\"",
        "id=\"play\"",
    ] {
        assert!(page.contains(part), "no {part}");
    }
    assert!(page.matches("<svg").count() >= 2, "inline plots");
    assert!(page.contains("exaggerated"), "the exaggeration is stated");
    // The embedded data parses, is decimated and states its exaggeration.
    let i = page.find("id=\"run-data\">").unwrap() + "id=\"run-data\">".len();
    let j = i + page[i..].find("</script>").unwrap();
    let data: serde_json::Value = serde_json::from_str(&page[i..j].replace("<\\/", "</")).unwrap();
    let frames = data["t"].as_array().unwrap().len() as u64;
    assert!(
        frames > 1000 && frames <= squeal::report::animation::MAX_FRAMES + 1,
        "{frames}"
    );
    assert_eq!(data["n"].as_array().unwrap().len() as u64, 2 * frames);
    assert!(data["exaggeration"].as_f64().unwrap() >= 1.0);
    // The statistics table agrees with summary.json.
    let s: serde_json::Value = serde_json::from_str(&read(&d.join("summary.json"))).unwrap();
    let mean = s["contacts"]["leading"]["mean"].as_f64().unwrap();
    assert!(page.contains(&format!("<td>leading</td><td>{mean:.4}</td>")));
    // Same scene, same bytes.
    let d2 = tmp("page2");
    squeal(&[
        "report",
        "scenes/paper/case3.toml",
        "--out",
        d2.to_str().unwrap(),
    ]);
    assert!(
        read(&d2.join("report.html")) == page,
        "report.html differs between two runs"
    );
    for x in [d, d2] {
        let _ = std::fs::remove_dir_all(x);
    }
}

#[test]
fn case_1_report_stays_small() {
    let d = tmp("case1");
    squeal(&[
        "report",
        "scenes/paper/case1.toml",
        "--out",
        d.to_str().unwrap(),
    ]);
    let n = std::fs::metadata(d.join("report.html")).unwrap().len();
    // 0.3 s at 1 us is 300 001 samples; the page keeps a bounded few thousand frames.
    assert!(n < 3_000_000, "report.html of case 1 is {n} bytes");
    // Case 1 leaves the small-motion range: its pad rotates by tens of degrees and lifts
    // by centimetres. summary.json says so, and the page's verdict block too.
    let s: serde_json::Value = serde_json::from_str(&read(&d.join("summary.json"))).unwrap();
    let kinds: Vec<&str> = s["warnings"]
        .as_array()
        .expect("case 1 has warnings")
        .iter()
        .map(|w| w["kind"].as_str().unwrap())
        .collect();
    assert!(kinds.contains(&"rotation") && kinds.contains(&"displacement"), "{kinds:?}");
    for w in s["warnings"].as_array().unwrap() {
        assert!(w["at_s"].as_f64().is_some_and(|t| (0.0..=0.3).contains(&t)));
        assert!(w["message"].as_str().unwrap().contains("limit"));
    }
    let page = read(&d.join("report.html"));
    assert!(page.contains("<b>Validity: "), "no warning in the verdict");
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn case_4_verdict_names_the_unstable_mode_and_the_transient() {
    let d = tmp("case4");
    let o = squeal(&[
        "report",
        "scenes/paper/case4.toml",
        "--out",
        d.to_str().unwrap(),
    ]);
    // No validity warning on case 4's 10 ms: nothing on stderr.
    assert!(!String::from_utf8_lossy(&o.stderr).contains("warning"));
    let page = read(&d.join("report.html"));
    assert!(
        page.contains("Unstable: the pad squeals at 973.3 Hz"),
        "no unstable verdict"
    );
    assert!(page.contains("mode coupling") || page.contains("coupling"));
    // 10 ms is 0.087 growth times of the 8.695 1/s mode: the start of the transient.
    assert!(page.contains("start of the transient"), "the window is not judged");
    // The spectra and the spectrogram mark the eigenfrequencies.
    let sp = read(&d.join("spectrum.svg"));
    assert!(has_text(&sp, |t| t == "973 Hz") && has_text(&sp, |t| t == "1298 Hz"));
    let sg = read(&d.join("spectrogram.svg"));
    assert!(sg.contains("973.25 Hz (unstable)"), "no unstable mark");
    // The mode's animation data: one cycle of the growing mode.
    let i = page.find("id=\"run-data\">").unwrap() + "id=\"run-data\">".len();
    let j = i + page[i..].find("</script>").unwrap();
    let data: serde_json::Value = serde_json::from_str(&page[i..j].replace("<\\/", "</")).unwrap();
    assert_eq!(data["mode"]["index"].as_u64(), Some(1));
    assert!(data["mode"]["unstable"].as_bool().unwrap());
    assert_eq!(
        data["mode"]["dq"].as_array().unwrap().len(),
        3 * squeal::report::animation::MODE_FRAMES
    );
    let _ = std::fs::remove_dir_all(d);
}

/// `--png` (issue 23): a PNG beside every SVG the command writes, rendered at twice the
/// SVG's size, with its text drawn, the same bytes twice.
#[test]
fn png_copies_sit_beside_the_svgs() {
    let d = tmp("png");
    squeal(&[
        "run",
        "scenes/paper/case3.toml",
        "--plot",
        "--no-csv",
        "--png",
        "--out",
        d.to_str().unwrap(),
    ]);
    for name in ["forces", "spectrum"] {
        let svg = read(&d.join(format!("{name}.svg")));
        let bytes = std::fs::read(d.join(format!("{name}.png"))).expect("no PNG");
        let dec = png::Decoder::new(std::io::Cursor::new(&bytes));
        let reader = dec.read_info().unwrap();
        let (w, h) = (reader.info().width, reader.info().height);
        let width: f64 = svg
            .split("width=\"")
            .nth(1)
            .and_then(|r| r.split('"').next())
            .and_then(|v| v.parse().ok())
            .unwrap();
        assert_eq!(w as f64, 2.0 * width, "{name}: {w} x {h}");
        assert!(h > 100);
    }
    let first = std::fs::read(d.join("forces.png")).unwrap();
    let d2 = tmp("png2");
    squeal(&[
        "run",
        "scenes/paper/case3.toml",
        "--plot",
        "--no-csv",
        "--png",
        "--out",
        d2.to_str().unwrap(),
    ]);
    assert!(std::fs::read(d2.join("forces.png")).unwrap() == first, "PNG bytes differ");
    for x in [d, d2] {
        let _ = std::fs::remove_dir_all(x);
    }
}
