//! Spectrograms: the short-time amplitude spectrum of each contact force against time
//! (Hann-windowed segments overlapping by three quarters, mean of each segment removed), in
//! dB below the figure's largest amplitude, the eigenfrequencies drawn as dashed lines.
//! Hand-written SVG (rectangles, runs of one colour merged), deterministic to the byte.

use crate::analysis::spectrum::{padded_amplitude_spectrum, Series};
use crate::report::heat::viridis;
use crate::text::num;
use std::fmt::Write;

/// The colour scale's range below the largest amplitude, dB.
pub const FLOOR_DB: f64 = 80.0;
/// At most this many time columns and frequency rows are drawn.
const COLUMNS: usize = 160;
const ROWS: usize = 100;
/// Colour levels (runs of one level in a row are one rectangle).
const LEVELS: f64 = 32.0;
const PANEL_W: f64 = 860.0;
const PANEL_H: f64 = 240.0;
const LEFT: f64 = 70.0;
const TOP: f64 = 30.0;
const GAP: f64 = 70.0;

/// An eigenfrequency to mark: Hz, and whether its mode grows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mark {
    pub hz: f64,
    pub unstable: bool,
}

/// One contact's short-time spectra: segment centre times (s), bin frequencies (Hz) and
/// amplitudes (N/P0) per segment.
struct Stft {
    t: Vec<f64>,
    f: Vec<f64>,
    a: Vec<Vec<f64>>,
    seg_s: f64,
}

/// Bins between two tones a Hann-windowed segment shows apart: at three bins (`LOBE / T`
/// for segments of length T) the amplitude midway is at most a third of their peaks.
const LOBE: f64 = 3.0;
/// Longest segment, samples (its zero padding shrinks so a transform stays this long).
const MAX_SEGMENT: usize = 1 << 16;

/// The segment length, samples: a power of two near an eighth of the series (at least 32,
/// at most 4096), so a run shows about 29 independent segments; longer where the closest two
/// marked frequencies need it, up to half the series. `Err` carries that too-short length
/// when even half the series cannot separate them (with the pair and the length needed).
fn segment(n: usize, dt: f64, marks: &[f64]) -> Result<usize, (usize, Unresolved)> {
    let default = (n / 8).next_power_of_two().clamp(32, 4096);
    let mut hz: Vec<f64> = marks.iter().copied().filter(|f| *f > 0.0).collect();
    hz.sort_by(f64::total_cmp);
    let Some((a, b)) = hz
        .windows(2)
        .map(|w| (w[0], w[1]))
        .filter(|(a, b)| b > a)
        .min_by(|x, y| (x.1 - x.0).total_cmp(&(y.1 - y.0)))
    else {
        return Ok(default);
    };
    let needed = (LOBE / ((b - a) * dt)).ceil();
    if needed <= default as f64 {
        return Ok(default);
    }
    let seg = (needed as usize).next_power_of_two().min(MAX_SEGMENT);
    if seg <= n / 2 && needed <= MAX_SEGMENT as f64 {
        return Ok(seg);
    }
    // The longest power of two within half the series (and the cap), at least 32.
    let longest = (1usize << (usize::BITS - 1 - (n / 2).max(1).leading_zeros()))
        .clamp(32, MAX_SEGMENT)
        .max(default.min(n));
    Err((longest, Unresolved { a, b, needed_s: needed * dt }))
}

/// Two marked frequencies a run is too short to separate, and the segment length needed, s.
struct Unresolved {
    a: f64,
    b: f64,
    needed_s: f64,
}

fn stft(s: &Series, marks: &[f64]) -> Option<(Stft, Option<Unresolved>)> {
    let n = s.values.len();
    let (seg, unresolved) = match segment(n, s.dt, marks) {
        Ok(seg) => (seg, None),
        Err((seg, u)) => (seg, Some(u)),
    };
    if n < seg {
        return None;
    }
    let hop = (seg / 4).max((n - seg) / COLUMNS + 1);
    let pad = (MAX_SEGMENT / seg).clamp(1, 4);
    let mut out = Stft {
        t: Vec::new(),
        f: Vec::new(),
        a: Vec::new(),
        seg_s: seg as f64 * s.dt,
    };
    let mut i = 0;
    while i + seg <= n {
        // Zero-padded (x4 up to the cap) for a smoother picture; the resolution stays
        // 1 / segment.
        let (f, a) = padded_amplitude_spectrum(&s.values[i..i + seg], s.dt, pad);
        out.f = f;
        out.a.push(a);
        out.t.push(s.t0 + (i as f64 + 0.5 * seg as f64) * s.dt);
        i += hop;
    }
    Some((out, unresolved))
}

