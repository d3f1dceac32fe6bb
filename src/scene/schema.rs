//! The TOML schema of a scene file: serde types with the spans the checks need, nothing
//! resolved yet. Unknown keys are rejected (`deny_unknown_fields`).

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;
use std::fmt;
use toml::Spanned;

pub(super) type Num = Spanned<f64>;

/// Which model a scene describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// The paper's 3-DOF rigid pad.
    Pad3,
    /// The prior 2-DOF particle model (paper ref. 10).
    Prior2,
    /// Any set of bodies, springs and contacts (e.g. a two-pad caliper), given as lists.
    General,
}

impl fmt::Display for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ModelKind::Pad3 => "3-DOF pad (pad3)",
            ModelKind::Prior2 => "prior 2-DOF particle (prior2)",
            ModelKind::General => "general",
        })
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct File {
    pub name: Option<String>,
    pub model: Spanned<ModelKind>,
    pub t_end: Num,
    pub pad: Option<PadSec>,
    pub support: Option<SupportSec>,
    pub contact: Option<ContactSec>,
    /// General form: the force unit N/P0 and the contacts' default pretension.
    pub pretension: Option<Num>,
    pub bodies: Option<Vec<BodySec>>,
    pub springs: Option<Vec<SpringSec>>,
    pub contacts: Option<Vec<ContactPointSec>>,
    /// Rayleigh damping `[damping] alpha, beta` (any model).
    pub damping: Option<DampingSec>,
    #[serde(default)]
    pub friction: FrictionSec,
    pub disc: DiscSec,
    #[serde(default)]
    pub initial: InitialSec,
    #[serde(default)]
    pub solver: SolverSec,
    #[serde(default)]
    pub engine: EngineSec,
}

/// `[damping]`: Rayleigh damping C = alpha M + beta K; each key defaults to 0.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DampingSec {
    /// Mass-proportional coefficient, 1/s.
    pub alpha: Option<Num>,
    /// Stiffness-proportional coefficient, s.
    pub beta: Option<Num>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PadSec {
    pub width: Num,
    pub height: Num,
    pub mass: Num,
    pub inertia: Option<Num>,
}

/// One value for both elements, or one each: `k = 1e7` or `k = [1e7, 2e7]`.
#[derive(Clone, Copy)]
pub(super) enum Pair {
    One(f64),
    Two([f64; 2]),
}

impl Pair {
    pub fn get(self) -> [f64; 2] {
        match self {
            Pair::One(v) => [v, v],
            Pair::Two(v) => v,
        }
    }
}

/// Collect a TOML array of numbers, failing (with the length) unless it has `n` of them.
fn exactly<'de, A: SeqAccess<'de>, V: Visitor<'de>>(
    mut seq: A,
    n: usize,
    v: &V,
) -> Result<Vec<f64>, A::Error> {
    let mut out = Vec::new();
    while let Some(x) = seq.next_element::<f64>()? {
        out.push(x);
        if out.len() > n {
            // Count the rest without keeping it, for the message.
            let mut len = out.len();
            while seq.next_element::<de::IgnoredAny>()?.is_some() {
                len += 1;
            }
            return Err(de::Error::invalid_length(len, v));
        }
    }
    if out.len() != n {
        return Err(de::Error::invalid_length(out.len(), v));
    }
    Ok(out)
}

struct PairVisitor;

