//! `report.html`: one self-contained page (no network, no external files) that answers
//! "what does the pad do, and is the model still valid": a verdict block first (stability,
//! the unstable mode, whether the run shows a transient or a settled state, contact loss and
//! impacts, validity warnings), then the parameters, the Table-1 statistics (beside the
//! paper's values for the paper scenes), impacts, force histories, spectrograms, spectra
//! with the eigenfrequencies marked, the eigenvalues, and an animation of the run or of the
//! dominant mode drawn from data embedded as JSON.

use crate::analysis::stability::Analysis;
use crate::analysis::table::PaperRow;
use crate::analysis::validity::{
    MAX_CONTACT_FORCE_P0, MAX_DISPLACEMENT_FRACTION, MAX_IMPACT_SPEED, MAX_ROTATION_DEG,
};
use crate::output::Summary;
use crate::report::labels::mechanism;
use crate::text::{fixed, num};
use std::fmt::Write;

/// The page's script (inline).
const SCRIPT: &str = include_str!("animation.js");

/// Collects errors of the page's scripts into `#errors` (read by the browser test);
/// installed first, in `<head>`.
const ERROR_HOOK: &str = r#"(function () {
  var errors = [];
  function record(m) {
    errors.push(String(m));
    var e = document.getElementById("errors");
    if (e) { e.textContent = errors.join("\n"); }
    document.documentElement.setAttribute("data-errors", String(errors.length));
  }
  window.addEventListener("error", function (ev) { record("error: " + ev.message + " (line " + ev.lineno + ")"); });
  var original = console.error;
  console.error = function () { record("console.error: " + Array.prototype.join.call(arguments, " ")); original.apply(console, arguments); };
})();"#;

const STYLE: &str = "body{font-family:sans-serif;max-width:1040px;margin:1em auto;padding:0 1em;color:#222}\
h1{font-size:1.5em}h2{font-size:1.2em;border-bottom:1px solid #ccc;margin-top:1.6em}\
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:.2em .6em;text-align:right}\
th{background:#f2f2f2}td:first-child,th:first-child{text-align:left}pre{background:#f7f7f7;padding:.6em;overflow-x:auto}\
svg{max-width:100%;height:auto}canvas{border:1px solid #ccc;max-width:100%}.unstable{color:#b00020;font-weight:bold}\
#errors:empty{display:none}#errors{color:#b00020}\
#verdict{border:2px solid #444;padding:.4em 1em;background:#fafafa}#verdict.bad{border-color:#b00020}\
#verdict .headline{font-size:1.25em;font-weight:bold}.warn{color:#8a4b00}td.text,th.text{text-align:left}";

/// What the page shows.
pub struct Content<'a> {
    /// Scene name, file and `Scene::describe` text.
    pub scene: &'a str,
    pub scene_file: &'a str,
    pub description: &'a str,
    /// `--set` overrides applied to the scene.
    pub set: &'a [(String, f64)],
    pub summary: &'a Summary,
    /// The analysis at the scene's friction, or why there is none.
    pub stability: Result<&'a Analysis, String>,
    /// The paper's Table-1 row when the scene is a bundled paper scene, and whether it is
    /// the prior (one-contact) model.
    pub paper: Option<(PaperRow, bool)>,
    /// Largest relative change of a contact force's swing between the last two quarters of
    /// the run (`None`: too few samples).
    pub swing_change: Option<f64>,
    /// Inline SVG documents: the force histories, the spectra (linear and log amplitude)
    /// and the spectrograms.
    pub forces_svg: &'a str,
    pub spectrum_svg: &'a str,
    pub spectrum_log_svg: &'a str,
    pub spectrogram_svg: Option<&'a str>,
    /// The mode-shape figure ([`crate::report::modes::svg`]), `None` without an analysis.
    pub mode_shapes_svg: Option<&'a str>,
    /// The animation's data ([`crate::report::animation::Frames::to_json`], with `mode`).
    pub frames: &'a serde_json::Value,
}

/// `s` with the HTML special characters escaped.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            _ => o.push(c),
        }
    }
    o
}

/// The `<svg>` element of an SVG document for inline use: any XML prolog dropped, and the
/// namespace declaration too (HTML implies it; the page holds no URL at all).
fn svg_element(doc: &str) -> String {
    let svg = doc.find("<svg").map_or(doc, |i| &doc[i..]);
    svg.replacen(" xmlns=\"http://www.w3.org/2000/svg\"", "", 1)
}

