//! Scene files: the TOML format, its defaults, and its validation into a [`Model`] plus run
//! settings. The format keeps the paper's vocabulary (a1, a2 in degrees, leading/trailing,
//! pretension) so that a reader of the paper can write a scene without translating.
//!
//! Every error names the file, the line and column, and the key. See `docs/scenes.md`.

use crate::laws::ContactSpring;
use crate::laws::{Friction, Switch};
use crate::model::{Anchor, Body, Contact, Face, Initial, Model, PaperParams, Slip, Spring, Start};
use crate::settings::{EngineSettings, Method, SolverSettings, SpringMode};
use nalgebra::Vector2;
use serde::Deserialize;
use std::fmt;
use std::path::{Path, PathBuf};
use toml::Spanned;

type Num = Spanned<f64>;

/// A scene that could not be read, parsed or validated.
#[derive(Debug, Clone)]
pub struct SceneError {
    pub file: PathBuf,
    /// 1-based line and column of the offending text, when known.
    pub line: Option<(usize, usize)>,
    /// Dotted key path, when known (`pad.mass`).
    pub key: Option<String>,
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some((l, c)) = self.line {
            write!(f, ":{l}:{c}")?;
        }
        if let Some(k) = &self.key {
            write!(f, ": key `{k}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for SceneError {}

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

/// A validated scene: the model, its time span and the settings of both backends.
#[derive(Clone, Debug)]
pub struct Scene {
    pub path: PathBuf,
    pub name: String,
    pub kind: ModelKind,
    pub model: Model,
    pub t_end: f64,
    pub solver: SolverSettings,
    pub engine: EngineSettings,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    name: Option<String>,
    model: Spanned<ModelKind>,
    t_end: Num,
    pad: Option<PadSec>,
    support: Option<SupportSec>,
    contact: Option<ContactSec>,
    /// General form: the force unit N/P0 and the contacts' default pretension.
    pretension: Option<Num>,
    bodies: Option<Vec<BodySec>>,
    springs: Option<Vec<SpringSec>>,
    contacts: Option<Vec<ContactPointSec>>,
    #[serde(default)]
    friction: FrictionSec,
    disc: DiscSec,
    #[serde(default)]
    initial: InitialSec,
    #[serde(default)]
    solver: SolverSec,
    #[serde(default)]
    engine: EngineSec,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PadSec {
    width: Num,
    height: Num,
    mass: Num,
    inertia: Option<Num>,
}

/// One value for both elements, or one each.
#[derive(Deserialize, Clone, Copy)]
#[serde(untagged)]
enum Pair {
    One(f64),
    Two([f64; 2]),
}

impl Pair {
    fn get(self) -> [f64; 2] {
        match self {
            Pair::One(v) => [v, v],
            Pair::Two(v) => v,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SupportSec {
    a1_deg: Num,
    a2_deg: Num,
    k: Spanned<Pair>,
    free_length: Spanned<Pair>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
enum SwitchKind {
    Smooth,
    Hard,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ContactSec {
    k: Spanned<Pair>,
    free_length: Spanned<Pair>,
    pretension: Num,
    #[serde(default = "default_switch")]
    switch: Spanned<SwitchKind>,
    sigma: Option<Num>,
}

fn default_switch() -> Spanned<SwitchKind> {
    Spanned::new(0..0, SwitchKind::Smooth)
}

#[derive(Deserialize, Clone, Copy, PartialEq, Default)]
#[serde(rename_all = "lowercase")]
enum LawKind {
    #[default]
    Coulomb,
    Stribeck,
    Regularised,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Default)]
#[serde(rename_all = "kebab-case")]
enum SlipKind {
    #[default]
    Centre,
    ContactPoint,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FrictionSec {
    #[serde(default)]
    law: LawKind,
    mu: Option<Num>,
    mu_static: Option<Num>,
    mu_kinetic: Option<Num>,
    v_stribeck: Option<Num>,
    v_regularise: Option<Num>,
    #[serde(default)]
    slip: SlipKind,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DiscSec {
    speed: Num,
    /// Distance between the disc's two faces (general form, for contacts on the bottom face).
    thickness: Option<Num>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BodySec {
    name: Spanned<String>,
    mass: Num,
    inertia: Option<Num>,
    width: Num,
    height: Num,
    x: Option<Num>,
    y: Option<Num>,
    theta_deg: Option<Num>,
    #[serde(default)]
    locked_rotation: bool,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum Corner {
    TopLeft,
    TopRight,
    BottomLeft,
    BottomRight,
    Centre,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SpringSec {
    name: Option<String>,
    body: Spanned<String>,
    point: Option<[f64; 2]>,
    corner: Option<Corner>,
    k: Num,
    free_length: Num,
    /// "ground" (default) or a body name.
    #[serde(default = "ground")]
    anchor: Spanned<String>,
    /// Direction from the attachment point to the anchor, from +x counter-clockwise: the
    /// anchor is placed so the spring is unstretched in the reference configuration.
    angle_deg: Option<Num>,
    /// Or the anchor point itself, in the anchor's frame (world for the ground).
    anchor_point: Option<Spanned<[f64; 2]>>,
}

fn ground() -> Spanned<String> {
    Spanned::new(0..0, "ground".to_string())
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
enum FaceKind {
    Top,
    Bottom,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ContactPointSec {
    name: Spanned<String>,
    body: Spanned<String>,
    point: Option<[f64; 2]>,
    corner: Option<Corner>,
    face: FaceKind,
    k: Num,
    free_length: Num,
    pretension: Option<Num>,
    #[serde(default = "default_switch")]
    switch: Spanned<SwitchKind>,
    sigma: Option<Num>,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Default)]
#[serde(rename_all = "kebab-case")]
enum StartKind {
    Reference,
    #[default]
    FrictionlessEquilibrium,
    Equilibrium,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct InitialSec {
    #[serde(default)]
    start: StartKind,
    #[serde(default)]
    perturbation: Perturbation,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct Perturbation {
    x: Option<Num>,
    y: Option<Num>,
    theta: Option<Num>,
    vx: Option<Num>,
    vy: Option<Num>,
    omega: Option<Num>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct SolverSec {
    method: Option<Method>,
    rtol: Option<Num>,
    atol: Option<Num>,
    dt: Option<Num>,
    max_steps: Option<Spanned<i64>>,
    output_dt: Option<Num>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct EngineSec {
    dt: Option<Num>,
    springs: Option<SpringMode>,
    half_step_start: Option<bool>,
    substeps: Option<Spanned<i64>>,
}

/// Default output step, s: resolves the paper's dynamics (kHz) with margin.
pub const DEFAULT_OUTPUT_DT: f64 = 1e-6;
/// Default relative and absolute tolerances of Dormand-Prince.
pub const DEFAULT_RTOL: f64 = 1e-10;
pub const DEFAULT_ATOL: f64 = 1e-13;
/// Most output samples a scene may ask for (t_end / output_dt): 1e9 rows is ~140 GB of CSV.
pub const MAX_SAMPLES: f64 = 1e9;
/// Most fixed steps (engine, RK4) a scene may ask for (t_end / dt): hours of work.
pub const MAX_FIXED_STEPS: f64 = 1e10;
/// Default engine step, s.
pub const DEFAULT_ENGINE_DT: f64 = 1e-6;

/// Checks of one number, each producing a message that names the key.
struct Checker<'a> {
    src: &'a str,
    file: &'a Path,
}

impl Checker<'_> {
    fn err(&self, span: std::ops::Range<usize>, key: &str, msg: String) -> SceneError {
        SceneError {
            file: self.file.to_path_buf(),
            line: if span.is_empty() && span.start == 0 {
                None
            } else {
                Some(line_col(self.src, span.start))
            },
            key: Some(key.to_string()),
            message: msg,
        }
    }
    fn finite(&self, v: &Num, key: &str) -> Result<f64, SceneError> {
        let x = *v.get_ref();
        if !x.is_finite() {
            return Err(self.err(
                v.span(),
                key,
                format!("must be a finite number (got {})", num(x)),
            ));
        }
        Ok(x)
    }
    fn positive(&self, v: &Num, key: &str) -> Result<f64, SceneError> {
        let x = self.finite(v, key)?;
        if x <= 0.0 {
            return Err(self.err(v.span(), key, format!("must be positive (got {})", num(x))));
        }
        Ok(x)
    }
    fn non_negative(&self, v: &Num, key: &str) -> Result<f64, SceneError> {
        let x = self.finite(v, key)?;
        if x < 0.0 {
            return Err(self.err(
                v.span(),
                key,
                format!("must not be negative (got {})", num(x)),
            ));
        }
        Ok(x)
    }
    fn pair_positive(&self, v: &Spanned<Pair>, key: &str) -> Result<[f64; 2], SceneError> {
        let p = v.get_ref().get();
        for (i, x) in p.iter().enumerate() {
            let k = format!("{key}[{i}]");
            if !x.is_finite() {
                return Err(self.err(
                    v.span(),
                    &k,
                    format!("must be a finite number (got {})", num(*x)),
                ));
            }
            if *x <= 0.0 {
                return Err(self.err(v.span(), &k, format!("must be positive (got {})", num(*x))));
            }
        }
        Ok(p)
    }
    fn opt(
        &self,
        v: &Option<Num>,
        key: &str,
        default: f64,
        positive: bool,
    ) -> Result<f64, SceneError> {
        match v {
            None => Ok(default),
            Some(v) if positive => self.positive(v, key),
            Some(v) => self.finite(v, key),
        }
    }
}

/// A number for a message: plain when of ordinary size, scientific otherwise (no 300-digit
/// decimals).
fn num(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-3..1e6).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// 1-based line and column of byte offset `at` in `src`.
fn line_col(src: &str, at: usize) -> (usize, usize) {
    let at = at.min(src.len());
    let before = &src[..at];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(at, |i| at - i - 1) + 1;
    (line, col)
}

/// Pull the key out of a serde message such as "unknown field `foo`" or "missing field `bar`".
fn key_in_message(msg: &str) -> Option<String> {
    let start = msg.find("field `")? + "field `".len();
    let end = start + msg[start..].find('`')?;
    Some(msg[start..end].to_string())
}

/// The dotted key whose text holds byte offset `at`: the last `[section]` header above it
/// and, if the line is `key = value`, that key. Used for messages the parser gives without one.
fn key_at(src: &str, at: usize) -> (Option<String>, Option<String>) {
    let at = at.min(src.len());
    let line_start = src[..at].rfind('\n').map_or(0, |i| i + 1);
    let line = src[line_start..].lines().next().unwrap_or("");
    let upto_line_end = line_start + line.len();
    let section = src[..upto_line_end]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| {
            l.trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim()
                .to_string()
        });
    let key = line
        .split_once('=')
        .filter(|_| !line.trim_start().starts_with('['))
        .map(|(k, _)| k.trim().to_string())
        .filter(|k| !k.is_empty() && !k.starts_with('#'));
    (section, key)
}

/// The best key path for a parse error: section from the position, field from the message
/// ("missing field `mass`" in `[pad]` gives `pad.mass`) or from the `key =` at the position.
fn error_key(src: &str, span: Option<std::ops::Range<usize>>, msg: &str) -> Option<String> {
    let (section, at_key) = span.map(|s| key_at(src, s.start)).unwrap_or((None, None));
    let field = key_in_message(msg).or(at_key)?;
    Some(match section {
        Some(sec) if !sec.is_empty() && !field.starts_with(&format!("{sec}.")) => {
            format!("{sec}.{field}")
        }
        _ => field,
    })
}

impl Scene {
    /// Read and validate the scene file at `path`.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let src = std::fs::read_to_string(path).map_err(|e| SceneError {
            file: path.to_path_buf(),
            line: None,
            key: None,
            message: format!("cannot read: {e}"),
        })?;
        Scene::parse(&src, path)
    }

    /// Parse and validate scene text `src`; `path` names it in messages and gives the default name.
    pub fn parse(src: &str, path: &Path) -> Result<Scene, SceneError> {
        let file: File = toml::from_str(src).map_err(|e| {
            let msg = e.message().trim_end().to_string();
            SceneError {
                file: path.to_path_buf(),
                line: e.span().map(|s| line_col(src, s.start)),
                key: error_key(src, e.span(), &msg),
                message: msg,
            }
        })?;
        let ck = Checker { src, file: path };
        build(&ck, file, path)
    }

    /// Parse `src` with some numeric keys replaced (dotted paths such as `support.a1_deg`):
    /// how sweeps vary any numeric key of a scene.
    pub fn parse_with(
        src: &str,
        path: &Path,
        overrides: &[(String, f64)],
    ) -> Result<Scene, SceneError> {
        if overrides.is_empty() {
            return Scene::parse(src, path);
        }
        let mut table: toml::Table = toml::from_str(src).map_err(|e| SceneError {
            file: path.to_path_buf(),
            line: e.span().map(|s| line_col(src, s.start)),
            key: None,
            message: e.message().to_string(),
        })?;
        for (key, value) in overrides {
            set_key(&mut table, key, *value).map_err(|m| SceneError {
                file: path.to_path_buf(),
                line: None,
                key: Some(key.clone()),
                message: m,
            })?;
        }
        let text = toml::to_string(&table).expect("a parsed table serialises");
        // Line numbers would point into the rewritten text: name the overrides instead.
        Scene::parse(&text, path).map_err(|mut e| {
            e.line = None;
            let list: Vec<String> = overrides
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect();
            e.message = format!("{} (with {})", e.message, list.join(", "));
            e
        })
    }

    /// A one-paragraph description of what the scene holds (for `squeal check`).
    pub fn describe(&self) -> String {
        use std::fmt::Write;
        let m = &self.model;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "scene {:?} ({}): {:?} model, t_end = {} s",
            self.name,
            self.path.display(),
            self.kind,
            self.t_end
        );
        for b in &m.bodies {
            let _ = writeln!(
                s,
                "  body {}: m = {} kg, I = {:.4e} kg m^2, 2w x 2h = {} x {} m{}, reference centre ({:.6}, {:.6}) m",
                b.name,
                num(b.mass),
                b.inertia,
                2.0 * b.half_width,
                2.0 * b.half_height,
                if b.locked_rotation { ", rotation locked" } else { "" },
                b.reference[0],
                b.reference[1]
            );
        }
        for sp in &m.springs {
            let a = match &sp.anchor {
                crate::model::Anchor::Ground(a) => format!("ground ({:.6}, {:.6})", a.x, a.y),
                crate::model::Anchor::Body { body, point } => {
                    format!("{} ({}, {})", m.bodies[*body].name, point.x, point.y)
                }
            };
            let _ = writeln!(
                s,
                "  support spring {}: k = {:e} N/m, L = {} m, at ({}, {}) of {}, anchored at {a}",
                sp.name, sp.k, sp.free_length, sp.point.x, sp.point.y, m.bodies[sp.body].name
            );
        }
        for c in &m.contacts {
            let _ = writeln!(
                s,
                "  contact {}: k = {:e} N/m, L = {} m, switch {:?}, at ({}, {}) of {}, disc face y = {}",
                c.name, c.spring.k, c.spring.free_length, c.spring.switch, c.point.x, c.point.y, m.bodies[c.body].name, c.face.level
            );
        }
        let _ = writeln!(
            s,
            "  pretension P0 = {} N, disc speed V = {} m/s, friction {:?} (slip at {:?}), start {:?}",
            m.pretension, m.disc_speed, m.friction, m.slip, m.initial.start
        );
        let _ = writeln!(
            s,
            "  ode: {:?}, rtol {:e}, atol {:e}, output every {:e} s; engine: dt {:e} s, springs {:?}, half-step start {}, {} substep(s)",
            self.solver.method, self.solver.rtol, self.solver.atol, self.solver.output_dt, self.engine.dt, self.engine.springs, self.engine.half_step_start, self.engine.substeps
        );
        s
    }
}

/// Scene keys that take integers.
const INTEGER_KEYS: [&str; 2] = ["engine.substeps", "solver.max_steps"];

/// Set the numeric value at a dotted path (`a.b.c`, or `a.b[1]` inside an array).
fn set_key(table: &mut toml::Table, key: &str, value: f64) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = table;
    for p in &parts[..parts.len() - 1] {
        cur = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("`{p}` is not a table"))?;
    }
    let last = parts[parts.len() - 1];
    if let Some(open) = last.find('[') {
        let name = &last[..open];
        let idx: usize = last[open + 1..]
            .trim_end_matches(']')
            .parse()
            .map_err(|_| format!("bad index in `{last}`"))?;
        let entry = cur
            .get_mut(name)
            .ok_or_else(|| format!("no key `{name}` to index"))?;
        if let Some(v) = entry.as_float().or(entry.as_integer().map(|i| i as f64)) {
            *entry = toml::Value::Array(vec![toml::Value::Float(v), toml::Value::Float(v)]);
        }
        let arr = entry
            .as_array_mut()
            .ok_or_else(|| format!("`{name}` is not an array"))?;
        let slot = arr
            .get_mut(idx)
            .ok_or_else(|| format!("index {idx} out of range"))?;
        *slot = toml::Value::Float(value);
    } else {
        // Integer keys (substeps, max_steps) stay integers when the value is whole.
        let v = match cur.get(last) {
            _ if INTEGER_KEYS.contains(&key) && value.fract() == 0.0 && value.abs() < 9e15 => {
                toml::Value::Integer(value as i64)
            }
            Some(toml::Value::Integer(_)) if value.fract() == 0.0 && value.abs() < 9e15 => {
                toml::Value::Integer(value as i64)
            }
            _ => toml::Value::Float(value),
        };
        cur.insert(last.to_string(), v);
    }
    Ok(())
}

fn build(ck: &Checker, f: File, path: &Path) -> Result<Scene, SceneError> {
    let kind = *f.model.get_ref();
    let t_end = ck.positive(&f.t_end, "t_end")?;
    let fr = &f.friction;
    if fr.law != LawKind::Regularised {
        if let Some(v) = &fr.v_regularise {
            return Err(ck.err(
                v.span(),
                "friction.v_regularise",
                "only applies to law = \"regularised\"".into(),
            ));
        }
    }
    let friction = match fr.law {
        LawKind::Coulomb | LawKind::Regularised => {
            for (v, k) in [
                (&fr.mu_static, "friction.mu_static"),
                (&fr.mu_kinetic, "friction.mu_kinetic"),
                (&fr.v_stribeck, "friction.v_stribeck"),
            ] {
                if let Some(v) = v {
                    return Err(ck.err(v.span(), k, "only applies to law = \"stribeck\"".into()));
                }
            }
            let mu = match &fr.mu {
                Some(v) => ck.non_negative(v, "friction.mu")?,
                None => 0.0,
            };
            if fr.law == LawKind::Coulomb {
                Friction::Coulomb { mu }
            } else {
                let v_reg = match &fr.v_regularise {
                    Some(v) => ck.positive(v, "friction.v_regularise")?,
                    None => {
                        return Err(ck.err(
                            f.model.span(),
                            "friction.v_regularise",
                            "required by law = \"regularised\"".into(),
                        ))
                    }
                };
                Friction::Regularised { mu, v_reg }
            }
        }
        LawKind::Stribeck => {
            if let Some(v) = &fr.mu {
                return Err(ck.err(
                    v.span(),
                    "friction.mu",
                    "law = \"stribeck\" takes mu_static and mu_kinetic".into(),
                ));
            }
            let need = |v: &Option<Num>, k: &str| -> Result<f64, SceneError> {
                match v {
                    Some(v) => ck.non_negative(v, k),
                    None => Err(SceneError {
                        file: path.to_path_buf(),
                        line: None,
                        key: Some(k.into()),
                        message: "required by law = \"stribeck\"".into(),
                    }),
                }
            };
            let mu_static = need(&fr.mu_static, "friction.mu_static")?;
            let mu_kinetic = need(&fr.mu_kinetic, "friction.mu_kinetic")?;
            let v_stribeck = need(&fr.v_stribeck, "friction.v_stribeck")?;
            if v_stribeck <= 0.0 {
                let v = fr.v_stribeck.as_ref().unwrap();
                return Err(ck.err(
                    v.span(),
                    "friction.v_stribeck",
                    format!("must be positive (got {v_stribeck})"),
                ));
            }
            Friction::Stribeck {
                mu_static,
                mu_kinetic,
                v_stribeck,
            }
        }
    };
    let slip = match fr.slip {
        SlipKind::Centre => Slip::Centre,
        SlipKind::ContactPoint => Slip::ContactPoint,
    };
    let speed = ck.finite(&f.disc.speed, "disc.speed")?;
    let pert = &f.initial.perturbation;
    let mut perturbation = [0.0; 6];
    for (i, (v, k)) in [
        (&pert.x, "x"),
        (&pert.y, "y"),
        (&pert.theta, "theta"),
        (&pert.vx, "vx"),
        (&pert.vy, "vy"),
        (&pert.omega, "omega"),
    ]
    .into_iter()
    .enumerate()
    {
        perturbation[i] = ck.opt(v, &format!("initial.perturbation.{k}"), 0.0, false)?;
    }
    let start = match f.initial.start {
        StartKind::Reference => Start::Reference,
        StartKind::FrictionlessEquilibrium => Start::FrictionlessEquilibrium,
        StartKind::Equilibrium => Start::Equilibrium,
    };
    let sv = &f.solver;
    let output_dt = ck.opt(&sv.output_dt, "solver.output_dt", DEFAULT_OUTPUT_DT, true)?;
    let solver = SolverSettings {
        method: sv.method.unwrap_or(Method::Dopri5),
        rtol: ck.opt(&sv.rtol, "solver.rtol", DEFAULT_RTOL, true)?,
        atol: ck.opt(&sv.atol, "solver.atol", DEFAULT_ATOL, true)?,
        dt: ck.opt(&sv.dt, "solver.dt", 1e-7, true)?,
        max_steps: match &sv.max_steps {
            None => 50_000_000,
            Some(v) if *v.get_ref() > 0 => *v.get_ref() as u64,
            Some(v) => {
                return Err(ck.err(
                    v.span(),
                    "solver.max_steps",
                    format!("must be positive (got {})", v.get_ref()),
                ))
            }
        },
        output_dt,
    };
    let ev = &f.engine;
    let engine = EngineSettings {
        dt: ck.opt(&ev.dt, "engine.dt", DEFAULT_ENGINE_DT, true)?,
        springs: ev.springs.unwrap_or(SpringMode::Force),
        half_step_start: ev.half_step_start.unwrap_or(true),
        substeps: match &ev.substeps {
            None => 1,
            Some(v) if (1..=64).contains(v.get_ref()) => *v.get_ref() as usize,
            Some(v) => {
                return Err(ck.err(
                    v.span(),
                    "engine.substeps",
                    format!("must be between 1 and 64 (got {})", v.get_ref()),
                ))
            }
        },
    };
    let out_span = || sv.output_dt.as_ref().map_or(0..0, |v| v.span());
    if output_dt > t_end {
        return Err(ck.err(
            out_span(),
            "solver.output_dt",
            format!("output step {output_dt:e} s exceeds t_end = {t_end:e} s"),
        ));
    }
    // Bounds on the work a scene may ask for, so a typo cannot start an endless run.
    let samples = t_end / output_dt;
    if samples > MAX_SAMPLES {
        return Err(ck.err(out_span(), "solver.output_dt", format!("{output_dt:e} s over t_end = {t_end:e} s gives {samples:.3e} output samples; at most {MAX_SAMPLES:e}")));
    }
    for (dt, key, span) in [
        (
            engine.dt,
            "engine.dt",
            ev.dt.as_ref().map_or(0..0, |v| v.span()),
        ),
        (
            solver.dt,
            "solver.dt",
            sv.dt.as_ref().map_or(0..0, |v| v.span()),
        ),
    ] {
        let steps = t_end / dt;
        if steps > MAX_FIXED_STEPS {
            return Err(ck.err(span, key, format!("{dt:e} s over t_end = {t_end:e} s gives {steps:.3e} steps; at most {MAX_FIXED_STEPS:e}")));
        }
    }
    let initial = Initial {
        start,
        perturbation,
    };
    let name = f.name.clone().unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    });
    let model = match kind {
        ModelKind::Pad3 | ModelKind::Prior2 => {
            for (present, key) in [
                (f.bodies.is_some(), "bodies"),
                (f.springs.is_some(), "springs"),
                (f.contacts.is_some(), "contacts"),
                (f.pretension.is_some(), "pretension"),
                (f.disc.thickness.is_some(), "disc.thickness"),
            ] {
                if present {
                    return Err(ck.err(f.model.span(), key, "belongs to model = \"general\"; the paper models take [pad], [support] and [contact]".into()));
                }
            }
            let need = |present: bool, key: &str| {
                if present {
                    Ok(())
                } else {
                    Err(ck.err(
                        f.model.span(),
                        key,
                        format!("missing section [{key}] (required by this model)"),
                    ))
                }
            };
            need(f.pad.is_some(), "pad")?;
            need(f.support.is_some(), "support")?;
            need(f.contact.is_some(), "contact")?;
            let params = paper_params(ck, &f, kind, friction, slip, speed, initial)?;
            match kind {
                ModelKind::Pad3 => Model::pad3(&name, &params),
                _ => Model::prior2(&name, &params),
            }
        }
        ModelKind::General => {
            for (present, key) in [
                (f.pad.is_some(), "pad"),
                (f.support.is_some(), "support"),
                (f.contact.is_some(), "contact"),
            ] {
                if present {
                    return Err(ck.err(f.model.span(), key, "belongs to the paper models; model = \"general\" takes [[bodies]], [[springs]] and [[contacts]]".into()));
                }
            }
            general_model(ck, &f, &name, friction, slip, speed, initial)?
        }
    };
    check_model(ck, &f, &model)?;
    Ok(Scene {
        path: path.to_path_buf(),
        name,
        kind,
        model,
        t_end,
        solver,
        engine,
    })
}

/// Checks of the resolved model that the keys alone cannot catch: a support spring whose
/// ends coincide in the reference configuration (its direction is undefined), and forces that
/// overflow there (numbers out of range).
fn check_model(ck: &Checker, f: &File, model: &Model) -> Result<(), SceneError> {
    let paper = f.support.as_ref();
    for (i, sp) in model.springs.iter().enumerate() {
        let [x, y, th] = model.bodies[sp.body].reference;
        let p = crate::model::world_point(x, y, th, sp.point);
        let a = match &sp.anchor {
            Anchor::Ground(a) => *a,
            Anchor::Body { body, point } => {
                let [x, y, th] = model.bodies[*body].reference;
                crate::model::world_point(x, y, th, *point)
            }
        };
        if !((p - a).norm() > 1e-9 * sp.free_length.max(1e-300)) {
            let (key, span) = match paper {
                Some(s) => (format!("support.free_length[{i}]"), s.free_length.span()),
                None => (format!("springs[{i}].free_length"), f.model.span()),
            };
            return Err(ck.err(
                span,
                &key,
                format!(
                    "spring `{}` has (numerically) zero length in the reference configuration",
                    sp.name
                ),
            ));
        }
    }
    let sys = crate::mechanics::System::new(model);
    let mut q = [0.0; 3 * crate::model::MAX_BODIES];
    sys.loads(
        &model.reference_state(),
        &[true; crate::model::MAX_CONTACTS],
        &mut q,
    );
    if !q.iter().all(|v| v.is_finite()) {
        return Err(ck.err(f.model.span(), "model", "the forces in the reference configuration are not finite: a stiffness, length or pretension is out of range".into()));
    }
    Ok(())
}

/// Contact switch from `switch` and `sigma` keys under `prefix`.
fn parse_switch(
    ck: &Checker,
    switch: &Spanned<SwitchKind>,
    sigma: &Option<Num>,
    prefix: &str,
) -> Result<Switch, SceneError> {
    Ok(match *switch.get_ref() {
        SwitchKind::Hard => {
            if let Some(s) = sigma {
                return Err(ck.err(
                    s.span(),
                    &format!("{prefix}sigma"),
                    "sigma only applies to switch = \"smooth\"".into(),
                ));
            }
            Switch::Hard
        }
        SwitchKind::Smooth => Switch::Smooth {
            sigma: ck.opt(sigma, &format!("{prefix}sigma"), 1e6, true)?,
        },
    })
}

/// The paper models' parameters from [pad], [support] and [contact].
fn paper_params(
    ck: &Checker,
    f: &File,
    kind: ModelKind,
    friction: Friction,
    slip: Slip,
    speed: f64,
    initial: Initial,
) -> Result<PaperParams, SceneError> {
    let (pad, support, contact) = (
        f.pad.as_ref().unwrap(),
        f.support.as_ref().unwrap(),
        f.contact.as_ref().unwrap(),
    );
    let width = ck.positive(&pad.width, "pad.width")?;
    let height = ck.positive(&pad.height, "pad.height")?;
    let mass = ck.positive(&pad.mass, "pad.mass")?;
    let inertia = match &pad.inertia {
        Some(v) => Some(ck.positive(v, "pad.inertia")?),
        None => None,
    };
    let a1 = ck.finite(&support.a1_deg, "support.a1_deg")?;
    let a2 = ck.finite(&support.a2_deg, "support.a2_deg")?;
    let support_k = ck.pair_positive(&support.k, "support.k")?;
    let support_l = ck.pair_positive(&support.free_length, "support.free_length")?;
    let contact_k = ck.pair_positive(&contact.k, "contact.k")?;
    let contact_l = ck.pair_positive(&contact.free_length, "contact.free_length")?;
    let p0 = ck.positive(&contact.pretension, "contact.pretension")?;
    if kind == ModelKind::Prior2 {
        for (v, key) in [
            (&contact.k, "contact.k"),
            (&contact.free_length, "contact.free_length"),
        ] {
            let p = v.get_ref().get();
            if p[0] != p[1] {
                return Err(ck.err(
                    v.span(),
                    key,
                    "the prior model has one contact spring: give a single number".into(),
                ));
            }
        }
    }
    for j in 0..2 {
        let delta0 = p0 / contact_k[j];
        if delta0 >= contact_l[j] {
            return Err(ck.err(
                contact.pretension.span(),
                "contact.pretension",
                format!(
                    "pretension {p0} N compresses contact spring {} by {delta0:e} m, past its free length {} m (zero or negative length)",
                    j + 3,
                    contact_l[j]
                ),
            ));
        }
    }
    // Both contacts rest on one flat disc: L3 - P0/k3 must equal L4 - P0/k4 (MODEL.md).
    let gap = |j: usize| contact_l[j] - p0 / contact_k[j];
    if kind == ModelKind::Pad3 && (gap(0) - gap(1)).abs() > 1e-12 * contact_l[0].max(contact_l[1]) {
        return Err(ck.err(
            contact.free_length.span(),
            "contact.free_length",
            format!(
                "the pretensioned contact springs must have equal lengths on a flat disc: L3 - P0/k3 = {:e} m but L4 - P0/k4 = {:e} m",
                gap(0),
                gap(1)
            ),
        ));
    }
    let switch = parse_switch(ck, &contact.switch, &contact.sigma, "contact.")?;
    Ok(PaperParams {
        width,
        height,
        mass,
        inertia,
        a1_deg: a1,
        a2_deg: a2,
        support_k,
        support_free_length: support_l,
        contact_k,
        contact_free_length: contact_l,
        pretension: p0,
        switch,
        friction,
        slip,
        disc_speed: speed,
        initial,
    })
}

/// A body point given as `point = [u, v]` or `corner = "..."` (exactly one).
fn body_point(
    ck: &Checker,
    point: Option<[f64; 2]>,
    corner: Option<Corner>,
    body: &Body,
    key: &str,
    span: std::ops::Range<usize>,
) -> Result<Vector2<f64>, SceneError> {
    let (w, h) = (body.half_width, body.half_height);
    match (point, corner) {
        (Some(p), None) if p.iter().all(|v| v.is_finite()) => Ok(Vector2::new(p[0], p[1])),
        (Some(_), None) => Err(ck.err(span, &format!("{key}.point"), "must be finite".into())),
        (None, Some(c)) => Ok(match c {
            Corner::TopLeft => Vector2::new(-w, h),
            Corner::TopRight => Vector2::new(w, h),
            Corner::BottomLeft => Vector2::new(-w, -h),
            Corner::BottomRight => Vector2::new(w, -h),
            Corner::Centre => Vector2::zeros(),
        }),
        _ => Err(ck.err(
            span,
            key,
            "give exactly one of `point` (body frame, m) and `corner`".into(),
        )),
    }
}

/// The general form: [[bodies]], [[springs]], [[contacts]] on a disc with a top face at y = 0
/// and a bottom face at y = -thickness.
fn general_model(
    ck: &Checker,
    f: &File,
    name: &str,
    friction: Friction,
    slip: Slip,
    speed: f64,
    initial: Initial,
) -> Result<Model, SceneError> {
    let whole = || f.model.span();
    let p0 = match &f.pretension {
        Some(v) => ck.positive(v, "pretension")?,
        None => {
            return Err(ck.err(
                whole(),
                "pretension",
                "required by model = \"general\" (the force unit of N/P0)".into(),
            ))
        }
    };
    let thickness = match &f.disc.thickness {
        Some(v) => Some(ck.positive(v, "disc.thickness")?),
        None => None,
    };
    let secs = f.bodies.as_deref().unwrap_or_default();
    if secs.is_empty() || secs.len() > crate::model::MAX_BODIES {
        return Err(ck.err(
            whole(),
            "bodies",
            format!("give 1 to {} [[bodies]]", crate::model::MAX_BODIES),
        ));
    }
    let mut bodies: Vec<Body> = Vec::new();
    for (i, b) in secs.iter().enumerate() {
        let key = format!("bodies[{i}]");
        let bname = b.name.get_ref().clone();
        if bname == "ground" || bodies.iter().any(|o| o.name == bname) {
            return Err(ck.err(
                b.name.span(),
                &format!("{key}.name"),
                format!("body name `{bname}` is reserved or used twice"),
            ));
        }
        let width = ck.positive(&b.width, &format!("{key}.width"))?;
        let height = ck.positive(&b.height, &format!("{key}.height"))?;
        let mass = ck.positive(&b.mass, &format!("{key}.mass"))?;
        let inertia = match &b.inertia {
            Some(v) => ck.positive(v, &format!("{key}.inertia"))?,
            None => mass * (width * width + height * height) / 12.0,
        };
        bodies.push(Body {
            name: bname,
            mass,
            inertia,
            half_width: 0.5 * width,
            half_height: 0.5 * height,
            locked_rotation: b.locked_rotation,
            reference: [
                ck.opt(&b.x, &format!("{key}.x"), 0.0, false)?,
                f64::NAN, // resolved below from y or the body's contacts
                ck.opt(&b.theta_deg, &format!("{key}.theta_deg"), 0.0, false)?
                    .to_radians(),
            ],
        });
    }
    let names: Vec<String> = bodies.iter().map(|b| b.name.clone()).collect();
    let find = |n: &Spanned<String>, key: &str| -> Result<usize, SceneError> {
        names
            .iter()
            .position(|b| b == n.get_ref())
            .ok_or_else(|| ck.err(n.span(), key, format!("no body named `{}`", n.get_ref())))
    };
    // Contacts: each pretensioned by its own P (default P0) in the reference configuration.
    let csecs = f.contacts.as_deref().unwrap_or_default();
    if csecs.len() > crate::model::MAX_CONTACTS {
        return Err(ck.err(
            whole(),
            "contacts",
            format!("at most {} contacts", crate::model::MAX_CONTACTS),
        ));
    }
    let mut contacts: Vec<Contact> = Vec::new();
    let mut rest: Vec<(usize, f64, String, std::ops::Range<usize>)> = Vec::new(); // body, implied y0, key, span
    for (i, c) in csecs.iter().enumerate() {
        let key = format!("contacts[{i}]");
        let cname = c.name.get_ref().clone();
        if contacts.iter().any(|o| o.name == cname) {
            return Err(ck.err(
                c.name.span(),
                &format!("{key}.name"),
                format!("contact name `{cname}` used twice"),
            ));
        }
        let b = find(&c.body, &format!("{key}.body"))?;
        let point = body_point(ck, c.point, c.corner, &bodies[b], &key, c.name.span())?;
        let k = ck.positive(&c.k, &format!("{key}.k"))?;
        let free_length = ck.positive(&c.free_length, &format!("{key}.free_length"))?;
        let p = match &c.pretension {
            Some(v) => ck.positive(v, &format!("{key}.pretension"))?,
            None => p0,
        };
        if p / k >= free_length {
            return Err(ck.err(c.k.span(), &format!("{key}.pretension"), format!("pretension {p} N compresses the spring by {:e} m, past its free length {free_length} m", p / k)));
        }
        let face = match c.face {
            FaceKind::Top => Face {
                level: 0.0,
                normal: 1.0,
            },
            FaceKind::Bottom => match thickness {
                Some(t) => Face {
                    level: -t,
                    normal: -1.0,
                },
                None => {
                    return Err(ck.err(
                        c.name.span(),
                        "disc.thickness",
                        "required by contacts on the bottom face".into(),
                    ))
                }
            },
        };
        let switch = parse_switch(ck, &c.switch, &c.sigma, &format!("{key}."))?;
        // Centre height that gives this contact length L - P/k at the reference angle.
        let th = bodies[b].reference[2];
        let rel_y = point.x * th.sin() + point.y * th.cos();
        let y0 = face.level + face.normal * (free_length - p / k) - rel_y;
        rest.push((b, y0, format!("{key}.pretension"), c.k.span()));
        contacts.push(Contact {
            name: cname,
            body: b,
            point,
            face,
            spring: ContactSpring {
                k,
                free_length,
                switch,
            },
            law: Default::default(),
        });
    }
    for (i, (b, sec)) in bodies.iter_mut().zip(secs).enumerate() {
        let implied: Vec<_> = rest.iter().filter(|r| r.0 == i).collect();
        let given = match &sec.y {
            Some(v) => Some(ck.finite(v, &format!("bodies[{i}].y"))?),
            None => None,
        };
        let y = match (given, implied.first()) {
            (Some(y), _) => y,
            (None, Some(r)) => r.1,
            (None, None) => {
                return Err(ck.err(
                    sec.name.span(),
                    &format!("bodies[{i}].y"),
                    "required for a body without contacts".into(),
                ))
            }
        };
        for r in &implied {
            if (r.1 - y).abs() > 1e-12 * (1.0 + y.abs()) {
                return Err(ck.err(r.3.clone(), &r.2, format!("inconsistent with body `{}`: its pretension puts the centre at y = {:e} m, not {:e} m", b.name, r.1, y)));
            }
        }
        b.reference[1] = y;
    }
    let mut springs = Vec::new();
    for (i, sp) in f.springs.as_deref().unwrap_or_default().iter().enumerate() {
        let key = format!("springs[{i}]");
        let b = find(&sp.body, &format!("{key}.body"))?;
        let point = body_point(ck, sp.point, sp.corner, &bodies[b], &key, sp.body.span())?;
        let k = ck.positive(&sp.k, &format!("{key}.k"))?;
        let free_length = ck.positive(&sp.free_length, &format!("{key}.free_length"))?;
        let [x, y, th] = bodies[b].reference;
        let p = crate::model::world_point(x, y, th, point);
        let on = if sp.anchor.get_ref() == "ground" {
            None
        } else {
            Some(find(&sp.anchor, &format!("{key}.anchor"))?)
        };
        if on == Some(b) {
            return Err(ck.err(
                sp.anchor.span(),
                &format!("{key}.anchor"),
                "a spring cannot join a body to itself".into(),
            ));
        }
        let anchor_world = match (&sp.angle_deg, &sp.anchor_point) {
            (Some(a), None) => {
                let a = ck.finite(a, &format!("{key}.angle_deg"))?.to_radians();
                p + Vector2::new(a.cos(), a.sin()) * free_length
            }
            (None, Some(ap)) => {
                let q = *ap.get_ref();
                if !q.iter().all(|v| v.is_finite()) {
                    return Err(ck.err(
                        ap.span(),
                        &format!("{key}.anchor_point"),
                        "must be finite".into(),
                    ));
                }
                match on {
                    None => Vector2::new(q[0], q[1]),
                    Some(o) => {
                        let [ox, oy, oth] = bodies[o].reference;
                        crate::model::world_point(ox, oy, oth, Vector2::new(q[0], q[1]))
                    }
                }
            }
            _ => {
                return Err(ck.err(
                    sp.body.span(),
                    &key,
                    "give exactly one of `angle_deg` and `anchor_point`".into(),
                ))
            }
        };
        if (anchor_world - p).norm() <= 1e-9 * free_length {
            return Err(ck.err(
                sp.body.span(),
                &key,
                "the spring has zero length in the reference configuration".into(),
            ));
        }
        let anchor = match on {
            None => Anchor::Ground(anchor_world),
            Some(o) => {
                let [ox, oy, oth] = bodies[o].reference;
                let d = anchor_world - Vector2::new(ox, oy);
                let (s, c) = oth.sin_cos();
                Anchor::Body {
                    body: o,
                    point: Vector2::new(c * d.x + s * d.y, -s * d.x + c * d.y),
                }
            }
        };
        springs.push(Spring {
            name: sp.name.clone().unwrap_or_else(|| format!("spring{i}")),
            body: b,
            point,
            anchor,
            k,
            free_length,
        });
    }
    Ok(Model {
        name: name.into(),
        bodies,
        springs,
        contacts,
        disc_speed: speed,
        friction,
        slip,
        pretension: p0,
        initial,
    })
}
