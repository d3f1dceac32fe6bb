//! Output files: the streamed time-series CSV, the JSON summary, and the rule that a failed
//! run leaves nothing behind: each file is written under a unique temporary name and renamed
//! when complete, and a run's files are staged in a locked [`RunDir`] and moved into place
//! together.

pub mod png;
mod run_dir;
mod run_summary;
pub use run_dir::{unstage, OutputError, RunDir, LOCK_FILE, STAGING_PREFIX};
pub use run_summary::SummaryObserver;

use crate::analysis::{ContactStats, StateFractions, Statistics, IN_CONTACT_THRESHOLD};
use crate::model::Model;
use crate::run::{Observer, RunStats};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Temporary files made by this process so far (part of their unique name).
static PENDING: AtomicU64 = AtomicU64::new(0);

/// A file being written under a temporary name; `commit` renames it into place, dropping it
/// uncommitted deletes it.
pub struct Pending {
    tmp: PathBuf,
    dest: PathBuf,
    out: Option<BufWriter<File>>,
}

impl Pending {
    /// Start writing `dest` (as `.<name>.<pid>-<n>.partial` beside it: unique to this write).
    pub fn create(dest: &Path) -> std::io::Result<Pending> {
        let name = dest
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let n = PENDING.fetch_add(1, Ordering::Relaxed);
        let tmp = dest.with_file_name(format!(".{name}.{}-{n}.partial", std::process::id()));
        let f = File::create(&tmp)?;
        Ok(Pending {
            tmp,
            dest: dest.to_path_buf(),
            out: Some(BufWriter::with_capacity(1 << 16, f)),
        })
    }
    /// The writer.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.out.as_mut().expect("writer taken only by commit")
    }
    /// Flush, close and move into place.
    pub fn commit(mut self) -> std::io::Result<()> {
        let w = self.out.take().expect("committed once");
        let f = w.into_inner().map_err(|e| e.into_error())?;
        drop(f);
        std::fs::rename(&self.tmp, &self.dest)
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Write `bytes` to `dest` atomically (temporary file, then rename).
pub fn write_atomic(dest: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut p = Pending::create(dest)?;
    p.writer().write_all(bytes)?;
    p.commit()
}

/// The `--set KEY=VALUE` overrides of a command, in the order given: recorded in its JSON
/// files as `"overrides": {"KEY": VALUE, ...}`, the last field (absent without overrides,
/// so that a file without them keeps its bytes).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides(Vec<(String, f64)>);

impl Overrides {
    pub fn new(keys: Vec<(String, f64)>) -> Overrides {
        Overrides(keys)
    }
    /// The (key, value) pairs, in order.
    pub fn list(&self) -> &[(String, f64)] {
        &self.0
    }
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
    /// The final text of a JSON file from pretty-printed JSON `json` (one object): its
    /// null fields left out ([`without_nulls`]) and the overrides added as its last field.
    /// Unchanged without overrides and nulls, so such files keep their bytes.
    pub fn finish(&self, json: String) -> String {
        let json = without_nulls(json);
        if self.0.is_empty() {
            return json;
        }
        let body = json.trim_end();
        let Some(open) = body.strip_suffix('}') else {
            return json;
        };
        let open = open.trim_end();
        let value = serde_json::to_string_pretty(self)
            .expect("a map of numbers serialises")
            .replace('\n', "\n  ");
        let sep = if open.ends_with('{') { "" } else { "," };
        format!("{open}{sep}\n  \"overrides\": {value}\n}}\n")
    }
}

/// Pretty-printed JSON `json` without its `"key": null` fields: no output file holds null
/// (a value that does not exist, such as the onset of a scene that is never unstable or a
/// relative difference from 0, is left out; the docs say which fields may be absent).
/// Text without nulls comes back unchanged.
pub fn without_nulls(json: String) -> String {
    let is_null = |l: &str| {
        let t = l.trim_end().trim_end_matches(',');
        t.trim_start().starts_with('"') && t.ends_with("\": null")
    };
    if !json.lines().any(is_null) {
        return json;
    }
    let mut out: Vec<String> = Vec::new();
    let mut dropped_last = false;
    for line in json.lines() {
        if is_null(line) {
            dropped_last = !line.trim_end().ends_with(',');
            continue;
        }
        let closes = matches!(line.trim_start().chars().next(), Some('}' | ']'));
        if dropped_last && closes {
            // The dropped field was the last of its object: the one before it loses its comma.
            if let Some(prev) = out.last_mut() {
                if let Some(p) = prev.strip_suffix(',') {
                    *prev = p.to_string();
                }
            }
        }
        dropped_last = false;
        out.push(line.to_string());
    }
    // An object left empty prints as `{\n  }`: write it `{}` as serde_json does.
    let mut text = out.join("\n").replace("{\n", "{\u{1}");
    while let Some(i) = text.find("{\u{1}") {
        let rest = &text[i + 2..];
        let trimmed = rest.trim_start_matches(' ');
        if trimmed.starts_with('}') {
            let cut = rest.len() - trimmed.len();
            text.replace_range(i..i + 2 + cut, "{");
        } else {
            text.replace_range(i..i + 2, "{\n");
        }
    }
    if json.ends_with('\n') {
        text.push('\n');
    }
    text
}

impl Serialize for Overrides {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_map(self.0.iter().map(|(k, v)| (k, finite_json(*v))))
    }
}