/// The complete page.
pub fn page(c: &Content) -> String {
    let mut o = String::new();
    let title = escape(c.scene);
    let _ = write!(
        o,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>squeal report: {title}</title>\n<style>{STYLE}</style>\n<script>{ERROR_HOOK}</script>\n</head>\n<body>\n<h1>{title}</h1>\n<pre id=\"errors\"></pre>\n"
    );
    verdict(&mut o, c);
    animation(&mut o, c);
    let _ = writeln!(
        o,
        "<p>Scene file <code>{}</code>, {} backend, squeal {}; {} s of simulated time, output every {} s ({} samples, {} steps).</p>",
        escape(c.scene_file),
        escape(&c.summary.backend),
        env!("CARGO_PKG_VERSION"),
        num(c.summary.t_end, 6),
        num(c.summary.output_dt, 4),
        c.summary.samples,
        c.summary.steps
    );
    if !c.set.is_empty() {
        let list: Vec<String> = c
            .set
            .iter()
            .map(|(k, v)| format!("<code>{} = {}</code>", escape(k), num(*v, 12)))
            .collect();
        let _ = writeln!(
            o,
            "<p>Keys set on the command line: {}.</p>",
            list.join(", ")
        );
    }
    parameters(&mut o, c.description);
    statistics(&mut o, c);
    impacts(&mut o, c.summary);
    let _ = writeln!(
        o,
        "<h2>Force histories</h2>\n{}",
        svg_element(c.forces_svg)
    );
    match c.spectrogram_svg {
        Some(svg) => {
            let _ = writeln!(
                o,
                "<h2>Spectrograms</h2>\n<p>How each contact force's frequency content changes over the run: a growing mode shows as a brightening line at its eigenfrequency (dashed), a transient as content that fades.</p>\n{}",
                svg_element(svg)
            );
        }
        None => o.push_str("<h2>Spectrograms</h2>\n<p id=\"spectrogram\">None: the run is too short for a short-time spectrum (fewer than 32 samples) or its forces do not vary.</p>\n"),
    }
    let _ = writeln!(
        o,
        "<h2>Spectra</h2>\n{}\n<details><summary>the same spectra on a log amplitude axis</summary>\n{}\n</details>",
        svg_element(c.spectrum_svg),
        svg_element(c.spectrum_log_svg)
    );
    eigenvalues(&mut o, &c.stability);
    match c.mode_shapes_svg {
        Some(svg) => {
            let _ = writeln!(
                o,
                "<h2>Mode shapes</h2>\n<div id=\"mode-shapes\">\n<p>Each oscillating mode of the eigenvalue analysis at eight phases of one cycle about the static equilibrium (dashed), a real (0 Hz) mode as its static displacement: pads and bodies coloured, support springs dark, contact springs orange, the disc face grey; above each row, the shape as the motion of each body corner (mm per 1 mm at the largest corner) and the drawn size of that largest motion (a linear mode has no size of its own).</p>\n{}</div>",
                svg_element(svg)
            );
        }
        None => o.push_str("<h2>Mode shapes</h2>\n<p id=\"mode-shapes\">None: there is no eigenvalue analysis at the scene's friction (see Eigenvalues).</p>\n"),
    }
    let data = c.frames.to_string().replace("</", "<\\/");
    let _ = write!(
        o,
        "<script type=\"application/json\" id=\"run-data\">{data}</script>\n<script>{SCRIPT}</script>\n</body>\n</html>\n"
    );
    o
}

/// The dominant mode of an analysis: the fastest-growing one (the slowest-decaying when
/// stable), its index first.
fn dominant(an: &Analysis) -> Option<(usize, &crate::analysis::stability::Mode)> {
    an.modes
        .iter()
        .enumerate()
        .fold(None, |b: Option<(usize, &crate::analysis::stability::Mode)>, (i, m)| match b {
            Some((_, bm)) if bm.growth_rate >= m.growth_rate => b,
            _ => Some((i, m)),
        })
}

