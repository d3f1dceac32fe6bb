//! `report.html`: one self-contained page (no network, no external files) with the scene,
//! the run's statistics, force histories and spectra (inline SVG), the eigenvalues and an
//! animation of the pad on the disc drawn from the run's data embedded as JSON.

use crate::analysis::stability::Analysis;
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
#errors:empty{display:none}#errors{color:#b00020}";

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
    /// Inline SVG documents: the force histories and the spectra.
    pub forces_svg: &'a str,
    pub spectrum_svg: &'a str,
    /// The mode-shape figure ([`crate::report::modes::svg`]), `None` without an analysis.
    pub mode_shapes_svg: Option<&'a str>,
    /// The animation's data ([`crate::report::animation::Frames::to_json`]).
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
    let _ = writeln!(
        o,
        "<p>Scene file <code>{}</code>, {} backend, squeal {}.</p>",
        escape(c.scene_file),
        escape(&c.summary.backend),
        env!("CARGO_PKG_VERSION")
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
    animation(&mut o, c);
    let _ = writeln!(o, "<h2>Scene</h2>\n<pre>{}</pre>", escape(c.description));
    statistics(&mut o, c.summary);
    let _ = writeln!(
        o,
        "<h2>Force histories</h2>\n{}\n<h2>Spectra</h2>\n{}",
        svg_element(c.forces_svg),
        svg_element(c.spectrum_svg)
    );
    eigenvalues(&mut o, &c.stability);
    match c.mode_shapes_svg {
        Some(svg) => {
            let _ = writeln!(
                o,
                "<h2>Mode shapes</h2>\n<div id=\"mode-shapes\">\n<p>Each mode of the eigenvalue analysis at eight phases of one cycle about the static equilibrium (dashed): pads and bodies coloured, support springs dark, contact springs orange, the disc face grey; the displacements are exaggerated by the factor stated above each row.</p>\n{}</div>",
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

fn animation(o: &mut String, c: &Content) {
    let f = &c.frames;
    let frames = f["t"].as_array().map_or(0, |t| t.len());
    let factor = f["exaggeration"].as_f64().unwrap_or(1.0);
    let scale = if factor > 1.0 {
        format!("drawn <b>exaggerated {} times</b>", num(factor, 6))
    } else {
        "drawn to scale (not exaggerated: they are large enough)".to_string()
    };
    let _ = writeln!(
        o,
        "<h2>The pad on the disc</h2>\n<p>Displacements from the start state are {scale}; \
springs in blue, contact springs green while in contact and red (dashed) once contact is lost (N/P0 at or below {}). \
{frames} frames, every {} output sample(s) of the run; <code>#frame=N</code> after the file name opens the page paused at frame N.</p>\n\
<canvas id=\"pad-canvas\" width=\"960\" height=\"420\"></canvas>\n\
<div><button id=\"play\">pause</button> <input id=\"time-slider\" type=\"range\" min=\"0\" max=\"0\" value=\"0\" style=\"width:60%\"> \
speed <select id=\"speed\"><option value=\"1\">1 frame/tick</option><option value=\"4\">4</option><option value=\"16\">16</option><option value=\"64\">64</option></select> \
frame <span id=\"frame\">0</span>, drawn <span id=\"frames-drawn\">0</span></div>",
        num(f["threshold"].as_f64().unwrap_or(0.0), 3),
        f["stride"],
    );
}

fn statistics(o: &mut String, s: &Summary) {
    let _ = writeln!(
        o,
        "<h2>Statistics (Table 1 style)</h2>\n<p>{} samples over {} s; {} steps, {} RHS evaluations.</p>",
        s.samples,
        num(s.t_end, 6),
        s.steps,
        s.rhs_evals
    );
    o.push_str("<table id=\"statistics\"><tr><th>contact</th><th>mean N/P0</th><th>pp</th><th>min</th><th>max</th><th>in contact</th><th>dominant Hz</th></tr>\n");
    for (name, c) in &s.contacts {
        let dom = s
            .spectrum
            .get(name)
            .and_then(|p| p.dominant_hz)
            .map_or("no oscillation".to_string(), |f| fixed(f, 1));
        let _ = writeln!(
            o,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{dom}</td></tr>",
            escape(name),
            fixed(c.mean, 4),
            fixed(c.pp, 4),
            fixed(c.min, 4),
            fixed(c.max, 4),
            fixed(c.in_contact, 4)
        );
    }
    o.push_str("</table>\n");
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
