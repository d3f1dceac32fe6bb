//! Key overrides (`--set KEY=VALUE`, sweeps): replace numeric keys of a scene's TOML by
//! dotted path before it is checked.

use super::checks::{parse_error, shorten};
use super::{Scene, SceneError};
use std::path::Path;

/// Scene keys that take integers.
const INTEGER_KEYS: [&str; 2] = ["engine.substeps", "solver.max_steps"];

/// Parse `src` with some numeric keys replaced (see [`Scene::parse_with`]).
pub(super) fn parse_with(
    src: &str,
    path: &Path,
    overrides: &[(String, f64)],
) -> Result<Scene, SceneError> {
    let mut table: toml::Table = toml::from_str(src).map_err(|e| parse_error(src, path, &e))?;
    for (key, value) in overrides {
        set_key(&mut table, key, *value).map_err(|m| SceneError {
            file: path.to_path_buf(),
            line: None,
            key: Some(shorten(key)),
            message: shorten(&m),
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
        e.message = shorten(&format!("{} (with {})", e.message, list.join(", ")));
        e
    })
}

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