/// The verdict block: what the pad does and whether the model still holds.
fn verdict(o: &mut String, c: &Content) {
    let s = c.summary;
    let mut items: Vec<String> = Vec::new();
    let (headline, bad) = match &c.stability {
        Ok(an) => match (an.unstable, dominant(an)) {
            (true, Some((i, m))) if m.frequency_hz > 0.0 => (
                format!(
                    "Unstable: the pad squeals at {} Hz. Mode {} grows at {} 1/s (damping ratio {}; {}).",
                    fixed(m.frequency_hz, 1),
                    i + 1,
                    num(m.growth_rate, 4),
                    num(m.damping_ratio, 3),
                    an.mechanism.map_or("mechanism not classified", mechanism)
                ),
                true,
            ),
            (true, Some((i, m))) => (
                format!(
                    "Unstable without oscillation: mode {} is a real eigenvalue growing at {} 1/s ({}), so the equilibrium drifts away instead of squealing at a frequency.",
                    i + 1,
                    num(m.growth_rate, 4),
                    an.mechanism.map_or("mechanism not classified", mechanism)
                ),
                true,
            ),
            (false, Some((i, m))) if m.growth_rate.abs() <= an.growth_threshold => (
                format!(
                    "Stable: no mode grows. The largest real part, {} 1/s (mode {}, {} Hz), is within the threshold {} 1/s of zero: the modes neither grow nor decay (no damping).",
                    num(m.growth_rate, 3),
                    i + 1,
                    fixed(m.frequency_hz, 1),
                    num(an.growth_threshold, 2)
                ),
                false,
            ),
            (false, Some((i, m))) => (
                format!(
                    "Stable: every mode decays about the static equilibrium; the slowest is mode {} at {} Hz, {} 1/s (damping ratio {}).",
                    i + 1,
                    fixed(m.frequency_hz, 1),
                    num(m.growth_rate, 4),
                    num(m.damping_ratio, 3)
                ),
                false,
            ),
            (_, None) => ("No mode: every coordinate is locked.".to_string(), false),
        },
        Err(e) => (
            format!("No stability verdict: {}", escape(e)),
            true,
        ),
    };
    // Run window: transient or settled.
    let lost: Vec<&String> = s
        .contacts
        .iter()
        .filter(|(_, st)| st.in_contact < 1.0)
        .map(|(n, _)| n)
        .collect();
    let change = c.swing_change.map(|x| {
        format!(
            "the largest force swing changed by {} % between the last two quarters of the run",
            num(100.0 * x, 2)
        )
    });
    let steady = c.swing_change.is_some_and(|x| x.abs() < 0.05);
    // The analysis decides first: a run shorter than 3 growth (or decay) times of the
    // dominant mode is a transient whatever its swing does (on case 4 the growing mode is
    // still small next to a neutral one, so the swing looks steady over 10 ms).
    let (window, short) = match (&c.stability, dominant_ok(&c.stability)) {
        (Ok(an), Some(m)) if an.unstable && m.growth_rate > 0.0 => {
            let n = s.t_end * m.growth_rate;
            if n < 3.0 {
                (
                    Some(format!(
                        "the run's {} s is {} growth times (1/{} s) of the unstable mode, so it shows the start of the transient (the mode grows x{} over the run), not the vibration it grows into; run several growth times (e.g. <code>--set t_end={}</code>) to see where it goes",
                        num(s.t_end, 4),
                        num(n, 3),
                        num(m.growth_rate, 4),
                        num(n.exp(), 3),
                        num((5.0 / m.growth_rate).max(s.t_end), 2)
                    )),
                    true,
                )
            } else {
                (
                    Some(format!(
                        "the run's {} s is {} growth times of the unstable mode",
                        num(s.t_end, 4),
                        num(n, 3)
                    )),
                    false,
                )
            }
        }
        (Ok(_), Some(m)) if m.growth_rate < 0.0 => {
            let n = -s.t_end * m.growth_rate;
            (
                Some(format!(
                    "the run's {} s is {} decay times of the slowest mode{}",
                    num(s.t_end, 4),
                    num(n, 3),
                    if n < 3.0 {
                        ", so the start-up transient has not died out"
                    } else {
                        ""
                    }
                )),
                n < 3.0,
            )
        }
        _ => (None, false),
    };
    let state = if short {
        "a transient"
    } else if steady {
        "settled: the vibration's amplitude is steady"
    } else {
        "still changing (a transient)"
    };
    items.push(format!(
        "<li id=\"window\">Run window: {state}{}{}{}.</li>",
        if window.is_some() { ": " } else { "" },
        window.unwrap_or_default(),
        match &change {
            Some(ch) => format!("; {ch}"),
            None => "; the run is too short to compare the swing of its quarters".to_string(),
        }
    ));
    // Contact loss and impacts.
    let total_impacts: u64 = s.impacts.values().map(|i| i.count).sum();
    let contact = if lost.is_empty() {
        "every contact stays closed throughout (N/P0 above the 1e-3 threshold)".to_string()
    } else {
        let parts: Vec<String> = lost
            .iter()
            .map(|n| {
                format!(
                    "<code>{}</code> {} % of the time",
                    escape(n),
                    num(100.0 * (1.0 - s.contacts[*n].in_contact), 3)
                )
            })
            .collect();
        format!("contact lost: {}", parts.join(", "))
    };
    let speed = s
        .impacts
        .values()
        .filter_map(|i| i.speed_max)
        .fold(None::<f64>, |m, v| Some(m.map_or(v, |m| m.max(v))));
    items.push(format!(
        "<li id=\"contact\">Contact: {contact}; {} impact{}{}.</li>",
        total_impacts,
        if total_impacts == 1 { "" } else { "s" },
        speed.map_or(String::new(), |v| format!(", up to {} m/s", num(v, 3)))
    ));
    if s.warnings.is_empty() {
        items.push(format!(
            "<li id=\"validity\">Validity: no warning. The run stays within the small-motion range the model was made for (rotation below {} degrees, displacement below {} % of a body's size, impacts below {} m/s, contact forces below {} P0).</li>",
            num(MAX_ROTATION_DEG, 3),
            num(100.0 * MAX_DISPLACEMENT_FRACTION, 3),
            num(MAX_IMPACT_SPEED, 3),
            num(MAX_CONTACT_FORCE_P0, 3)
        ));
    } else {
        let list: Vec<String> = s
            .warnings
            .iter()
            .map(|w| format!("<li class=\"warn\">at t = {} s: {}</li>", num(w.at_s, 6), escape(&w.message)))
            .collect();
        items.push(format!(
            "<li id=\"validity\" class=\"warn\"><b>Validity: {} warning{}.</b> The run leaves the range the minimal-order model was made for; read its numbers as the model's, not a brake's.<ul>{}</ul></li>",
            s.warnings.len(),
            if s.warnings.len() == 1 { "" } else { "s" },
            list.join("")
        ));
    }
    let _ = writeln!(
        o,
        "<div id=\"verdict\"{}>\n<p class=\"headline\">{headline}</p>\n<ul>\n{}\n</ul>\n</div>",
        if bad { " class=\"bad\"" } else { "" },
        items.join("\n")
    );
}

