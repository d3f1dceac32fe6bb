//! Spectra of the contact forces: the dominant frequency of each (real FFT of the
//! mean-removed, Hann-windowed series after an optional transient cut).
//!
//! The [`ForceBuffer`] observer keeps the series with bounded memory: at most `cap`
//! samples per contact. When the buffer fills, adjacent pairs are averaged and every later
//! sample is accumulated in boxes of the doubled stride, so the series stays uniformly
//! sampled at `stride x dt` (a box average: a crude anti-alias filter, first null at the
//! new sampling rate). With the default cap of 2^16, a 0.01 s run at 1e-6 s (10 001
//! samples) is kept whole; the 0.3 s case-1 run (300 001) ends at stride 8 (8 us, Nyquist
//! 62.5 kHz, far above the pad's kHz modes), 65 536 x 8 bytes = 512 KiB per contact.

use crate::model::Model;
use crate::run::{Observer, Sampler, Samples, Stopped};
use crate::Scene;
use realfft::num_complex::Complex;
use realfft::RealFftPlanner;
use serde::Serialize;

/// Default most samples kept per contact by [`ForceBuffer`].
pub const DEFAULT_CAP: usize = 1 << 16;

/// A contact force oscillates when its largest spectral peak reaches this amplitude, in
/// units of the preload P0 (forces are N/P0): a millionth of P0, far above the round-off of
/// a static run (about 5e-12) and far below any oscillation the models resolve.
pub const OSCILLATION_THRESHOLD: f64 = 1e-6;

/// A uniformly sampled series.
#[derive(Clone, Debug, Default)]
pub struct Series {
    pub dt: f64,
    /// Time of the first value, s.
    pub t0: f64,
    pub values: Vec<f64>,
}

/// Buffers every contact force (N/P0) from `t_from` on, decimating to stay within `cap`.
#[derive(Clone, Debug)]
pub struct ForceBuffer {
    names: Vec<String>,
    cap: usize,
    dt: f64,
    t_from: f64,
    t0: Option<f64>,
    stride: usize,
    in_box: usize,
    acc: Vec<f64>,
    data: Vec<Vec<f64>>,
}

impl ForceBuffer {
    /// A buffer for `model`'s contacts sampled every `dt`, counting samples at t >= `t_from`,
    /// keeping at most `cap` (>= 2, even) values per contact.
    pub fn new(model: &Model, dt: f64, t_from: f64, cap: usize) -> ForceBuffer {
        ForceBuffer::with_room(model, dt, t_from, cap, DEFAULT_CAP)
    }

    /// The buffer of a run of `scene` from `t_from` on (its output step, [`DEFAULT_CAP`]),
    /// with room for that run's samples only: a short run maps no more than it fills.
    pub fn for_scene(scene: &Scene, t_from: f64) -> ForceBuffer {
        let dt = scene.solver.output_dt;
        let n = Sampler::new(scene.t_end, dt).count();
        let room = usize::try_from(n).unwrap_or(usize::MAX);
        ForceBuffer::with_room(&scene.model, dt, t_from, DEFAULT_CAP, room)
    }

    fn with_room(model: &Model, dt: f64, t_from: f64, cap: usize, room: usize) -> ForceBuffer {
        let nc = model.contacts.len();
        let cap = cap.max(2) & !1;
        ForceBuffer {
            names: model.contacts.iter().map(|c| c.name.clone()).collect(),
            cap,
            dt,
            t_from,
            t0: None,
            stride: 1,
            in_box: 0,
            acc: vec![0.0; nc],
            // The cap (up to the default) at once: no copy as the series grows, nor after
            // a halving.
            data: (0..nc)
                .map(|_| Vec::with_capacity(cap.min(DEFAULT_CAP).min(room)))
                .collect(),
        }
    }

    /// The buffered series of each contact, by name in model order.
    pub fn series(&self) -> Vec<(String, Series)> {
        self.names
            .iter()
            .zip(&self.data)
            .map(|(n, d)| {
                (
                    n.clone(),
                    Series {
                        dt: self.sample_dt(),
                        t0: self.t0.unwrap_or(0.0),
                        values: d.clone(),
                    },
                )
            })
            .collect()
    }

    /// Spacing of the buffered samples, s: the run's output step times the stride.
    fn sample_dt(&self) -> f64 {
        self.dt * self.stride as f64
    }

    /// Current decimation stride (1: every sample kept).
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// Dominant frequency of each contact's force, by name in model order; a force whose
    /// largest peak is below [`OSCILLATION_THRESHOLD`] is "not oscillating" and has none.
    pub fn dominant(&self) -> Vec<(String, SpectrumSummary)> {
        // The buffered values in place (`series()` would copy them).
        let dt = self.sample_dt();
        self.names
            .iter()
            .zip(&self.data)
            .map(|(n, values)| {
                let p = dominant(values, dt);
                let amplitude = p.map_or(0.0, |p| p.amplitude);
                let oscillating = amplitude >= OSCILLATION_THRESHOLD;
                (
                    n.clone(),
                    SpectrumSummary {
                        oscillating,
                        dominant_hz: p.filter(|_| oscillating).map(|p| p.frequency_hz),
                        amplitude,
                        oscillation_threshold: OSCILLATION_THRESHOLD,
                        resolution_hz: (!values.is_empty()).then(|| resolution(values.len(), dt)),
                        samples: values.len(),
                        sample_dt: dt,
                        from_s: self.t_from,
                    },
                )
            })
            .collect()
    }
}

