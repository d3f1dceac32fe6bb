//! Key overrides (`--set KEY=VALUE`, `--param`, sweeps): numeric keys of a scene replaced by
//! key path, written into the scene's own text. The file's own rules then accept or reject
//! the result (one decision for a file and an override), and every line the overrides do
//! not touch keeps its number in messages.
//!
//! A key is a dotted path of names, each with optional indices: `support.a1_deg`,
//! `contact.k[1]` (one of a pair; a single `k = 1e7` becomes `[1e7, v]`), `springs[0].k`
//! (an entry of `[[springs]]`, `[[bodies]]`, `[[contacts]]` by position) or `springs.k1.c`
//! (by its `name`). An absent key is added to its table, which is added if absent too.

use super::checks::{line_col, parse_error, shorten};
use super::{Scene, SceneError};
use std::ops::Range;
use std::path::Path;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// Scene keys that take whole numbers (written as TOML integers).
const INTEGER_KEYS: [&str; 2] = ["engine.substeps", "solver.max_steps"];
/// Pairs that may be absent (their default is 0 for both elements), so `contact.c[1] = 5`
/// on a scene without `c` means `c = [0, 5]`.
const ZERO_DEFAULT_PAIRS: [&str; 2] = ["support.c", "contact.c"];

/// One step of a key path.
#[derive(Clone, Debug, PartialEq)]
enum Step {
    Name(String),
    Index(usize),
}

/// The steps of key `key`, or why it is not a key (the message quotes the key).
fn parse_key(key: &str) -> Result<Vec<Step>, String> {
    let bad = |why: String| Err(format!("`{key}` is not a scene key: {why}"));
    if key.is_empty() {
        return bad("an empty key".into());
    }
    let mut steps = Vec::new();
    let b = key.as_bytes();
    let mut i = 0;
    loop {
        let start = i;
        while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_' || b[i] == b'-') {
            i += 1;
        }
        if i == start {
            return bad(match key[i..].chars().next() {
                None if steps.is_empty() => "an empty key".into(),
                None => "it ends with `.`".into(),
                Some('.') => "an empty name between dots".into(),
                Some(c) => format!("unexpected `{c}` (a name is letters, digits, `_` and `-`)"),
            });
        }
        steps.push(Step::Name(key[start..i].to_string()));
        while i < b.len() && b[i] == b'[' {
            let Some(len) = key[i + 1..].find(']') else {
                return bad("an unclosed `[`".into());
            };
            let text = &key[i + 1..i + 1 + len];
            match text.parse::<usize>() {
                Ok(n) if text.bytes().all(|c| c.is_ascii_digit()) => steps.push(Step::Index(n)),
                _ => {
                    return bad(format!(
                        "the index `{text}` is not a whole number from 0"
                    ))
                }
            }
            i += len + 2;
        }
        match b.get(i) {
            None => return Ok(steps),
            Some(b'.') => i += 1,
            Some(_) => {
                let c = key[i..].chars().next().unwrap_or('?');
                return bad(format!("unexpected `{c}` after `{}`", &key[..i]));
            }
        }
    }
}

/// Check that `key` is a key path (not that the scene has it): for arguments, at once.
pub fn check_key(key: &str) -> Result<(), String> {
    parse_key(key).map(|_| ())
}

/// `v` as TOML: the shortest text that reads back as `v` (an integer for whole-number keys).
fn toml_number(v: f64, integer: bool) -> String {
    if integer {
        format!("{v:.0}")
    } else if v.is_nan() {
        "nan".into()
    } else {
        // The shortest round-trip form, kept a float (`3.0`, not the integer `3`).
        let t = crate::text::exact(v);
        if t.bytes().all(|b| b.is_ascii_digit() || b == b'-') {
            t + ".0"
        } else {
            t
        }
    }
}

/// One change of the text: `len` bytes at `at` replaced by `text`.
#[derive(Clone, Debug)]
struct Edit {
    at: usize,
    len: usize,
    text: String,
}

/// The scene text with the overrides written in, and the edits that made it (in order).
struct Applied {
    text: String,
    edits: Vec<Edit>,
}

