//! Presentation: everything squeal shows a person, built from the library's results and
//! independent of the command line (report <- cli, never the other way).
//!
//! - [`labels`]: panel captions, axis labels, display names;
//! - [`text`]: terminal tables and findings;
//! - [`stability`]: the stability.json report;
//! - [`plot`]: SVG drawing primitives, [`axes`]: ticks, [`heat`]: heat maps and colour
//!   scales, [`loci_plot`]: the loci figure; [`figures`]: plots assembled from runs and analyses;
//! - [`history`]: the bounded force envelope kept during a run for plotting;
//! - [`maps`]: heat maps of sweep metrics;
//! - [`animation`]: the decimated poses of a run; [`html`]: the self-contained report page;
//! - [`modes`]: the mode-shape figure (eight phases of each mode);
//! - [`spectrogram`]: short-time spectra of the contact forces.

pub mod animation;
pub mod axes;
pub mod bifurcation;
pub mod cycle;
pub mod figures;
pub mod heat;
pub mod history;
pub mod hopf_curve;
pub mod html;
pub mod labels;
pub mod loci_plot;
pub mod maps;
pub mod modes;
pub mod plot;
pub mod propensity;
pub mod sensitivity;
pub mod spectrogram;
pub mod stability;
pub mod text;