impl Observer for ForceBuffer {
    fn sample(&mut self, t: f64, _state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        self.take(t, forces);
        Ok(())
    }

    fn samples(&mut self, s: &Samples<'_>) -> Result<(), Stopped> {
        let mut i = 0;
        while i < s.len() {
            let run = self.undecimated(s, i);
            if run == 0 {
                self.take(s.t[i], s.forces(i));
                i += 1;
                continue;
            }
            // Stride 1: each force is kept as it comes (the box sum 0 + f, over 1).
            self.t0.get_or_insert(s.t[i]);
            for (j, d) in self.data.iter_mut().enumerate() {
                d.extend((i..i + run).map(|k| 0.0 + s.forces[k * s.nc + j]));
            }
            i += run;
            self.halve_when_full();
        }
        Ok(())
    }
}

impl ForceBuffer {
    /// How many samples of `s` from `i` on are kept one for one: counted, at stride 1,
    /// within the room left before the cap.
    fn undecimated(&self, s: &Samples<'_>, i: usize) -> usize {
        let Some(d) = self.data.first() else { return 0 };
        if self.stride != 1 {
            return 0;
        }
        let room = self.cap - d.len();
        s.t[i..]
            .iter()
            .take(room)
            .take_while(|&&t| t >= self.t_from)
            .count()
    }

    /// At the cap, adjacent pairs averaged and the stride doubled.
    fn halve_when_full(&mut self) {
        if self.data.first().is_some_and(|d| d.len() >= self.cap) {
            for d in &mut self.data {
                // In place: value i is written after values 2i and 2i + 1 are read.
                for i in 0..d.len() / 2 {
                    d[i] = 0.5 * (d[2 * i] + d[2 * i + 1]);
                }
                d.truncate(d.len() / 2);
            }
            self.stride *= 2;
        }
    }

    /// Buffer one sample's forces.
    #[inline(always)]
    fn take(&mut self, t: f64, forces: &[f64]) {
        if t < self.t_from {
            return;
        }
        if self.t0.is_none() {
            self.t0 = Some(t);
        }
        for (a, f) in self.acc.iter_mut().zip(forces) {
            *a += f;
        }
        self.in_box += 1;
        if self.in_box < self.stride {
            return;
        }
        let k = self.stride as f64;
        for (d, a) in self.data.iter_mut().zip(self.acc.iter_mut()) {
            d.push(*a / k);
            *a = 0.0;
        }
        self.in_box = 0;
        self.halve_when_full();
    }
}

/// What summary.json reports of one contact force's spectrum. No field is ever null: a
/// field without a value is left out.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SpectrumSummary {
    /// Whether the force oscillates: its largest peak reaches `oscillation_threshold`.
    pub oscillating: bool,
    /// Frequency of the largest spectral peak (Gaussian interpolation between bins), Hz;
    /// present only when `oscillating`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dominant_hz: Option<f64>,
    /// Amplitude of the largest peak (N/P0, Hann-corrected single-sided estimate); 0 for a
    /// constant force.
    pub amplitude: f64,
    /// [`OSCILLATION_THRESHOLD`], N/P0.
    pub oscillation_threshold: f64,
    /// Bin spacing 1 / (samples x sample_dt), Hz; left out when there are no samples.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resolution_hz: Option<f64>,
    pub samples: usize,
    pub sample_dt: f64,
    /// Transient cut: samples before this time are left out, s.
    pub from_s: f64,
}

/// FFT bin spacing of `n` samples `dt` apart, Hz.
pub fn resolution(n: usize, dt: f64) -> f64 {
    if n == 0 {
        f64::NAN
    } else {
        1.0 / (n as f64 * dt)
    }
}

thread_local! {
    /// Per thread: the FFT planner (it keeps every plan it made, so a run's contacts and a
    /// sweep's points plan each length once; planning a Bluestein length such as 10 001 costs
    /// more than the transform), the Hann window of the last length, and the transforms'
    /// scratch (~0.5 MB at 10 001: allocated afresh, its page faults cost as much as the FFT).
    static PLANS: std::cell::RefCell<Plans> =
        std::cell::RefCell::new((RealFftPlanner::new(), Vec::new(), Vec::new()));
}

/// The planner, the last Hann window and the scratch of [`PLANS`].
type Plans = (RealFftPlanner<f64>, Vec<f64>, Vec<Complex<f64>>);