impl Applied {
    /// The byte offset in the original text of offset `at` of the edited text; `None` inside
    /// text an override wrote.
    fn original(&self, mut at: usize) -> Option<usize> {
        for e in self.edits.iter().rev() {
            if at >= e.at + e.text.len() {
                at = at - e.text.len() + e.len;
            } else if at >= e.at {
                return None;
            }
        }
        Some(at)
    }
}

/// What to do for one override in the current text.
fn edit_for(text: &str, key: &str, value: f64) -> Result<Edit, String> {
    let steps = parse_key(key)?;
    let doc = DeTable::parse(text).map_err(|e| e.message().to_string())?;
    let root = Spanned::new(0..0, DeValue::Table(doc.into_inner()));
    let integer = INTEGER_KEYS.contains(&key);
    if integer && !(value.is_finite() && value.fract() == 0.0) {
        return Err(format!(
            "takes a whole number (got {})",
            crate::text::exact(value)
        ));
    }
    let number = toml_number(value, integer);
    // The nearest table an absent key can be written into, and the path from it.
    let mut host: (&Spanned<DeValue>, usize) = (&root, 0);
    let mut cur = &root;
    let mut shown = String::new();
    let mut i = 0;
    while i < steps.len() {
        let step = &steps[i];
        let last = i + 1 == steps.len();
        match (step, cur.get_ref()) {
            (Step::Name(n), DeValue::Table(t)) => {
                if is_host(text, cur) {
                    host = (cur, i);
                }
                match t.get(n.as_str()) {
                    Some(v) => cur = v,
                    None => return insert(text, key, &steps, host, i, &number),
                }
            }
            (Step::Name(n), DeValue::Array(a)) => {
                let names: Vec<&str> = a
                    .iter()
                    .filter_map(|e| e.get_ref().get("name").and_then(|v| v.get_ref().as_str()))
                    .collect();
                // A name may hold dots (`inner.k1`): the longest run of steps that is one.
                let hit = (i..steps.len()).rev().find_map(|end| {
                    let run: Option<Vec<&str>> = steps[i..=end]
                        .iter()
                        .map(|s| match s {
                            Step::Name(n) => Some(n.as_str()),
                            Step::Index(_) => None,
                        })
                        .collect();
                    let joined = run?.join(".");
                    let e = a.iter().find(|e| {
                        e.get_ref().get("name").and_then(|v| v.get_ref().as_str())
                            == Some(joined.as_str())
                    })?;
                    Some((e, end, joined))
                });
                match hit {
                    Some((e, end, joined)) => {
                        cur = e;
                        if !shown.is_empty() {
                            shown.push('.');
                        }
                        shown.push_str(&joined);
                        i = end + 1;
                        continue;
                    }
                    None => {
                        return Err(format!(
                            "no entry named `{n}` in `{shown}` (names: {})",
                            if names.is_empty() {
                                "none".to_string()
                            } else {
                                names.join(", ")
                            }
                        ))
                    }
                }
            }
            (Step::Index(j), DeValue::Array(a)) => match a.get(*j) {
                Some(e) => cur = e,
                None => {
                    return Err(format!(
                        "index {j} out of range: `{shown}` has {} entr{}",
                        a.len(),
                        if a.len() == 1 { "y" } else { "ies" }
                    ))
                }
            },
            (Step::Index(j), DeValue::Integer(_) | DeValue::Float(_)) if last => {
                // One number for a pair: written out as the pair, the other entry unchanged.
                if *j > 1 {
                    return Err(format!(
                        "index {j} out of range: `{shown}` is one number for a pair [0, 1]"
                    ));
                }
                let span = cur.span();
                let old = &text[span.clone()];
                let pair = if *j == 0 {
                    format!("[{number}, {old}]")
                } else {
                    format!("[{old}, {number}]")
                };
                return Ok(replace(span, pair));
            }
            (_, v) => {
                return Err(format!("`{shown}` is {}, not a table or a list", a_type(v)));
            }
        }
        match step {
            Step::Name(n) if shown.is_empty() => shown.push_str(n),
            Step::Name(n) => {
                shown.push('.');
                shown.push_str(n);
            }
            Step::Index(j) => shown.push_str(&format!("[{j}]")),
        }
        i += 1;
    }
    match cur.get_ref() {
        DeValue::Integer(_) | DeValue::Float(_) => Ok(replace(cur.span(), number)),
        DeValue::Array(a) if a.iter().all(|e| is_number(e.get_ref())) => {
            Ok(replace(cur.span(), number))
        }
        v => Err(format!("`{key}` is {}, not a number", a_type(v))),
    }
}