fn dominant_ok<'a>(
    an: &'a Result<&'a Analysis, String>,
) -> Option<&'a crate::analysis::stability::Mode> {
    an.as_ref().ok().and_then(|a| dominant(a)).map(|(_, m)| m)
}

/// The scene's parameters as a table, one row per element (`Scene::describe` lines).
fn parameters(o: &mut String, description: &str) {
    o.push_str("<h2>Parameters</h2>\n<table id=\"parameters\"><tr><th>element</th><th class=\"text\">parameters</th></tr>\n");
    for line in description.lines().map(str::trim).filter(|l| !l.is_empty()) {
        let (k, v) = match line.split_once(": ") {
            Some((k, v)) => (k, v),
            None => ("", line),
        };
        let _ = writeln!(
            o,
            "<tr><td class=\"text\">{}</td><td class=\"text\">{}</td></tr>",
            escape(k),
            escape(v)
        );
    }
    o.push_str("</table>\n");
}

fn animation(o: &mut String, c: &Content) {
    let f = &c.frames;
    let frames = f["t"].as_array().map_or(0, |t| t.len());
    let factor = f["exaggeration"].as_f64().unwrap_or(1.0);
    let scale = if factor > 1.0 {
        format!("drawn <b>exaggerated {} times</b>", num(factor, 6))
    } else {
        "drawn to scale (not exaggerated: they are large enough)".to_string()
    };
    let mode = &f["mode"];
    let (option, note) = if mode.is_object() {
        (
            format!(
                "<option value=\"mode\">mode {} ({} Hz, {} 1/s)</option>",
                mode["index"].as_u64().unwrap_or(0) + 1,
                fixed(mode["frequency_hz"].as_f64().unwrap_or(0.0), 1),
                num(mode["growth_rate"].as_f64().unwrap_or(0.0), 4)
            ),
            format!(
                " The switch shows the {} mode's shape about the static equilibrium instead, {}: a linear mode's size is arbitrary, so its largest body-point displacement is drawn as {} % of the widest body (exaggeration {} per unit shape entry, the shape normalised to a largest entry of 1 m or 1 rad).",
                if mode["unstable"].as_bool() == Some(true) { "unstable" } else { "slowest-decaying" },
                if mode["frequency_hz"].as_f64() == Some(0.0) { "drawn as a static displacement (a real, 0 Hz mode has no cycle)" } else { "animated over one cycle" },
                num(100.0 * crate::report::modes::SHOWN_FRACTION, 3),
                num(mode["amplitude"].as_f64().unwrap_or(1.0), 4)
            ),
        )
    } else {
        (String::new(), String::new())
    };
    let _ = writeln!(
        o,
        "<h2>The pad on the disc</h2>\n\
<canvas id=\"pad-canvas\" width=\"960\" height=\"420\"></canvas>\n\
<div>show <select id=\"view\"><option value=\"run\">the run</option>{option}</select> <button id=\"play\">pause</button> <input id=\"time-slider\" type=\"range\" min=\"0\" max=\"0\" value=\"0\" style=\"width:50%\"> \
speed <select id=\"speed\"><option value=\"1\">1 frame/tick</option><option value=\"4\">4</option><option value=\"16\">16</option><option value=\"64\">64</option></select> \
frame <span id=\"frame\">0</span>, drawn <span id=\"frames-drawn\">0</span>, mode frames drawn <span id=\"mode-frames\">0</span></div>\n\
<p>Displacements from the start state are {scale}; \
springs in blue, contact springs green while in contact and red (dashed) once contact is lost (N/P0 at or below {}); the contact forces are listed top left. \
{frames} frames, every {} output sample(s) of the run; <code>#frame=N</code> after the file name opens the page paused at frame N.{note}</p>",
        num(f["threshold"].as_f64().unwrap_or(0.0), 3),
        f["stride"],
    );
}

