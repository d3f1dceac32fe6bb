//! The output directory of one run: an exclusive lock held for the run, the run's files
//! written into a private staging directory, and one final step ([`RunDir::commit`]) that
//! moves all of them into place, so that a run's files appear together or not at all.

use std::fs::{self, File, OpenOptions, TryLockError};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Name of the lock file inside the output directory, present only while a run holds it.
pub const LOCK_FILE: &str = ".squeal.lock";
/// Prefix of the staging directories (`.squeal-staging-PID-N`) inside the output directory.
pub const STAGING_PREFIX: &str = ".squeal-staging-";

/// `message` with every staging directory `DIR/.squeal-staging-PID-N/FILE` named as the
/// file's final place `DIR/FILE`: a failure while a file was staged (a full disk under a
/// plot) names the file the user asked for, not the private directory.
pub fn unstage(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(i) = rest.find(STAGING_PREFIX) {
        let tail = &rest[i + STAGING_PREFIX.len()..];
        let digits = tail
            .find(|c: char| !(c.is_ascii_digit() || c == '-'))
            .unwrap_or(tail.len());
        let id = &tail[..digits];
        let well_formed = id.split('-').count() == 2 && id.split('-').all(|p| !p.is_empty());
        if !well_formed {
            out.push_str(&rest[..i + STAGING_PREFIX.len()]);
            rest = tail;
            continue;
        }
        out.push_str(&rest[..i]);
        rest = &tail[digits..];
        // `DIR/.squeal-staging-1-0/FILE` -> `DIR/FILE`; a bare staging path -> `DIR`.
        if rest.starts_with('/') || rest.starts_with('\\') {
            rest = &rest[1..];
        } else if out.ends_with('/') || out.ends_with('\\') {
            out.pop();
        }
    }
    out.push_str(rest);
    out
}

/// Staging directories made by this process so far (part of their unique name).
static STAGED: AtomicU64 = AtomicU64::new(0);

/// Why an output directory could not be used or its files not be put in place.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// Another run holds the directory's lock.
    #[error("{} is in use by another squeal run (it holds {}); wait for it to finish or choose another --out", dir.display(), lock.display())]
    Busy { dir: PathBuf, lock: PathBuf },
    /// Something other than a file sits where one of the run's files goes.
    #[error("cannot write {}: a directory is in the way", path.display())]
    InTheWay { path: PathBuf },
    /// A file-system error at `path`.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

