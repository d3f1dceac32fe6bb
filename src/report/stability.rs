//! `stability.json`: the analysis at the scene's friction, its method and settings, and the
//! loci over mu when asked for.

use crate::analysis::stability::{Analysis, Loci, StabilityError};
use crate::scene::Scene;

/// How the analysis is computed, as stated in the file.
const METHOD: &str = "exact Jacobian of the first-order system at the static equilibrium with friction (dual numbers over the element laws; a custom law without partials: Richardson differences with an error estimate); balanced real Schur (half size s^2 = eig(K) when the damping block is zero); each growth rate bounded by the eigenpair's backward error times its condition number from left and right eigenvectors";

/// The contents of stability.json.
#[derive(serde::Serialize)]
pub struct StabilityReport<'a> {
    scene: &'a str,
    scene_file: String,
    method: &'static str,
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
