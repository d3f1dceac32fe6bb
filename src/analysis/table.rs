//! The paper's Table 1 (mean and peak-to-peak of the normalised contact forces) reproduced
//! from the bundled paper scenes, side by side with the published numbers.

use super::{ContactStats, Statistics};
use crate::run::{Backend, RunError};
use crate::scene::{Scene, SceneError};
use rayon::prelude::*;
use std::fmt::Write;
use std::path::Path;

/// The bundled paper scenes, compiled into the binary so `squeal table` runs anywhere:
/// (path, text) for the 3-DOF cases 1-4, then the prior model's cases 1-4.
pub const PAPER_SCENES: [(&str, &str); 8] = [
    (
        "scenes/paper/case1.toml",
        include_str!("../../scenes/paper/case1.toml"),
    ),
    (
        "scenes/paper/case2.toml",
        include_str!("../../scenes/paper/case2.toml"),
    ),
    (
        "scenes/paper/case3.toml",
        include_str!("../../scenes/paper/case3.toml"),
    ),
    (
        "scenes/paper/case4.toml",
        include_str!("../../scenes/paper/case4.toml"),
    ),
    (
        "scenes/paper/prior-case1.toml",
        include_str!("../../scenes/paper/prior-case1.toml"),
    ),
    (
        "scenes/paper/prior-case2.toml",
        include_str!("../../scenes/paper/prior-case2.toml"),
    ),
    (
        "scenes/paper/prior-case3.toml",
        include_str!("../../scenes/paper/prior-case3.toml"),
    ),
    (
        "scenes/paper/prior-case4.toml",
        include_str!("../../scenes/paper/prior-case4.toml"),
    ),
];

/// One row of the paper's Table 1; `None` where the paper gives "-" (impact-like forces).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperRow {
    pub case: u32,
    pub a1: f64,
    pub a2: f64,
    pub leading_mean: Option<f64>,
    pub leading_pp: f64,
    pub trailing_mean: Option<f64>,
    pub trailing_pp: f64,
    pub prior_mean: f64,
    pub prior_pp: f64,
}

/// Table 1 as published.
pub const PAPER_TABLE1: [PaperRow; 4] = [
    PaperRow {
        case: 1,
        a1: 90.0,
        a2: 180.0,
        leading_mean: None,
        leading_pp: 1.09,
        trailing_mean: None,
        trailing_pp: 4.57,
        prior_mean: 0.67,
        prior_pp: 0.67,
    },
    PaperRow {
        case: 2,
        a1: 180.0,
        a2: 90.0,
        leading_mean: Some(0.19),
        leading_pp: 0.40,
        trailing_mean: Some(0.60),
        trailing_pp: 0.13,
        prior_mean: 0.67,
        prior_pp: 0.67,
    },
    PaperRow {
        case: 3,
        a1: 135.0,
        a2: 135.0,
        leading_mean: Some(0.54),
        leading_pp: 0.34,
        trailing_mean: Some(0.46),
        trailing_pp: 0.34,
        prior_mean: 0.67,
        prior_pp: 0.67,
    },
    PaperRow {
        case: 4,
        a1: 150.0,
        a2: 150.0,
        leading_mean: Some(0.41),
        leading_pp: 0.17,
        trailing_mean: Some(0.25),
        trailing_pp: 0.17,
        prior_mean: 0.50,
        prior_pp: 1.00,
    },
];

/// One reproduced row: the 3-DOF leading and trailing forces and the prior model's Fc.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    pub case: u32,
    pub leading: ContactStats,
    pub trailing: ContactStats,
    pub prior: ContactStats,
    /// Wall time of the two runs, s.
    pub wall_s: f64,
}

/// Why Table 1 could not be reproduced.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error("{scene}: {error}")]
    Run { scene: String, error: RunError },
}

/// Run one bundled scene and return its statistics and wall time.
fn run_bundled(i: usize, backend: Backend) -> Result<(Statistics, f64), TableError> {
    let (path, text) = PAPER_SCENES[i];
    let scene = Scene::parse(text, Path::new(path))?;
    let mut stats = Statistics::new(&scene.model, 0.0);
    let r = crate::simulate(&scene, backend, &mut stats).map_err(|error| TableError::Run {
        scene: path.into(),
        error,
    })?;
    Ok((stats, r.wall_s))
}

/// Reproduce Table 1 on `backend` (the eight scenes run in parallel).
pub fn reproduce(backend: Backend) -> Result<Vec<Row>, TableError> {
    // Case 1 (0.3 s) first so that it starts at once and the others fill the other cores.
    let runs: Vec<_> = (0..PAPER_SCENES.len())
        .into_par_iter()
        .map(|i| run_bundled(i, backend))
        .collect();
    let mut runs = runs.into_iter().collect::<Result<Vec<_>, _>>()?;
    let prior = runs.split_off(4);
    Ok(runs
        .iter()
        .zip(&prior)
        .enumerate()
        .map(|(i, ((pad, w1), (pri, w2)))| Row {
            case: i as u32 + 1,
            leading: pad
                .contact("leading")
                .expect("pad scenes name their leading contact"),
            trailing: pad
                .contact("trailing")
                .expect("pad scenes name their trailing contact"),
            prior: pri
                .contact("contact")
                .expect("prior scenes name their contact"),
            wall_s: w1 + w2,
        })
        .collect())
}

fn cell(ours: f64, paper: Option<f64>) -> String {
    match paper {
        Some(p) => format!("{ours:.2} ({p:.2})"),
        None => format!("{ours:.2} (-)"),
    }
}

/// Table 1 as markdown: each cell "reproduced (paper)".
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::new();
    s.push_str(
        "| case | a1 | a2 | n3 mean | n3 pp | n4 mean | n4 pp | prior Fc mean | prior Fc pp |\n",
    );
    s.push_str("|---|---|---|---|---|---|---|---|---|\n");
    for (r, p) in rows.iter().zip(PAPER_TABLE1.iter()) {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.case,
            p.a1,
            p.a2,
            cell(r.leading.mean, p.leading_mean),
            cell(r.leading.pp, Some(p.leading_pp)),
            cell(r.trailing.mean, p.trailing_mean),
            cell(r.trailing.pp, Some(p.trailing_pp)),
            cell(r.prior.mean, Some(p.prior_mean)),
            cell(r.prior.pp, Some(p.prior_pp)),
        );
    }
    s.push_str("\nEach cell: reproduced (paper). n3, n4: leading and trailing contact force of the 3-DOF pad, N/P0; Fc: prior 2-DOF model.\n");
    s
}

/// Table 1 as CSV: reproduced and published values in separate columns (empty where the
/// paper gives none), full precision.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "case,a1_deg,a2_deg,leading_mean,leading_pp,trailing_mean,trailing_pp,prior_mean,prior_pp,\
         paper_leading_mean,paper_leading_pp,paper_trailing_mean,paper_trailing_pp,paper_prior_mean,paper_prior_pp,\
         leading_in_contact,trailing_in_contact,prior_in_contact\n",
    );
    let o = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    for (r, p) in rows.iter().zip(PAPER_TABLE1.iter()) {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.case,
            p.a1,
            p.a2,
            r.leading.mean,
            r.leading.pp,
            r.trailing.mean,
            r.trailing.pp,
            r.prior.mean,
            r.prior.pp,
            o(p.leading_mean),
            p.leading_pp,
            o(p.trailing_mean),
            p.trailing_pp,
            p.prior_mean,
            p.prior_pp,
            r.leading.in_contact,
            r.trailing.in_contact,
            r.prior.in_contact
        );
    }
    s
}