fn statistics(o: &mut String, c: &Content) {
    let s = c.summary;
    let _ = writeln!(
        o,
        "<h2>Statistics (Table 1 style)</h2>\n<p>Contact forces N/P0 over the whole run ({} samples over {} s).</p>",
        s.samples,
        num(s.t_end, 6)
    );
    let paper = c.paper.map(|(row, prior)| {
        let of = move |j: usize| -> (Option<f64>, f64) {
            if prior {
                (Some(row.prior_mean), row.prior_pp)
            } else if j == 0 {
                (row.leading_mean, row.leading_pp)
            } else {
                (row.trailing_mean, row.trailing_pp)
            }
        };
        (row.case, of)
    });
    let extra = if paper.is_some() {
        "<th>paper mean</th><th>paper pp</th>"
    } else {
        ""
    };
    let _ = writeln!(o, "<table id=\"statistics\"><tr><th>contact</th><th>mean N/P0</th><th>pp</th><th>min</th><th>max</th><th>in contact</th><th>dominant Hz</th>{extra}</tr>");
    for (j, (name, st)) in s.contacts.iter().enumerate() {
        let dom = s
            .spectrum
            .get(name)
            .and_then(|p| p.dominant_hz)
            .map_or("no oscillation".to_string(), |f| fixed(f, 1));
        let cols = match &paper {
            Some((_, of)) if j < 2 => {
                let (m, pp) = of(j);
                format!(
                    "<td>{}</td><td>{}</td>",
                    m.map_or("- (impacts)".to_string(), |m| fixed(m, 2)),
                    fixed(pp, 2)
                )
            }
            Some(_) => "<td></td><td></td>".to_string(),
            None => String::new(),
        };
        let _ = writeln!(
            o,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{dom}</td>{cols}</tr>",
            escape(name),
            fixed(st.mean, 4),
            fixed(st.pp, 4),
            fixed(st.min, 4),
            fixed(st.max, 4),
            fixed(st.in_contact, 4)
        );
    }
    o.push_str("</table>\n");
    if let Some((case, _)) = paper {
        let _ = writeln!(
            o,
            "<p id=\"paper\">Paper values: Sen &amp; Singh, Table 1, case {case}{}. The paper publishes no parameter set; the bundled scenes use docs/model.md's reference set, so the comparison is of the shape (which edge carries more, how large the swing is), not digit for digit{}.</p>",
            if c.paper.is_some_and(|p| p.1) { " (prior 2-DOF model)" } else { "" },
            if c.set.is_empty() { "" } else { "; keys were set on the command line, so the paper's values are for the unmodified scene" }
        );
    }
    if !s.body_states.is_empty() {
        o.push_str("<table><tr><th>pad</th><th>both edges</th><th>leading only</th><th>trailing only</th><th>none</th></tr>\n");
        for (b, f) in &s.body_states {
            let _ = writeln!(
                o,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                escape(b),
                fixed(f.both, 4),
                fixed(f.leading_only, 4),
                fixed(f.trailing_only, 4),
                fixed(f.none, 4)
            );
        }
        o.push_str("</table>\n");
    }
}

