//! Which numeric scene keys a sensitivity or fit may use: the numbers written in the scene
//! text (by the override machinery's key paths), and of those the ones that move the
//! model's numbers (a solver or engine setting does not enter the equations).

use crate::analysis::scene_key::{key_map, KeyMap};
use std::path::Path;

/// A key that is not usable, and why (for messages and sensitivity.json's `skipped`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Skipped {
    pub key: String,
    pub why: String,
}

/// Every numeric key written in scene text `src`, in file order: scalars (`friction.mu`),
/// a pair as one key when its elements are equal (`contact.k`: both contacts) and each
/// element (`contact.k[1]`), entries of arrays of tables by position (`springs[0].k`).
pub fn numeric_keys(src: &str) -> Vec<String> {
    let Ok(doc) = toml::de::DeTable::parse(src) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut found: Vec<(usize, String)> = Vec::new();
    walk(doc.get_ref(), "", &mut found);
    found.sort_by_key(|(at, _)| *at);
    for (_, k) in found {
        if !out.contains(&k) {
            out.push(k);
        }
    }
    out
}

fn number(v: &toml::de::DeValue) -> Option<f64> {
    match v {
        // Written text (`1.0e7`, `2_000`); a number that does not read back as f64 (a hex
        // integer) still counts as numeric, as NaN (never equal to its pair).
        toml::de::DeValue::Float(f) => Some(f.as_str().replace('_', "").parse().unwrap_or(f64::NAN)),
        toml::de::DeValue::Integer(i) => Some(i.as_str().replace('_', "").parse().unwrap_or(f64::NAN)),
        _ => None,
    }
}

fn walk(t: &toml::de::DeTable, prefix: &str, out: &mut Vec<(usize, String)>) {
    use toml::de::DeValue;
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.get_ref().to_string()
        } else {
            format!("{prefix}.{}", k.get_ref())
        };
        let at = v.span().start;
        match v.get_ref() {
            DeValue::Table(inner) => walk(inner, &key, out),
            DeValue::Array(a) => {
                let nums: Vec<Option<f64>> = a.iter().map(|e| number(e.get_ref())).collect();
                if !nums.is_empty() && nums.iter().all(Option::is_some) {
                    if nums.windows(2).all(|w| w[0] == w[1]) {
                        out.push((at, key.clone()));
                    }
                    for (i, e) in a.iter().enumerate() {
                        out.push((e.span().start, format!("{key}[{i}]")));
                    }
                } else {
                    for (i, e) in a.iter().enumerate() {
                        if let DeValue::Table(inner) = e.get_ref() {
                            walk(inner, &format!("{key}[{i}]"), out);
                        }
                    }
                }
            }
            other => {
                if number(other).is_some() {
                    out.push((at, key));
                }
            }
        }
    }
}

/// The value of numeric `key` in scene text `src`: a number, or a pair whose elements are
/// equal (the value both take); `None` if the text holds no such number.
pub fn key_value(src: &str, key: &str) -> Option<f64> {
    if let Some(v) = crate::analysis::bifurcation::scene_value(src, key) {
        return Some(v);
    }
    // A pair of equal numbers read as one key.
    let table: toml::Table = toml::from_str(src).ok()?;
    let mut cur = toml::Value::Table(table);
    for part in key.split('.') {
        if part.contains('[') {
            return None;
        }
        cur = cur.get(part)?.clone();
    }
    let a = cur.as_array()?;
    let v: Vec<f64> = a
        .iter()
        .map(|x| x.as_float().or(x.as_integer().map(|i| i as f64)))
        .collect::<Option<_>>()?;
    (!v.is_empty() && v.windows(2).all(|w| w[0] == w[1])).then(|| v[0])
}

/// The map of `key` (see [`key_map`]) if it is a number of the scene that moves the model,
/// else why not (not written in the scene, a setting outside the equations, or a value the
/// scene's rules reject near its own, e.g. one contact's stiffness alone on a paper pad).
pub fn model_key(src: &str, path: &Path, key: &str) -> Result<KeyMap, String> {
    crate::scene::check_key(key)?;
    let Some(value) = key_value(src, key) else {
        let known = numeric_keys(src);
        return Err(format!(
            "`{key}` is not a number of the scene (numeric keys: {})",
            known.join(", ")
        ));
    };
    if !enters(src, path, key, value) {
        return Err(not_entering(key));
    }
    let map = key_map(src, path, key, value).map_err(|e| {
        format!("`{key}` cannot be varied about its value: {}", crate::output::unstage(&e.to_string()))
    })?;
    if map.entries.is_empty() {
        return Err(not_entering(key));
    }
    Ok(map)
}

fn not_entering(key: &str) -> String {
    format!(
        "`{key}` does not enter the model's equations (a setting of the solver, the engine, \
         the run or the start)"
    )
}

/// Whether a relative change of 1e-3 of `key` moves any of the model's numbers (true also
/// when the changed scene does not build: [`key_map`] then says why).
fn enters(src: &str, path: &Path, key: &str, value: f64) -> bool {
    use crate::mechanics::System;
    let build = |v: f64| crate::Scene::parse_with(src, path, &[(key.to_string(), v)]).map(|s| s.model);
    let moved = if value != 0.0 { value * (1.0 + 1e-3) } else { 1e-3 };
    let (Ok(a), Ok(b)) = (build(value), build(moved)) else {
        return true;
    };
    let (sa, sb) = (System::new(&a), System::new(&b));
    sa.params() != sb.params() || sa.params().iter().any(|&p| sa.param_value(p) != sb.param_value(p))
}
