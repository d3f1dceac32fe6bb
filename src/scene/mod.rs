//! Scene files: the TOML format, its defaults, and its validation into a [`Model`] plus run
//! settings. The format keeps the paper's vocabulary (a1, a2 in degrees, leading/trailing,
//! pretension) so that a reader of the paper can write a scene without translating.
//!
//! Every error names the file, the line and column, and the key. See `docs/scenes.md`.
//! Layout: `schema` (serde types), `checks` (spans and keys), `common` (friction, disc,
//! initial state, switch: both forms), `build` (top level and paper models), `general`
//! (the general form, through the model builder), `solver` (`[solver]` and
//! `[engine]`), `overrides` (`--set`), `describe` (what `squeal check` prints). The scene
//! imports the model and the settings only.

mod build;
mod checks;
mod common;
mod describe;
mod general;
mod overrides;
mod schema;
mod solver;

use crate::model::Model;
use crate::settings::{EngineSettings, SolverSettings};
use std::fmt;
use std::io::Read;
use std::path::{Path, PathBuf};

pub use describe::readable;
pub use schema::ModelKind;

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

/// Default output step, s: resolves the paper's dynamics (kHz) with margin.
pub const DEFAULT_OUTPUT_DT: f64 = 1e-6;
/// Default relative tolerance of the adaptive ODE; the absolute tolerance defaults to it
/// times each state's natural size (`solver.atol_scale`, [`crate::settings::Atol`]).
pub const DEFAULT_RTOL: f64 = 1e-10;
/// Most output samples a scene may ask for (t_end / output_dt): 1e9 rows is ~140 GB of CSV.
pub const MAX_SAMPLES: f64 = 1e9;
/// Most fixed steps (engine, RK4) a scene may ask for (t_end / dt): hours of work.
pub const MAX_FIXED_STEPS: f64 = 1e10;
/// Default engine step, s.
pub const DEFAULT_ENGINE_DT: f64 = 1e-6;
/// Largest scene file read, bytes: a scene is a page of text; this bounds `/dev/zero`.
pub const MAX_SCENE_BYTES: u64 = 1 << 20;

impl Scene {
    /// Read and validate the scene file at `path` (see [`read_source`]).
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        Scene::parse(&read_source(path)?, path)
    }

    /// Parse and validate scene text `src`; `path` names it in messages and gives the default name.
    pub fn parse(src: &str, path: &Path) -> Result<Scene, SceneError> {
        let file: schema::File =
            toml::from_str(src).map_err(|e| checks::parse_error(src, path, &e))?;
        let ck = checks::Checker { src, file: path };
        build::build(&ck, file, path)
    }

    /// Parse `src` with some numeric keys replaced (key paths such as `support.a1_deg`,
    /// `contact.k[1]`, `springs[0].k` or `springs.NAME.k`; see `docs/scenes.md`): how
    /// `--set`, sweeps and bifurcations vary any numeric key of a scene. The values are
    /// written into the text, so the file's own rules decide, and messages keep the lines
    /// of the keys not overridden.
    pub fn parse_with(
        src: &str,
        path: &Path,
        overrides: &[(String, f64)],
    ) -> Result<Scene, SceneError> {
        if overrides.is_empty() {
            return Scene::parse(src, path);
        }
        overrides::parse_with(src, path, overrides)
    }

    /// A one-paragraph description of what the scene holds (for `squeal check`).
    pub fn describe(&self) -> String {
        describe::describe(self)
    }
}

/// The text of the scene file at `path`: the one reader of every command. A regular file
/// (not a FIFO or a device: those would hang or never end) of at most [`MAX_SCENE_BYTES`],
/// in UTF-8 (an invalid byte is named by line and column).
pub fn read_source(path: &Path) -> Result<String, SceneError> {
    let fail = |message: String| SceneError {
        file: path.to_path_buf(),
        line: None,
        key: None,
        message,
    };
    let meta = std::fs::metadata(path).map_err(|e| fail(format!("cannot read: {e}")))?;
    if !meta.is_file() {
        return Err(fail("cannot read: not a regular file".into()));
    }
    let too_big = |n: u64| {
        fail(format!(
            "too large: {n} bytes (a scene is at most {MAX_SCENE_BYTES} bytes)"
        ))
    };
    if meta.len() > MAX_SCENE_BYTES {
        return Err(too_big(meta.len()));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_SCENE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| fail(format!("cannot read: {e}")))?;
    if bytes.len() as u64 > MAX_SCENE_BYTES {
        return Err(too_big(bytes.len() as u64));
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let valid = std::str::from_utf8(&e.as_bytes()[..at]).unwrap_or_default();
        SceneError {
            file: path.to_path_buf(),
            line: Some(checks::line_col(valid, at)),
            key: None,
            message: format!("invalid UTF-8 at byte offset {at}"),
        }
    })
}

/// Scene text `src` with the overrides written in (as [`Scene::parse_with`] does): the text
/// of the scene a command with `--set` runs, for analyses that re-parse it at other values.
pub fn apply_overrides(
    src: &str,
    path: &Path,
    overrides: &[(String, f64)],
) -> Result<String, SceneError> {
    overrides::apply_text(src, path, overrides)
}

pub(crate) use checks::shorten;
pub use overrides::check_key;

/// 1-based line and column of the value of dotted `key` (`solver.dt`) in scene text `src`,
/// if the key is written there: for messages about settings checked after parsing.
pub fn key_position(src: &str, key: &str) -> Option<(usize, usize)> {
    let doc = toml::de::DeTable::parse(src).ok()?;
    let mut table = doc.get_ref();
    let parts: Vec<&str> = key.split('.').collect();
    for (i, p) in parts.iter().enumerate() {
        let v = table.get(*p)?;
        if i + 1 == parts.len() {
            return Some(checks::line_col(src, v.span().start));
        }
        match v.get_ref() {
            toml::de::DeValue::Table(t) => table = t,
            _ => return None,
        }
    }
    None
}