/// A number as JSON: overrides that are not finite never reach an output (the scene's
/// checks refuse them), but JSON has no NaN: say it as a string rather than `null`.
fn finite_json(v: f64) -> serde_json::Value {
    serde_json::Number::from_f64(v).map_or_else(
        || serde_json::Value::String(crate::text::exact(v)),
        serde_json::Value::Number,
    )
}

/// Rows per chunk handed from the simulation to the writer thread.
const CHUNK_ROWS: usize = 2048;
/// Chunks in flight at most (bounds the memory a fast run can queue: a few MB).
const CHUNKS_IN_FLIGHT: usize = 4;

/// Streams samples to `timeseries.csv`: `t`, each body's state, each contact's N/P0.
///
/// Formatting and writing run on a thread of their own, fed in bounded chunks, so on a
/// machine with a spare core the output costs the simulation almost nothing, and memory stays
/// bounded whatever the simulated time.
pub struct CsvWriter {
    /// The path named in error messages.
    shown: PathBuf,
    width: usize,
    chunk: Vec<f64>,
    tx: Option<std::sync::mpsc::SyncSender<Vec<f64>>>,
    worker: Option<std::thread::JoinHandle<std::io::Result<Pending>>>,
}

impl CsvWriter {
    /// Start a time series for `model` at `dest`, writing the header row; errors name
    /// `shown` (the file's final path when `dest` is staged).
    pub fn create(dest: &Path, shown: &Path, model: &Model) -> std::io::Result<CsvWriter> {
        let mut file = Pending::create(dest)?;
        let columns = model.columns();
        writeln!(file.writer(), "{}", columns.join(","))?;
        let width = columns.len();
        let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<f64>>(CHUNKS_IN_FLIGHT);
        let worker = std::thread::Builder::new()
            .name("csv-writer".into())
            .spawn(move || {
                let mut fmt = ryu::Buffer::new();
                let mut line = Vec::with_capacity(32 * width);
                for chunk in rx {
                    for row in chunk.chunks_exact(width) {
                        // ryu: the shortest text that reads back to the same f64. Non-finite
                        // values never reach here: a diverging run stops first.
                        line.clear();
                        for (i, &v) in row.iter().enumerate() {
                            if i > 0 {
                                line.push(b',');
                            }
                            line.extend_from_slice(fmt.format(v).as_bytes());
                        }
                        line.push(b'\n');
                        file.writer().write_all(&line)?;
                    }
                }
                Ok(file)
            })?;
        Ok(CsvWriter {
            shown: shown.to_path_buf(),
            width,
            chunk: Vec::with_capacity(CHUNK_ROWS * width),
            tx: Some(tx),
            worker: Some(worker),
        })
    }

    fn send(&mut self) -> Result<(), String> {
        let full = std::mem::replace(&mut self.chunk, Vec::with_capacity(CHUNK_ROWS * self.width));
        let tx = self.tx.as_ref().expect("sender lives until commit");
        if tx.send(full).is_err() {
            // The writer stopped: report its error.
            self.tx = None;
            return Err(match self.worker.take().map(|w| w.join()) {
                Some(Ok(Err(e))) => format!("cannot write {}: {e}", self.shown.display()),
                _ => format!(
                    "cannot write {}: the CSV writer stopped",
                    self.shown.display()
                ),
            });
        }
        Ok(())
    }

    /// Finish and move the file into place.
    pub fn commit(mut self) -> std::io::Result<()> {
        if !self.chunk.is_empty() {
            self.send().map_err(std::io::Error::other)?;
        }
        self.tx = None;
        let file = self
            .worker
            .take()
            .expect("committed once")
            .join()
            .map_err(|_| std::io::Error::other("CSV writer panicked"))??;
        file.commit()
    }
}