impl<'de> Visitor<'de> for PairVisitor {
    type Value = Pair;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("one number, or an array of two numbers [first, second]")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Pair, E> {
        Ok(Pair::One(v))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Pair, E> {
        Ok(Pair::One(v as f64))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Pair, E> {
        Ok(Pair::One(v as f64))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Pair, A::Error> {
        let v = exactly(seq, 2, &self)?;
        Ok(Pair::Two([v[0], v[1]]))
    }
}

impl<'de> Deserialize<'de> for Pair {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Pair, D::Error> {
        d.deserialize_any(PairVisitor)
    }
}

/// A point or vector of exactly two numbers `[u, v]` (a longer array is an error, not cut).
#[derive(Clone, Copy)]
pub(super) struct Vec2(pub [f64; 2]);

struct Vec2Visitor;

impl<'de> Visitor<'de> for Vec2Visitor {
    type Value = Vec2;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an array of two numbers [u, v]")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Vec2, A::Error> {
        let v = exactly(seq, 2, &self)?;
        Ok(Vec2([v[0], v[1]]))
    }
}

impl<'de> Deserialize<'de> for Vec2 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Vec2, D::Error> {
        d.deserialize_seq(Vec2Visitor)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SupportSec {
    pub a1_deg: Num,
    pub a2_deg: Num,
    pub k: Spanned<Pair>,
    pub free_length: Spanned<Pair>,
    /// Dashpots parallel to k1, k2, N s/m (default 0).
    pub c: Option<Spanned<Pair>>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
pub(super) enum SwitchKind {
    Smooth,
    Hard,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ContactSec {
    pub k: Spanned<Pair>,
    pub free_length: Spanned<Pair>,
    /// Dashpots parallel to the contact springs, N s/m (default 0).
    pub c: Option<Spanned<Pair>>,
    pub pretension: Num,
    #[serde(default = "default_switch")]
    pub switch: Spanned<SwitchKind>,
    pub sigma: Option<Num>,
}

fn default_switch() -> Spanned<SwitchKind> {
    Spanned::new(0..0, SwitchKind::Smooth)
}

#[derive(Deserialize, Clone, Copy, PartialEq, Default)]
#[serde(rename_all = "lowercase")]
pub(super) enum LawKind {
    #[default]
    Coulomb,
    Stribeck,
    Regularised,
    /// Static and kinetic coefficients with a true stick phase.
    #[serde(rename = "stick-slip")]
    StickSlip,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Default)]
#[serde(rename_all = "kebab-case")]
pub(super) enum SlipKind {
    #[default]
    Centre,
    ContactPoint,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct FrictionSec {
    #[serde(default)]
    pub law: LawKind,
    pub mu: Option<Num>,
    pub mu_static: Option<Num>,
    pub mu_kinetic: Option<Num>,
    pub v_stribeck: Option<Num>,
    pub v_regularise: Option<Num>,
    #[serde(default)]
    pub slip: SlipKind,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DiscSec {
    pub speed: Num,
    /// Distance between the disc's two faces (general form, for contacts on the bottom face).
    pub thickness: Option<Num>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BodySec {
    pub name: Spanned<String>,
    pub mass: Num,
    pub inertia: Option<Num>,
    pub width: Num,
    pub height: Num,
    pub x: Option<Num>,
    pub y: Option<Num>,
    pub theta_deg: Option<Num>,
    #[serde(default)]
    pub locked_rotation: bool,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
pub(super) enum Corner {
    TopLeft,
    TopRight,
    BottomLeft,
    BottomRight,
    Centre,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SpringSec {
    pub name: Option<Spanned<String>>,
    pub body: Spanned<String>,
    pub point: Option<Spanned<Vec2>>,
    pub corner: Option<Corner>,
    pub k: Num,
    pub free_length: Num,
    /// "ground" (default) or a body name.
    #[serde(default = "ground")]
    pub anchor: Spanned<String>,
    /// Direction from the attachment point to the anchor, from +x counter-clockwise: the
    /// anchor is placed so the spring is unstretched in the reference configuration.
    pub angle_deg: Option<Num>,
    /// Or the anchor point itself, in the anchor's frame (world for the ground).
    pub anchor_point: Option<Spanned<Vec2>>,
    /// Parallel dashpot, N s/m (default 0).
    pub c: Option<Num>,
}

fn ground() -> Spanned<String> {
    Spanned::new(0..0, "ground".to_string())
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
pub(super) enum FaceKind {
    Top,
    Bottom,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ContactPointSec {
    pub name: Spanned<String>,
    pub body: Spanned<String>,
    pub point: Option<Spanned<Vec2>>,
    pub corner: Option<Corner>,
    pub face: Spanned<FaceKind>,
    pub k: Num,
    pub free_length: Num,
    pub pretension: Option<Num>,
    #[serde(default = "default_switch")]
    pub switch: Spanned<SwitchKind>,
    pub sigma: Option<Num>,
    /// Parallel dashpot, N s/m (default 0).
    pub c: Option<Num>,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Default)]
#[serde(rename_all = "kebab-case")]
pub(super) enum StartKind {
    Reference,
    #[default]
    FrictionlessEquilibrium,
    Equilibrium,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct InitialSec {
    #[serde(default)]
    pub start: StartKind,
    #[serde(default)]
    pub perturbation: Perturbation,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct Perturbation {
    pub x: Option<Num>,
    pub y: Option<Num>,
    pub theta: Option<Num>,
    pub vx: Option<Num>,
    pub vy: Option<Num>,
    pub omega: Option<Num>,
}

/// `solver.method`, spelled as in the file.
#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
pub(super) enum MethodKind {
    Dopri5,
    Dop853,
    Rk4,
}

/// `engine.springs`, spelled as in the file.
#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
pub(super) enum SpringModeKind {
    Force,
    Joint,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct SolverSec {
    pub method: Option<MethodKind>,
    pub rtol: Option<Num>,
    pub atol: Option<Num>,
    pub atol_scale: Option<Num>,
    pub dt: Option<Num>,
    pub max_steps: Option<Spanned<i64>>,
    pub output_dt: Option<Num>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct EngineSec {
    pub dt: Option<Num>,
    pub springs: Option<SpringModeKind>,
    pub half_step_start: Option<bool>,
    pub substeps: Option<Spanned<i64>>,
    pub scheme: Option<crate::settings::Scheme>,
}