fn replace(span: Range<usize>, text: String) -> Edit {
    Edit {
        at: span.start,
        len: span.len(),
        text,
    }
}

fn is_number(v: &DeValue) -> bool {
    matches!(v, DeValue::Integer(_) | DeValue::Float(_))
}

fn a_type(v: &DeValue) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) | DeValue::Float(_) => "a number",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a date",
        DeValue::Array(_) => "a list",
        DeValue::Table(_) => "a table",
    }
}

/// Whether a key can be written into table `t` itself: the document, a `[header]` table
/// (or `[[array]]` entry) or an inline `{ }` table; not a table made by dotted keys.
fn is_host(text: &str, t: &Spanned<DeValue>) -> bool {
    let span = t.span();
    span == (0..0) || matches!(text.as_bytes().get(span.start), Some(b'[' | b'{'))
}

/// An edit that adds the absent key `steps[at..]` (a dotted path below the table reached
/// by `steps[..at]`) to table `host.0`, reached by `steps[..host.1]`.
fn insert(
    text: &str,
    key: &str,
    steps: &[Step],
    host: (&Spanned<DeValue>, usize),
    at: usize,
    number: &str,
) -> Result<Edit, String> {
    let mut names = Vec::new();
    for (i, s) in steps[host.1..].iter().enumerate() {
        match s {
            Step::Name(n) => names.push(n.as_str()),
            Step::Index(j) if i + host.1 + 1 == steps.len() && i + host.1 > at => {
                let pair_key: String = key[..key.rfind('[').unwrap_or(key.len())].to_string();
                if !ZERO_DEFAULT_PAIRS.contains(&pair_key.as_str()) || *j > 1 {
                    return Err(format!(
                        "the scene has no `{pair_key}` to index (give `{pair_key}` itself)"
                    ));
                }
                // An absent dashpot pair is zero for both elements.
                let pair = if *j == 0 {
                    format!("[{number}, 0.0]")
                } else {
                    format!("[0.0, {number}]")
                };
                return Ok(write_into(text, host.0, &names.join("."), &pair));
            }
            Step::Index(_) => {
                let path: String = key[..key.rfind('[').unwrap_or(key.len())].to_string();
                return Err(format!("the scene has no `{path}` to index"));
            }
        }
    }
    Ok(write_into(text, host.0, &names.join("."), number))
}

/// The edit that writes `path = value` into table `t`.
fn write_into(text: &str, t: &Spanned<DeValue>, path: &str, value: &str) -> Edit {
    let span = t.span();
    if span == (0..0) {
        // The document: a first line, before any table header.
        return Edit {
            at: 0,
            len: 0,
            text: format!("{path} = {value}\n"),
        };
    }
    if text.as_bytes()[span.start] == b'{' {
        let close = span.end - 1;
        let empty = text[span.start + 1..close].trim().is_empty();
        return Edit {
            at: close,
            len: 0,
            text: if empty {
                format!(" {path} = {value} ")
            } else {
                format!(", {path} = {value} ")
            },
        };
    }
    // A header: the line after it.
    let at = text[span.end..]
        .find('\n')
        .map_or(text.len(), |n| span.end + n + 1);
    let nl = if at == text.len() && !text.ends_with('\n') {
        "\n"
    } else {
        ""
    };
    Edit {
        at,
        len: 0,
        text: format!("{nl}{path} = {value}\n"),
    }
}