fn io_at(path: &Path) -> impl Fn(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// An output directory locked for one run.
///
/// Write each file at [`RunDir::file`] (inside the staging directory), then call
/// [`RunDir::commit`]. Dropped without a commit (an error, a panic), it removes the staged
/// files, and the directory itself if this run created it; a signal that kills the process
/// leaves only the staging directory, which the next run into the directory removes.
///
/// # Example
/// ```
/// let root = std::env::temp_dir().join(format!("squeal-doc-{}", std::process::id()));
/// let dir = squeal::output::RunDir::create(&root).unwrap();
/// std::fs::write(dir.file("summary.json"), "{}\n").unwrap();
/// assert!(!root.join("summary.json").exists());
/// dir.commit().unwrap();
/// assert!(root.join("summary.json").exists());
/// # std::fs::remove_dir_all(&root).unwrap();
/// ```
#[derive(Debug)]
pub struct RunDir {
    dir: PathBuf,
    staging: PathBuf,
    lock: Option<File>,
    created: bool,
    committed: bool,
}

impl RunDir {
    /// Create `path` if needed and lock it for this run; fails at once with
    /// [`OutputError::Busy`], touching nothing, when another run holds it.
    pub fn create(path: &Path) -> Result<RunDir, OutputError> {
        let created = fs::symlink_metadata(path).is_err();
        fs::create_dir_all(path).map_err(io_at(path))?;
        let lock = acquire(path)?;
        let dir = RunDir {
            dir: path.to_path_buf(),
            staging: path.join(format!(
                "{STAGING_PREFIX}{}-{}",
                std::process::id(),
                STAGED.fetch_add(1, Ordering::Relaxed)
            )),
            lock: Some(lock),
            created,
            committed: false,
        };
        // We hold the lock, so any staging directory here was left by a run that was killed.
        dir.remove_stale();
        fs::create_dir(&dir.staging).map_err(io_at(&dir.staging))?;
        Ok(dir)
    }

    /// The output directory the files will appear in.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// The staging directory: write the run's files here (or at [`RunDir::file`]).
    pub fn staging(&self) -> &Path {
        &self.staging
    }

    /// Where to write the file `name` now (in the staging directory).
    pub fn file(&self, name: &str) -> PathBuf {
        self.staging.join(name)
    }

    /// Where the file `name` appears after the commit (name it in messages).
    pub fn dest(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// The final path of a path inside the staging directory (others are returned as is).
    pub fn shown(&self, staged: &Path) -> PathBuf {
        match staged.strip_prefix(&self.staging) {
            Ok(rest) => self.dir.join(rest),
            Err(_) => staged.to_path_buf(),
        }
    }

    /// Move every staged file into the output directory, replacing older files of the same
    /// names; on any failure, put back what was there before and move nothing.
    ///
    /// The `.json` files move last, so a reader who sees a run's summary sees its other
    /// files too. A directory in the way of any file fails before anything moves.
    pub fn commit(mut self) -> Result<(), OutputError> {
        // `--png`: PNG copies of the staged SVGs, committed with them (crate::output::png).
        if super::png::enabled() {
            super::png::render_dir(&self.staging).map_err(|(path, e)| OutputError::Io {
                path,
                source: std::io::Error::other(e),
            })?;
        }
        let mut names: Vec<String> = fs::read_dir(&self.staging)
            .map_err(io_at(&self.staging))?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| !n.starts_with('.'))
            .collect();
        names.sort_by(|a, b| (a.ends_with(".json"), a).cmp(&(b.ends_with(".json"), b)));
        for n in &names {
            let dest = self.dir.join(n);
            if fs::symlink_metadata(&dest).is_ok_and(|m| m.is_dir()) {
                return Err(OutputError::InTheWay { path: dest });
            }
        }
        let mut done: Vec<(&str, bool)> = Vec::with_capacity(names.len());
        for n in &names {
            let dest = self.dir.join(n);
            let old = self.staging.join(format!(".old.{n}"));
            let moved = keep_old(&dest, &old).and_then(|had_old| {
                match fs::rename(self.staging.join(n), &dest) {
                    Ok(()) => Ok(had_old),
                    Err(e) => {
                        if had_old {
                            let _ = fs::rename(&old, &dest);
                        }
                        Err(e)
                    }
                }
            });
            match moved {
                Ok(had_old) => done.push((n, had_old)),
                Err(e) => {
                    self.undo(&done);
                    return Err(OutputError::Io {
                        path: dest,
                        source: e,
                    });
                }
            }
        }
        self.committed = true;
        Ok(())
    }

    /// Take back the files moved so far, restoring the older ones.
    fn undo(&self, done: &[(&str, bool)]) {
        for &(n, had_old) in done.iter().rev() {
            let dest = self.dir.join(n);
            if had_old {
                let _ = fs::rename(self.staging.join(format!(".old.{n}")), &dest);
            } else {
                let _ = fs::remove_file(&dest);
            }
        }
    }

    fn remove_stale(&self) {
        let Ok(entries) = fs::read_dir(&self.dir) else {
            return;
        };
        for e in entries.filter_map(|e| e.ok()) {
            let stale = e.file_name().to_string_lossy().starts_with(STAGING_PREFIX)
                && e.file_type().is_ok_and(|t| t.is_dir());
            if stale {
                let _ = fs::remove_dir_all(e.path());
            }
        }
    }
}

impl Drop for RunDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.staging);
        if let Some(lock) = self.lock.take() {
            // Remove the lock file while still holding the lock; a run that opened it
            // meanwhile sees that it is gone once it gets the lock, and tries again.
            let _ = fs::remove_file(self.dir.join(LOCK_FILE));
            drop(lock);
        }
        if self.created && !self.committed {
            let _ = fs::remove_dir(&self.dir);
        }
    }
}

/// Keep the file at `dest`, if any, under `old` (a hard link, so `dest` stays in place
/// until the new file replaces it); true when there was one.
fn keep_old(dest: &Path, old: &Path) -> std::io::Result<bool> {
    match fs::hard_link(dest, old) {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        // No hard links on this file system: move the old file aside instead.
        Err(_) => match fs::rename(dest, old) {
            Ok(()) => Ok(true),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
            Err(e) => Err(e),
        },
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn staging_paths_in_messages_are_named_as_final_paths() {
        assert_eq!(
            super::unstage("plot out/x/.squeal-staging-812-0/map-pp.svg: No space left on device"),
            "plot out/x/map-pp.svg: No space left on device"
        );
        assert_eq!(super::unstage("cannot write out/.squeal-staging-3-12"), "cannot write out");
        assert_eq!(super::unstage("no staging here"), "no staging here");
        assert_eq!(super::unstage("a/.squeal-staging-x/b"), "a/.squeal-staging-x/b");
    }
}

/// Open and lock `dir`'s lock file without waiting.
fn acquire(dir: &Path) -> Result<File, OutputError> {
    let path = dir.join(LOCK_FILE);
    let busy = || OutputError::Busy {
        dir: dir.to_path_buf(),
        lock: path.clone(),
    };
    // A few tries: the previous holder may remove the file between our open and our lock.
    for _ in 0..8 {
        let f = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io_at(&path))?;
        match f.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => return Err(busy()),
            Err(TryLockError::Error(e)) => return Err(io_at(&path)(e)),
        }
        if names_file(&path, &f) {
            return Ok(f);
        }
    }
    Err(busy())
}

/// Whether `path` still names the open file `f`.
#[cfg(unix)]
fn names_file(path: &Path, f: &File) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (fs::metadata(path), f.metadata()) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn names_file(path: &Path, _f: &File) -> bool {
    path.exists()
}