/// The impacts of each contact (summary.json `impacts`).
fn impacts(o: &mut String, s: &Summary) {
    let _ = writeln!(
        o,
        "<h2>Impacts</h2>\n<p>An impact is a re-contact after a separation of at least {} s; its speed is the contact point's approach speed where the spring reaches its free length, its peak the largest N/P0 of the contact episode it starts.</p>",
        num(s.impact_min_separation_s, 3)
    );
    o.push_str("<table id=\"impacts\"><tr><th>contact</th><th>impacts</th><th>per second</th><th>mean speed (m/s)</th><th>max speed (m/s)</th><th>mean peak N/P0</th><th>max peak N/P0</th><th>mean interval (ms)</th><th>interval std (ms)</th></tr>\n");
    let opt = |v: Option<f64>, k: f64| v.map_or("-".to_string(), |v| num(k * v, 4));
    for (name, i) in &s.impacts {
        let _ = writeln!(
            o,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(name),
            i.count,
            num(i.rate_per_s, 4),
            opt(i.speed_mean, 1.0),
            opt(i.speed_max, 1.0),
            opt(i.peak_force_mean, 1.0),
            opt(i.peak_force_max, 1.0),
            opt(i.interval_mean_s, 1e3),
            opt(i.interval_std_s, 1e3)
        );
    }
    o.push_str("</table>\n");
}

fn eigenvalues(o: &mut String, an: &Result<&Analysis, String>) {
    o.push_str("<h2>Eigenvalues about the static equilibrium with friction</h2>\n");
    let an = match an {
        Ok(a) => a,
        Err(e) => {
            let _ = writeln!(
                o,
                "<p>No analysis at the scene's friction: {}</p>",
                escape(e)
            );
            return;
        }
    };
    let verdict = match an.mechanism {
        Some(m) => format!(
            "<p class=\"unstable\">Unstable: growth rate {} 1/s{} ({}).</p>",
            num(an.max_growth_rate, 5),
            an.unstable_frequency_hz
                .map(|f| format!(" at {} Hz", fixed(f, 3)))
                .unwrap_or_default(),
            mechanism(m)
        ),
        None => format!(
            "<p>Stable: largest real part {} 1/s (threshold {}).</p>",
            num(an.max_growth_rate, 4),
            num(an.growth_threshold, 2)
        ),
    };
    let _ = writeln!(o, "<p>At mu = {}.</p>\n{verdict}", num(an.mu, 6));
    o.push_str("<table id=\"eigenvalues\"><tr><th>mode</th><th>frequency (Hz)</th><th>growth rate (1/s)</th><th>damping ratio</th></tr>\n");
    for (i, m) in an.modes.iter().enumerate() {
        let _ = writeln!(
            o,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            i + 1,
            fixed(m.frequency_hz, 3),
            num(m.growth_rate, 7),
            num(m.damping_ratio, 4)
        );
    }
    o.push_str("</table>\n");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_markup() {
        assert_eq!(escape("a<b & \"c\">"), "a&lt;b &amp; &quot;c&quot;&gt;");
        assert_eq!(
            svg_element("<?xml version=\"1.0\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" a>"),
            "<svg a>"
        );
    }
}