/// Write every override into `src`, in order.
fn apply(src: &str, overrides: &[(String, f64)]) -> Result<Applied, (String, String)> {
    let mut text = src.to_string();
    let mut edits = Vec::new();
    for (key, value) in overrides {
        let e = edit_for(&text, key, *value).map_err(|m| (key.clone(), m))?;
        text.replace_range(e.at..e.at + e.len, &e.text);
        edits.push(e);
    }
    Ok(Applied { text, edits })
}

/// The scene text `src` with the overrides written in: the scene another command would
/// read (see [`Scene::parse_with`]); fails naming the key.
pub(super) fn apply_text(
    src: &str,
    path: &Path,
    overrides: &[(String, f64)],
) -> Result<String, SceneError> {
    apply(src, overrides)
        .map(|a| a.text)
        .map_err(|(key, m)| key_error(path, &key, &m))
}

fn key_error(path: &Path, key: &str, m: &str) -> SceneError {
    SceneError {
        file: path.to_path_buf(),
        line: None,
        key: Some(shorten(key)),
        message: shorten(m),
    }
}

/// Parse `src` with some numeric keys replaced (see [`Scene::parse_with`]).
pub(super) fn parse_with(
    src: &str,
    path: &Path,
    overrides: &[(String, f64)],
) -> Result<Scene, SceneError> {
    // The scene's own syntax errors first, with their lines.
    if let Err(e) = DeTable::parse(src) {
        return Err(parse_error(src, path, &e));
    }
    let a = apply(src, overrides).map_err(|(key, m)| key_error(path, &key, &m))?;
    Scene::parse(&a.text, path).map_err(|mut e| {
        // Lines of the edited text, mapped back to the file; none for an override's own text.
        e.line = e
            .line
            .and_then(|(l, c)| offset_of(&a.text, l, c))
            .and_then(|at| a.original(at))
            .map(|at| line_col(src, at));
        if e.line.is_none() {
            let list: Vec<String> = overrides
                .iter()
                .map(|(k, v)| format!("{k} = {}", crate::text::exact(*v)))
                .collect();
            e.message = shorten(&format!("{} (with {})", e.message, list.join(", ")));
        }
        e
    })
}

