//! `stability.json`: the analysis at the scene's friction, its method and settings, and the
//! loci over mu when asked for.

use crate::analysis::stability::{self, Analysis, Loci, StabilityError};
use crate::scene::Scene;

/// How the analysis is computed, as stated in the file.
const METHOD: &str = "central finite differences of the first-order system at the static equilibrium with friction (Richardson error estimate from steps h and 2h); balanced real Schur (half size s^2 = eig(K) when the damping block is zero)";

/// The contents of stability.json.
#[derive(serde::Serialize)]
pub struct StabilityReport<'a> {
    scene: &'a str,
    scene_file: String,
    method: &'static str,
    fd_steps: [f64; 3],
    growth_tolerance: f64,
    /// The analysis at the scene's own friction law (null when it failed, see `error`).
    analysis: Option<&'a Analysis>,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    loci: Option<&'a Loci>,
}

impl<'a> StabilityReport<'a> {
    /// The report of `scene`'s analysis `an` and, if computed, its loci.
    pub fn new(
        scene: &'a Scene,
        an: &'a Result<Analysis, StabilityError>,
        loci: Option<&'a Loci>,
    ) -> StabilityReport<'a> {
        StabilityReport {
            scene: &scene.name,
            scene_file: scene.path.display().to_string(),
            method: METHOD,
            fd_steps: [
                stability::FD_STEP_POSITION,
                stability::FD_STEP_ANGLE,
                stability::FD_STEP_VELOCITY,
            ],
            growth_tolerance: stability::GROWTH_TOLERANCE,
            analysis: an.as_ref().ok(),
            error: an.as_ref().err().map(|e| e.to_string()),
            loci,
        }
    }

    /// Pretty JSON text, newline-terminated.
    pub fn to_json(&self) -> String {
        let mut text = serde_json::to_string_pretty(self).expect("report serialises");
        text.push('\n');
        text
    }
}