/// The spectrogram figure of `series` (name, forces), up to `f_max` Hz, with `marks` drawn.
/// `None` when every series is too short for a segment or does not vary.
pub fn svg(title: &str, series: &[(String, Series)], f_max: f64, marks: &[Mark]) -> Option<String> {
    let hz: Vec<f64> = marks.iter().map(|m| m.hz).filter(|&f| f <= f_max).collect();
    let stfts: Vec<(String, Stft, Option<Unresolved>)> = series
        .iter()
        .filter_map(|(name, s)| stft(s, &hz).map(|(x, u)| (name.clone(), x, u)))
        .collect();
    if stfts.is_empty() {
        return None;
    }
    let top = stfts
        .iter()
        .flat_map(|(_, s, _)| s.a.iter().flat_map(|a| a.iter().skip(1).copied()))
        .fold(0.0, f64::max);
    if top <= 0.0 {
        return None;
    }
    let h = TOP + stfts.len() as f64 * (PANEL_H + GAP) + 20.0;
    let w = LEFT + PANEL_W + 170.0;
    let mut o = String::new();
    let _ = write!(
        o,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\" id=\"spectrogram\">\n<rect width=\"{w}\" height=\"{h}\" fill=\"#ffffff\"/>\n<text x=\"{}\" y=\"18\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
        w / 2.0,
        crate::report::html::escape(title)
    );
    for (p, (name, s, unresolved)) in stfts.iter().enumerate() {
        let y0 = TOP + p as f64 * (PANEL_H + GAP) + 16.0;
        let (t_lo, t_hi) = (s.t[0] - 0.5 * s.seg_s, s.t[s.t.len() - 1] + 0.5 * s.seg_s);
        let f_hi = f_max.min(*s.f.last().unwrap_or(&f_max));
        let bins: Vec<usize> = (1..s.f.len()).filter(|&k| s.f[k] <= f_hi).collect();
        let _ = writeln!(
            o,
            "<text x=\"{LEFT}\" y=\"{}\" font-size=\"13\">{} force: segments of {} ms (resolution {} Hz), 75 % overlap; colour: dB below the largest amplitude</text>",
            y0 - 4.0,
            crate::report::html::escape(name),
            num(1e3 * s.seg_s, 3),
            num(1.0 / s.seg_s, 3)
        );
        let cols = s.t.len();
        let rows = bins.len().min(ROWS).max(1);
        let cw = PANEL_W / cols as f64;
        let rh = PANEL_H / rows as f64;
        for r in 0..rows {
            // Row r (0 at the bottom) takes the largest amplitude of its bins.
            let b0 = r * bins.len() / rows;
            let b1 = ((r + 1) * bins.len() / rows).max(b0 + 1).min(bins.len());
            let level = |c: usize| {
                let a = bins[b0..b1].iter().map(|&k| s.a[c][k]).fold(0.0, f64::max);
                let db = if a > 0.0 { 20.0 * (a / top).log10() } else { -FLOOR_DB };
                (((db + FLOOR_DB) / FLOOR_DB).clamp(0.0, 1.0) * (LEVELS - 1.0)).round()
            };
            let y = y0 + PANEL_H - (r + 1) as f64 * rh;
            let mut c = 0;
            while c < cols {
                let l = level(c);
                let mut e = c + 1;
                while e < cols && level(e) == l {
                    e += 1;
                }
                let col = viridis(l / (LEVELS - 1.0));
                let _ = writeln!(
                    o,
                    "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"#{:02x}{:02x}{:02x}\"/>",
                    LEFT + c as f64 * cw,
                    y,
                    (e - c) as f64 * cw + 0.3,
                    rh + 0.3,
                    col.0,
                    col.1,
                    col.2
                );
                c = e;
            }
        }
        let _ = writeln!(
            o,
            "<rect x=\"{LEFT}\" y=\"{y0}\" width=\"{PANEL_W}\" height=\"{PANEL_H}\" fill=\"none\" stroke=\"#333\"/>"
        );
        // Axes: time in ms below, frequency in Hz left.
        for v in crate::report::axes::ticks(1e3 * t_lo, 1e3 * t_hi, false) {
            let x = LEFT + (v / 1e3 - t_lo) / (t_hi - t_lo) * PANEL_W;
            let _ = writeln!(
                o,
                "<line x1=\"{x:.2}\" y1=\"{}\" x2=\"{x:.2}\" y2=\"{}\" stroke=\"#333\"/><text x=\"{x:.2}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
                y0 + PANEL_H,
                y0 + PANEL_H + 5.0,
                y0 + PANEL_H + 18.0,
                crate::report::axes::label(v, crate::report::axes::step(1e3 * t_lo, 1e3 * t_hi))
            );
        }
        let _ = writeln!(
            o,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">time (ms)</text>",
            LEFT + PANEL_W / 2.0,
            y0 + PANEL_H + 34.0
        );
        if let Some(u) = unresolved {
            // The run is shorter than a spectrogram that separates the marks needs: say so
            // where the figure is read, with the run length that would.
            let _ = writeln!(
                o,
                "<text x=\"{}\" y=\"{}\" font-size=\"12\" fill=\"#b00000\" class=\"unresolved\">too short to separate {} and {} Hz: that needs segments of {} ms, a run of {} ms or more</text>",
                LEFT,
                y0 + PANEL_H + 52.0,
                num(u.a, 5),
                num(u.b, 5),
                num(1e3 * u.needed_s, 3),
                num(1e3 * 8.0 * u.needed_s, 2)
            );
        }
        for v in crate::report::axes::ticks(0.0, f_hi, false) {
            let y = y0 + PANEL_H - v / f_hi * PANEL_H;
            let _ = writeln!(
                o,
                "<line x1=\"{}\" y1=\"{y:.2}\" x2=\"{LEFT}\" y2=\"{y:.2}\" stroke=\"#333\"/><text x=\"{}\" y=\"{:.2}\" text-anchor=\"end\">{}</text>",
                LEFT - 5.0,
                LEFT - 7.0,
                y + 4.0,
                crate::report::axes::label(v, crate::report::axes::step(0.0, f_hi))
            );
        }
        let _ = writeln!(
            o,
            "<text transform=\"translate(16 {}) rotate(-90)\" text-anchor=\"middle\">frequency (Hz)</text>",
            y0 + PANEL_H / 2.0
        );
        for m in marks.iter().filter(|m| m.hz > 0.0 && m.hz <= f_hi) {
            let y = y0 + PANEL_H - m.hz / f_hi * PANEL_H;
            let colour = if m.unstable { "#ff4040" } else { "#ffffff" };
            let _ = writeln!(
                o,
                "<line x1=\"{LEFT}\" y1=\"{y:.2}\" x2=\"{}\" y2=\"{y:.2}\" stroke=\"{colour}\" stroke-dasharray=\"6 4\" stroke-width=\"1.2\"/><text x=\"{}\" y=\"{:.2}\" fill=\"#222\">{} Hz{}</text>",
                LEFT + PANEL_W,
                LEFT + PANEL_W + 4.0,
                y + 4.0,
                num(m.hz, 5),
                if m.unstable { " (unstable)" } else { "" }
            );
        }
    }
    // Colour bar legend: 0 dB to -FLOOR_DB.
    let _ = writeln!(
        o,
        "<text x=\"{LEFT}\" y=\"{}\" font-size=\"11\">colour: viridis from -{} dB (dark) to 0 dB (yellow) of {} N/P0; dashed lines: eigenfrequencies of the analysis (red: unstable)</text>\n</svg>",
        h - 6.0,
        FLOOR_DB,
        num(top, 3)
    );
    Some(o)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tone_lights_its_row_and_the_marks_are_drawn() {
        let dt = 1e-5;
        let values: Vec<f64> = (0..20000)
            .map(|i| 1.0 + 0.2 * (2.0 * std::f64::consts::PI * 1000.0 * i as f64 * dt).sin())
            .collect();
        let s = vec![("leading".to_string(), Series { dt, t0: 0.0, values })];
        let marks = [Mark { hz: 1000.0, unstable: true }];
        let svg = svg("t", &s, 3000.0, &marks).unwrap();
        assert!(svg.contains("1000 Hz (unstable)"), "{svg}");
        // The brightest level (yellow end of viridis) appears, and the floor too.
        let top = viridis(1.0);
        assert!(svg.contains(&format!("#{:02x}{:02x}{:02x}", top.0, top.1, top.2)));
        assert_eq!(svg, super::svg("t", &s, 3000.0, &marks).unwrap());
    }

    fn two_tones(n: usize, dt: f64, f1: f64, f2: f64) -> Series {
        let w = 2.0 * std::f64::consts::PI;
        let values =
            (0..n).map(|i| i as f64 * dt).map(|t| (w * f1 * t).sin() + (w * f2 * t).sin()).collect();
        Series { dt, t0: 0.0, values }
    }

    /// The largest amplitude over bins within `hz` +- `half`, in the middle segment.
    fn peak(x: &Stft, hz: f64, half: f64) -> f64 {
        let c = &x.a[x.a.len() / 2];
        x.f.iter().zip(c).filter(|(f, _)| (**f - hz).abs() <= half).map(|(_, a)| *a).fold(0.0, f64::max)
    }

    #[test]
    fn close_marks_lengthen_the_segment_until_their_tones_are_two_peaks() {
        // 1000 and 1050 Hz, 0.2 s at 10 us: the default segment (4096 samples, 24 Hz bins)
        // blurs them into one lobe; the marks ask for 3 / 50 Hz = 60 ms (8192 samples).
        let (dt, s) = (1e-5, two_tones(20_000, 1e-5, 1000.0, 1050.0));
        assert_eq!(segment(20_000, dt, &[]).ok(), Some(4096));
        assert_eq!(segment(20_000, dt, &[1000.0, 1050.0, 3000.0]).ok(), Some(8192));
        let (x, u) = stft(&s, &[1000.0, 1050.0]).unwrap();
        assert!(u.is_none());
        let (mid, tone) = (peak(&x, 1025.0, 3.0), peak(&x, 1000.0, 3.0).min(peak(&x, 1050.0, 3.0)));
        assert!(mid < 0.5 * tone, "dip {mid} between peaks {tone}");
        let (blur, _) = stft(&s, &[]).unwrap();
        let (mid, tone) = (peak(&blur, 1025.0, 3.0), peak(&blur, 1000.0, 3.0));
        assert!(mid > 0.8 * tone, "the default segment separates them after all: {mid} {tone}");
    }

    #[test]
    fn a_run_too_short_for_its_marks_says_so_and_how_long_would_do() {
        // 20 ms cannot separate 1000 and 1100 Hz (segments of 30 ms needed): the longest
        // power of two within half the run is drawn.
        let (dt, s) = (1e-5, two_tones(2000, 1e-5, 1000.0, 1100.0));
        let Err((seg, u)) = segment(2000, dt, &[1000.0, 1100.0]) else { panic!("resolved") };
        assert_eq!(seg, 512);
        assert!((u.needed_s - 0.03).abs() < 1e-12, "{}", u.needed_s);
        let marks = [Mark { hz: 1000.0, unstable: true }, Mark { hz: 1100.0, unstable: false }];
        let svg = svg("t", &[("leading".to_string(), s)], 3000.0, &marks).unwrap();
        assert!(
            svg.contains("too short to separate 1000 and 1100 Hz: that needs segments of 30 ms, a run of 240 ms or more"),
            "{svg}"
        );
        // A mark above the figure's range asks for nothing.
        let s = two_tones(2000, dt, 1000.0, 1100.0);
        let svg = super::svg("t", &[("leading".to_string(), s)], 1050.0, &marks).unwrap();
        assert!(!svg.contains("too short"));
    }
}