/// The byte offset of 1-based line `l`, column `c` (in bytes) of `text`.
fn offset_of(text: &str, l: usize, c: usize) -> Option<usize> {
    let start: usize = text.split_inclusive('\n').take(l - 1).map(str::len).sum();
    Some(start + c - 1).filter(|&at| at <= text.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(src: &str, ov: &[(&str, f64)]) -> Result<String, String> {
        let ov: Vec<(String, f64)> = ov.iter().map(|(k, v)| (k.to_string(), *v)).collect();
        apply(src, &ov).map(|a| a.text).map_err(|(_, m)| m)
    }

    #[test]
    fn keys_parse_into_names_and_indices() {
        assert_eq!(
            parse_key("springs[0].k").unwrap(),
            vec![
                Step::Name("springs".into()),
                Step::Index(0),
                Step::Name("k".into())
            ]
        );
        for (bad, why) in [
            ("contact.k[1.5]", "the index `1.5` is not a whole number from 0"),
            ("contact.k[-1]", "the index `-1` is not a whole number from 0"),
            ("contact.k[1", "an unclosed `[`"),
            ("a..b", "an empty name between dots"),
            ("a.", "it ends with `.`"),
            ("", "an empty key"),
            ("a b", "unexpected ` ` after `a`"),
            ("springs[0]x", "unexpected `x` after `springs[0]`"),
        ] {
            let m = parse_key(bad).unwrap_err();
            assert_eq!(m, format!("`{bad}` is not a scene key: {why}"), "{bad}");
        }
    }

    #[test]
    fn values_are_written_in_place_and_other_lines_are_kept() {
        let src = "t_end = 1\n[contact]\nk = 1e7 # both\nfree_length = [1, 2]\n";
        assert_eq!(
            text(src, &[("contact.k", 2.5e7)]).unwrap(),
            "t_end = 1\n[contact]\nk = 2.5e7 # both\nfree_length = [1, 2]\n"
        );
        assert_eq!(
            text(src, &[("contact.k[1]", 3.0)]).unwrap(),
            "t_end = 1\n[contact]\nk = [1e7, 3.0] # both\nfree_length = [1, 2]\n"
        );
        assert_eq!(
            text(src, &[("contact.free_length[0]", 0.5)]).unwrap(),
            "t_end = 1\n[contact]\nk = 1e7 # both\nfree_length = [0.5, 2]\n"
        );
        // Absent: into its table, a zero-default pair as a pair, a new table by dotted key.
        assert_eq!(
            text(src, &[("contact.c[1]", 5.0), ("damping.alpha", 2.0)]).unwrap(),
            "damping.alpha = 2.0\nt_end = 1\n[contact]\nc = [0.0, 5.0]\nk = 1e7 # both\nfree_length = [1, 2]\n"
        );
        assert!(text(src, &[("contact.k[2]", 1.0)])
            .unwrap_err()
            .contains("index 2 out of range"));
        assert!(text(src, &[("contact.sigma[0]", 1.0)])
            .unwrap_err()
            .contains("no `contact.sigma` to index"));
    }

    #[test]
    fn entries_of_lists_are_set_by_position_or_name() {
        let src = "[[springs]]\nname = \"k1\"\nk = 1\n[[springs]]\nname = \"k2\"\nk = 2\n";
        assert_eq!(
            text(src, &[("springs[1].k", 9.0)]).unwrap(),
            src.replace("k = 2", "k = 9.0")
        );
        assert_eq!(
            text(src, &[("springs.k1.c", 4.0)]).unwrap(),
            src.replace("name = \"k1\"\n", "name = \"k1\"\n").replacen(
                "[[springs]]\n",
                "[[springs]]\nc = 4.0\n",
                1
            )
        );
        let dotted = src.replace("\"k1\"", "\"inner.k1\"");
        assert_eq!(
            text(&dotted, &[("springs.inner.k1.k", 7.0)]).unwrap(),
            dotted.replace("k = 1\n", "k = 7.0\n")
        );
        let m = text(src, &[("springs.k3.k", 1.0)]).unwrap_err();
        assert_eq!(m, "no entry named `k3` in `springs` (names: k1, k2)");
        let m = text(src, &[("springs[2].k", 1.0)]).unwrap_err();
        assert_eq!(m, "index 2 out of range: `springs` has 2 entries");
        let inline = "springs = [{ name = \"a\", k = 1 }]\n";
        assert_eq!(
            text(inline, &[("springs[0].c", 3.0)]).unwrap(),
            "springs = [{ name = \"a\", k = 1 , c = 3.0 }]\n"
        );
    }

    #[test]
    fn numbers_are_written_in_their_shortest_exact_form() {
        assert_eq!(toml_number(0.1 + 0.2, false), "0.30000000000000004");
        assert_eq!(toml_number(1e308, false), "1e308");
        assert_eq!(toml_number(9e15, true), "9000000000000000");
        assert_eq!(toml_number(f64::NAN, false), "nan");
        assert_eq!(toml_number(f64::NEG_INFINITY, false), "-inf");
        let m = text("[solver]\n", &[("solver.max_steps", 1.5)]).unwrap_err();
        assert_eq!(m, "takes a whole number (got 1.5)");
    }

    #[test]
    fn positions_map_back_to_the_original_text() {
        let src = "a = 1\n[contact]\nk = 1\n";
        let ov = vec![("contact.c".to_string(), 2.0), ("b".to_string(), 3.0)];
        let a = apply(src, &ov).unwrap();
        assert_eq!(a.text, "b = 3.0\na = 1\n[contact]\nc = 2.0\nk = 1\n");
        let k = a.text.rfind("k = 1").unwrap();
        assert_eq!(a.original(k), Some(src.rfind("k = 1").unwrap()));
        assert_eq!(a.original(a.text.find("c = 2.0").unwrap()), None);
        assert_eq!(a.original(0), None);
    }
}