impl Drop for CsvWriter {
    fn drop(&mut self) {
        // Uncommitted: stop the writer; dropping its Pending file deletes the partial file.
        self.tx = None;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

impl Observer for CsvWriter {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        self.chunk.push(t);
        self.chunk.extend_from_slice(state);
        self.chunk.extend_from_slice(forces);
        if self.chunk.len() >= CHUNK_ROWS * self.width {
            self.send().map_err(std::io::Error::other)?;
        }
        Ok(())
    }
}

/// The JSON summary of one run (`summary.json`). Every field is deterministic except
/// `wall_s`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub scene: String,
    pub scene_file: String,
    pub backend: String,
    pub t_end: f64,
    pub output_dt: f64,
    pub samples: u64,
    pub wall_s: f64,
    pub steps: u64,
    pub rejected: u64,
    pub rhs_evals: u64,
    /// A contact is "in contact" while N/P0 exceeds this.
    pub in_contact_threshold: f64,
    pub contacts: BTreeMap<String, ContactStats>,
    /// An impact is a re-contact after a separation of at least this long, s.
    pub impact_min_separation_s: f64,
    /// Impacts of each contact (hammering: count, rate, speed, peak force, intervals), by
    /// contact name; see `analysis::impacts`.
    pub impacts: BTreeMap<String, crate::analysis::impacts::ImpactStats>,
    /// The single pad's contact states (a-d), when the model has exactly one pad.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub states: Option<StateFractions>,
    /// Contact states of every pad, by body name.
    pub body_states: BTreeMap<String, StateFractions>,
    /// Spectrum of each contact force (whether it oscillates, and at what dominant
    /// frequency), by contact name; filled by the caller that buffered the forces
    /// (`analysis::spectrum::ForceBuffer`).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub spectrum: BTreeMap<String, crate::analysis::spectrum::SpectrumSummary>,
    /// Where the run leaves the model's range (`analysis::validity`), by time; absent when
    /// there is none. Filled by the caller that watched the run.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<crate::analysis::validity::Warning>,
}

impl Summary {
    /// Summary of a finished run from its statistics and cost counters.
    pub fn new(scene: &crate::Scene, stats: &Statistics, run: &RunStats) -> Summary {
        let body_states = stats.states();
        Summary {
            scene: scene.name.clone(),
            scene_file: scene.path.display().to_string(),
            backend: run.backend.to_string(),
            t_end: scene.t_end,
            output_dt: scene.solver.output_dt,
            samples: stats.samples(),
            wall_s: run.wall_s,
            steps: run.steps,
            rejected: run.rejected,
            rhs_evals: run.rhs_evals,
            in_contact_threshold: IN_CONTACT_THRESHOLD,
            contacts: stats.contacts().into_iter().collect(),
            impact_min_separation_s: crate::analysis::impacts::MIN_SEPARATION,
            impacts: stats.impacts().into_iter().collect(),
            states: (body_states.len() == 1).then(|| *body_states.values().next().unwrap()),
            body_states,
            spectrum: BTreeMap::new(),
            warnings: Vec::new(),
        }
    }

    /// Pretty JSON text, newline-terminated.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("summary serialises");
        s.push('\n');
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn null_fields_are_left_out_and_commas_kept_valid() {
        let v = serde_json::json!({"a": 1, "b": null, "c": {"d": null}, "e": [1, 2], "z": null});
        let text = serde_json::to_string_pretty(&v).unwrap() + "\n";
        let out = without_nulls(text);
        assert_eq!(out, "{\n  \"a\": 1,\n  \"c\": {},\n  \"e\": [\n    1,\n    2\n  ]\n}\n");
        let back: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(back, serde_json::json!({"a": 1, "c": {}, "e": [1, 2]}));
        // Text without nulls is returned as it is.
        let plain = "{\n  \"a\": \"x: null\"\n}\n".to_string();
        assert_eq!(without_nulls(plain.clone()), plain);
    }

    #[test]
    fn overrides_are_the_last_field_in_the_order_given() {
        let o = Overrides::new(vec![("t_end".into(), 0.01), ("friction.mu".into(), 0.3)]);
        let out = o.finish("{\n  \"a\": 1\n}\n".into());
        assert_eq!(
            out,
            "{\n  \"a\": 1,\n  \"overrides\": {\n    \"t_end\": 0.01,\n    \"friction.mu\": 0.3\n  }\n}\n"
        );
        assert_eq!(Overrides::default().finish("{}\n".into()), "{}\n");
    }
}