/// `fft` of `buf` into a new output vector, with the thread's `scratch` (grown as needed;
/// the transform does not read what it holds, so the result is that of `process`).
fn transform(
    fft: &dyn realfft::RealToComplex<f64>,
    buf: &mut [f64],
    scratch: &mut Vec<Complex<f64>>,
) -> Vec<Complex<f64>> {
    let mut out = fft.make_output_vec();
    let len = fft.get_scratch_len();
    if scratch.len() < len {
        scratch.resize(len, Complex::new(0.0, 0.0));
    }
    fft.process_with_scratch(buf, &mut out, &mut scratch[..len])
        .expect("lengths from the plan");
    out
}

/// Single-sided amplitude spectrum of `x` (mean removed, Hann window, amplitudes corrected
/// for the window's coherent gain): (frequencies Hz, amplitudes).
pub fn amplitude_spectrum(x: &[f64], dt: f64) -> (Vec<f64>, Vec<f64>) {
    let n = x.len();
    if n < 4 {
        return (Vec::new(), Vec::new());
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let out = PLANS.with_borrow_mut(|(planner, window, scratch)| {
        if window.len() != n {
            *window = (0..n)
                .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos())
                .collect();
        }
        let mut buf: Vec<f64> = x
            .iter()
            .zip(window.iter())
            .map(|(v, w)| (v - mean) * w)
            .collect();
        transform(planner.plan_fft_forward(n).as_ref(), &mut buf, scratch)
    });
    // Hann coherent gain 1/2: amplitude of a tone = 2 |X_k| / (n/2).
    let scale = 4.0 / n as f64;
    let df = resolution(n, dt);
    let f = (0..out.len()).map(|k| k as f64 * df).collect();
    let a = out.iter().map(|c| c.norm() * scale).collect();
    (f, a)
}

/// [`amplitude_spectrum`] with the windowed samples zero-padded to at least `factor` times
/// their length (a power of two): the same amplitudes at `factor` times finer frequency
/// spacing, for drawing (the resolution stays 1 / (n dt)).
pub fn padded_amplitude_spectrum(x: &[f64], dt: f64, factor: usize) -> (Vec<f64>, Vec<f64>) {
    let n = x.len();
    if n < 4 {
        return (Vec::new(), Vec::new());
    }
    let len = (n * factor.max(1)).next_power_of_two();
    let mean = x.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<f64> = (0..len)
        .map(|i| {
            if i < n {
                let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos();
                (x[i] - mean) * w
            } else {
                0.0
            }
        })
        .collect();
    let out = PLANS.with_borrow_mut(|(planner, _, scratch)| {
        transform(planner.plan_fft_forward(len).as_ref(), &mut buf, scratch)
    });
    let scale = 4.0 / n as f64;
    let df = 1.0 / (len as f64 * dt);
    let f = (0..out.len()).map(|k| k as f64 * df).collect();
    let a = out.iter().map(|c| c.norm() * scale).collect();
    (f, a)
}

/// A spectral peak.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Peak {
    pub frequency_hz: f64,
    pub amplitude: f64,
}

/// Frequency of bin `k` refined by a parabola through the log magnitudes of bins k-1..k+1
/// (Gaussian interpolation; bias below 0.05 bin for the Hann window).
fn refine(a: &[f64], k: usize, df: f64) -> f64 {
    if k == 0 || k + 1 >= a.len() || a[k - 1] <= 0.0 || a[k + 1] <= 0.0 {
        return k as f64 * df;
    }
    let (l, c, r) = (a[k - 1].ln(), a[k].ln(), a[k + 1].ln());
    let den = l - 2.0 * c + r;
    let d = if den < 0.0 { 0.5 * (l - r) / den } else { 0.0 };
    (k as f64 + d.clamp(-0.5, 0.5)) * df
}

/// The `count` largest local maxima of the spectrum of `x` (bin 0 excluded), largest first.
pub fn peaks(x: &[f64], dt: f64, count: usize) -> Vec<Peak> {
    let (_, a) = amplitude_spectrum(x, dt);
    if a.len() < 3 {
        return Vec::new();
    }
    let df = resolution(x.len(), dt);
    let top = a.iter().skip(1).cloned().fold(0.0, f64::max);
    let scale = x
        .iter()
        .map(|v| v.abs())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    if top <= 1e-12 * scale {
        return Vec::new();
    }
    let mut p: Vec<(usize, f64)> = (1..a.len())
        .filter(|&k| a[k] >= a[k - 1] && (k + 1 >= a.len() || a[k] > a[k + 1]))
        .map(|k| (k, a[k]))
        .collect();
    p.sort_by(|x, y| y.1.total_cmp(&x.1).then(x.0.cmp(&y.0)));
    p.into_iter()
        .take(count)
        .map(|(k, v)| Peak {
            frequency_hz: refine(&a, k, df),
            amplitude: v,
        })
        .collect()
}

/// The dominant (largest) spectral peak of `x`, or None when `x` does not vary.
pub fn dominant(x: &[f64], dt: f64) -> Option<Peak> {
    peaks(x, dt, 1).into_iter().next()
}
