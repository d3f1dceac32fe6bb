//! The span checker: every message names the file, the line and column, and the key.
//!
//! Numbers are checked where they are read, with their spans; rules about the resolved model
//! live in [`crate::model::validate`] and come back here as a [`ModelError`] to be placed.

use super::schema::{Num, Pair};
use super::SceneError;
use crate::model::validate::fmt_num as num;
use crate::model::ModelError;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;

/// Longest run of non-blank characters a message echoes whole; longer ones are cut.
const MAX_TOKEN: usize = 80;
/// Longest message kept whole.
const MAX_MESSAGE: usize = 600;

/// `s` with long runs of text (a pasted 5 MB string) cut to a prefix and their size.
pub(crate) fn shorten(s: &str) -> String {
    if s.len() <= MAX_TOKEN {
        return s.to_string();
    }
    let cut = |t: &str, keep: usize| -> String {
        let end = t.char_indices().nth(keep).map_or(t.len(), |(i, _)| i);
        format!("{}... ({} bytes)", &t[..end], t.len())
    };
    let mut out = String::new();
    for (i, tok) in s.split(' ').enumerate() {
        if i > 0 {
            out.push(' ');
        }
        if tok.chars().count() > MAX_TOKEN {
            out.push_str(&cut(tok, MAX_TOKEN / 2));
        } else {
            out.push_str(tok);
        }
    }
    if out.len() > MAX_MESSAGE {
        out = cut(&out, MAX_MESSAGE / 2);
    }
    out
}

/// Checks of one number, each producing a message that names the key.
pub(super) struct Checker<'a> {
    pub src: &'a str,
    pub file: &'a Path,
}

impl Checker<'_> {
    /// An error at `span` (an empty span at 0: no position known).
    pub fn err(&self, span: Range<usize>, key: &str, msg: String) -> SceneError {
        SceneError {
            file: self.file.to_path_buf(),
            line: if span.is_empty() && span.start == 0 {
                None
            } else {
                Some(line_col(self.src, span.start))
            },
            key: Some(shorten(key)),
            message: shorten(&msg),
        }
    }
    /// A model rule broken by the value at `span` under `key`.
    pub fn model(&self, e: ModelError, key: &str, span: Range<usize>) -> SceneError {
        self.err(span, key, e.message)
    }
    pub fn finite(&self, v: &Num, key: &str) -> Result<f64, SceneError> {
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
    pub fn positive(&self, v: &Num, key: &str) -> Result<f64, SceneError> {
        let x = self.finite(v, key)?;
        if x <= 0.0 {
            return Err(self.err(v.span(), key, format!("must be positive (got {})", num(x))));
        }
        Ok(x)
    }
    pub fn non_negative(&self, v: &Num, key: &str) -> Result<f64, SceneError> {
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
    pub fn pair_positive(&self, v: &Spanned<Pair>, key: &str) -> Result<[f64; 2], SceneError> {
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
    /// An optional number that defaults to 0 and must be finite and >= 0 (a dashpot `c`).
    pub fn opt_non_negative(&self, v: &Option<Num>, key: &str) -> Result<f64, SceneError> {
        v.as_ref().map_or(Ok(0.0), |v| self.non_negative(v, key))
    }
    /// An optional pair (one number for both, or two): zeros when absent, else each finite
    /// and >= 0 (e.g. the dashpots `support.c`, `contact.c`).
    pub fn pair_non_negative(
        &self,
        v: &Option<Spanned<Pair>>,
        key: &str,
    ) -> Result<[f64; 2], SceneError> {
        let Some(v) = v else {
            return Ok([0.0; 2]);
        };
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
            if *x < 0.0 {
                return Err(self.err(
                    v.span(),
                    &k,
                    format!("must not be negative (got {})", num(*x)),
                ));
            }
        }
        Ok(p)
    }
    /// An optional number: `default` when absent, else finite (and positive if asked).
    pub fn opt(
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

/// 1-based line and column of byte offset `at` in `src`.
pub(super) fn line_col(src: &str, at: usize) -> (usize, usize) {
    let mut at = at.min(src.len());
    while !src.is_char_boundary(at) {
        at -= 1;
    }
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

/// What the line holding byte offset `at` says: the `[section]` it is in (the nearest header
/// above or on it), whether the line is itself a header, and the key of a `key = value` line.
fn key_at(src: &str, at: usize) -> (Option<String>, bool, Option<String>) {
    let (l, _) = line_col(src, at);
    let line = src.lines().nth(l - 1).unwrap_or("");
    let header = line.trim_start().starts_with('[');
    let section = src
        .lines()
        .take(l)
        .collect::<Vec<_>>()
        .into_iter()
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
        .filter(|_| !header)
        .map(|(k, _)| k.trim().to_string())
        .filter(|k| !k.is_empty() && !k.starts_with('#'));
    (section, header, key)
}

/// The best key path for a parse error: section from the position, field from the message
/// ("missing field `mass`" in `[pad]` gives `pad.mass`) or from the `key =` at the position.
/// At a header line `[a.b]`, a field named `b` is the header itself (`unknown field `foo``
/// at `[foo]` is key `foo`, not `foo.foo`), and with no field the header is the key.
pub(super) fn error_key(src: &str, span: Option<Range<usize>>, msg: &str) -> Option<String> {
    let (section, header, at_key) = match span {
        Some(s) => key_at(src, s.start),
        None => (None, false, None),
    };
    let field = match key_in_message(msg).or(at_key) {
        Some(f) => f,
        None if header => return section.filter(|s| !s.is_empty()),
        None => return None,
    };
    Some(match section {
        Some(sec) if header && sec.rsplit('.').next() == Some(field.as_str()) => sec,
        Some(sec) if !sec.is_empty() && !field.starts_with(&format!("{sec}.")) => {
            format!("{sec}.{field}")
        }
        _ => field,
    })
}

/// A TOML parse error as a scene error, with a key and a message that says what it means.
pub(super) fn parse_error(src: &str, path: &Path, e: &toml::de::Error) -> SceneError {
    let mut msg = e.message().trim_end().to_string();
    let key = error_key(src, e.span(), &msg);
    if msg.starts_with("duplicate key") && !msg.contains('`') {
        if let Some(k) = &key {
            msg = format!("duplicate key: `{k}` is defined twice");
        }
    }
    SceneError {
        file: path.to_path_buf(),
        line: e.span().map(|s| line_col(src, s.start)),
        key: key.map(|k| shorten(&k)),
        message: shorten(&msg),
    }
}
