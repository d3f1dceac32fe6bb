//! Shards of a sweep grid: `K/N` from the command line or from a Slurm array task's
//! environment, the `shard-K-of-N` directory an array task writes, and writing that
//! directory so a re-run task replaces it whole.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// A slice `k` of `n` (1-based) of the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

/// The Slurm variables [`Shard::from_env`] reads, in the order they are consulted.
pub const SLURM_VARS: [&str; 5] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_STEP",
];

impl Shard {
    pub const ALL: Shard = Shard { k: 1, n: 1 };

    /// Parse `K/N`, 1 <= K <= N.
    pub fn parse(s: &str) -> Result<Shard, String> {
        let (a, b) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: expected K/N"))?;
        let k: usize = a.trim().parse().map_err(|_| format!("`{s}`: bad K"))?;
        let n: usize = b.trim().parse().map_err(|_| format!("`{s}`: bad N"))?;
        if n == 0 || k == 0 || k > n {
            return Err(format!("`{s}`: need 1 <= K <= N"));
        }
        Ok(Shard { k, n })
    }

    /// The grid indices of this shard, increasing.
    pub fn indices(&self, total: usize) -> Vec<usize> {
        (self.k - 1..total).step_by(self.n).collect()
    }

    /// The directory name an array task writes under the sweep's `--out`: `shard-K-of-N`.
    pub fn dir_name(&self) -> String {
        format!("shard-{}-of-{}", self.k, self.n)
    }

    /// The shard of this process's Slurm array task, `None` outside an array job (no
    /// `SLURM_ARRAY_TASK_ID`). See [`Shard::from_vars`] for the rules.
    pub fn from_env() -> Result<Option<Shard>, String> {
        Shard::from_vars(|name| std::env::var(name).ok())
    }

    /// The shard of the array task described by `var` (a lookup of the Slurm variables):
    /// `N = SLURM_ARRAY_TASK_COUNT`, or `(MAX - MIN) / STEP + 1` when COUNT is unset, and
    /// `K = (ID - MIN) / STEP + 1`, with `MIN` 1 and `STEP` 1 when unset. So `--array=1-4`,
    /// `--array=0-3` and `--array=10-40:10` all give shards 1/4 .. 4/4. An array whose IDs
    /// are not evenly spaced (`--array=1,2,7`: COUNT disagrees with MIN, MAX and STEP) is
    /// refused, as are values that are not whole numbers.
    pub fn from_vars(var: impl Fn(&str) -> Option<String>) -> Result<Option<Shard>, String> {
        let get = |name: &str| -> Result<Option<u64>, String> {
            match var(name) {
                None => Ok(None),
                Some(v) => v.trim().parse::<u64>().map(Some).map_err(|_| {
                    if v.trim().parse::<i64>().is_ok() {
                        format!("{name}=`{v}` is negative (a Slurm array task's variable is a whole number from 0)")
                    } else {
                        format!("{name}=`{v}` is not a whole number (a Slurm array task's variable)")
                    }
                }),
            }
        };
        let Some(id) = get("SLURM_ARRAY_TASK_ID")? else {
            return Ok(None);
        };
        let count = get("SLURM_ARRAY_TASK_COUNT")?;
        let min = get("SLURM_ARRAY_TASK_MIN")?;
        let max = get("SLURM_ARRAY_TASK_MAX")?;
        let step = get("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
        if step == 0 {
            return Err("SLURM_ARRAY_TASK_STEP=0: the step must be at least 1".into());
        }
        let lo = min.unwrap_or(1);
        if id < lo {
            return Err(format!(
                "SLURM_ARRAY_TASK_ID={id} is below SLURM_ARRAY_TASK_MIN={lo}{}",
                if min.is_none() { " (its default)" } else { "" }
            ));
        }
        if (id - lo) % step != 0 {
            return Err(format!(
                "SLURM_ARRAY_TASK_ID={id} is not MIN={lo} plus a multiple of STEP={step}"
            ));
        }
        let span = match max {
            Some(hi) if hi < lo => {
                return Err(format!(
                    "SLURM_ARRAY_TASK_MAX={hi} is below SLURM_ARRAY_TASK_MIN={lo}"
                ))
            }
            Some(hi) if id > hi => {
                return Err(format!(
                    "SLURM_ARRAY_TASK_ID={id} is above SLURM_ARRAY_TASK_MAX={hi}"
                ))
            }
            Some(hi) => Some((hi - lo) / step + 1),
            None => None,
        };
        let n = match (count, span) {
            (Some(0), _) => return Err("SLURM_ARRAY_TASK_COUNT=0: an array has tasks".into()),
            (Some(c), Some(s)) if c != s => {
                return Err(format!(
                    "SLURM_ARRAY_TASK_COUNT={c}, but MIN={lo}, MAX={} and STEP={step} span {s} \
                     IDs: the array's task IDs are not evenly spaced (use --array=A-B[:S], or \
                     give --shard K/N)",
                    max.unwrap_or_default()
                ))
            }
            (Some(c), _) => c,
            (None, Some(s)) => s,
            (None, None) => {
                return Err(
                    "SLURM_ARRAY_TASK_ID is set but neither SLURM_ARRAY_TASK_COUNT nor \
                            SLURM_ARRAY_TASK_MAX is: the shard count is unknown (give --shard K/N)"
                        .into(),
                )
            }
        };
        let k = (id - lo) / step + 1;
        if k > n {
            return Err(format!(
                "SLURM_ARRAY_TASK_ID={id} is task {k} of an array of {n} (MIN={lo}, STEP={step})"
            ));
        }
        let (k, n) = (
            usize::try_from(k).map_err(|_| format!("task {k} is too large"))?,
            usize::try_from(n).map_err(|_| format!("{n} tasks is too many"))?,
        );
        Ok(Some(Shard { k, n }))
    }
}

/// Replace directory `dir` by one holding `files` (name, bytes) as one unit: the files are
/// written into a fresh sibling directory, which then takes `dir`'s place. A reader (`merge`)
/// sees the old directory, none, or the new one, never files of two runs mixed: what a
/// re-run or requeued array task needs. Only for directories squeal owns (`shard-K-of-N`):
/// anything else in the old `dir` is removed.
pub fn replace_dir(dir: &Path, files: &[(&str, &[u8])]) -> std::io::Result<()> {
    use std::io::{Error, ErrorKind};
    let name = dir
        .file_name()
        .ok_or_else(|| Error::new(ErrorKind::InvalidInput, "directory has no name"))?
        .to_string_lossy()
        .into_owned();
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    // The sweep's --out, removed again when this task made it and fails (a full disk).
    let made_parent = !parent.exists();
    std::fs::create_dir_all(&parent)?;
    let undo_parent = || {
        if made_parent {
            let _ = std::fs::remove_dir(&parent);
        }
    };
    // Unique per process and moment: tasks on different nodes may share a pid.
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let tag = format!("{}-{nanos}", std::process::id());
    let tmp = parent.join(format!(".{name}.new-{tag}"));
    if let Err(e) = std::fs::create_dir(&tmp) {
        undo_parent();
        return Err(e);
    }
    let filled = (|| {
        for (f, bytes) in files {
            let mut w = std::fs::File::create(tmp.join(f))?;
            std::io::Write::write_all(&mut w, bytes)?;
            w.sync_all()?;
        }
        Ok::<_, Error>(())
    })();
    if let Err(e) = filled {
        let _ = std::fs::remove_dir_all(&tmp);
        undo_parent();
        return Err(e);
    }
    // A few tries: a concurrent writer of the same shard may slip in between the renames.
    let mut olds = Vec::new();
    let mut result = Err(Error::other("could not move the new directory into place"));
    for i in 0..5 {
        if dir.exists() {
            let old = parent.join(format!(".{name}.old-{tag}-{i}"));
            match std::fs::rename(dir, &old) {
                Ok(()) => olds.push(old),
                Err(e) if e.kind() == ErrorKind::NotFound => {}
                Err(e) => {
                    result = Err(e);
                    continue;
                }
            }
        }
        result = std::fs::rename(&tmp, dir);
        if result.is_ok() {
            break;
        }
    }
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
        // Put the last old directory back rather than leave no shard at all.
        if let (false, Some(old)) = (dir.exists(), olds.pop()) {
            let _ = std::fs::rename(old, dir);
        }
    }
    for old in olds {
        let _ = std::fs::remove_dir_all(old);
    }
    if result.is_err() {
        undo_parent();
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(vars: &[(&str, &str)]) -> Result<Option<Shard>, String> {
        let vars: Vec<(String, String)> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        Shard::from_vars(|name| vars.iter().find(|(k, _)| k == name).map(|(_, v)| v.clone()))
    }

    fn shard(k: usize, n: usize) -> Result<Option<Shard>, String> {
        Ok(Some(Shard { k, n }))
    }

    #[test]
    fn no_array_task_is_no_shard() {
        assert_eq!(env(&[]), Ok(None));
        // Count without an ID (e.g. the merge job of an array): still not a task.
        assert_eq!(env(&[("SLURM_ARRAY_TASK_COUNT", "4")]), Ok(None));
    }

    #[test]
    fn one_based_array_from_count_or_min_max() {
        let all = |id: &str| {
            [
                ("SLURM_ARRAY_TASK_ID", id.to_string()),
                ("SLURM_ARRAY_TASK_COUNT", "4".into()),
                ("SLURM_ARRAY_TASK_MIN", "1".into()),
                ("SLURM_ARRAY_TASK_MAX", "4".into()),
                ("SLURM_ARRAY_TASK_STEP", "1".into()),
            ]
        };
        for k in 1..=4 {
            let v = all(&k.to_string());
            let v: Vec<(&str, &str)> = v.iter().map(|(a, b)| (*a, b.as_str())).collect();
            assert_eq!(env(&v), shard(k, 4));
        }
        let id_count = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(env(&id_count), shard(3, 4));
        let id_min_max = [
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "5"),
        ];
        assert_eq!(env(&id_min_max), shard(2, 5));
    }

    #[test]
    fn zero_based_and_stepped_arrays() {
        let zero = |id| {
            [
                ("SLURM_ARRAY_TASK_ID", id),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_MAX", "3"),
            ]
        };
        assert_eq!(env(&zero("0")), shard(1, 4));
        assert_eq!(env(&zero("3")), shard(4, 4));
        let stepped = [
            ("SLURM_ARRAY_TASK_ID", "30"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "10"),
            ("SLURM_ARRAY_TASK_MAX", "40"),
            ("SLURM_ARRAY_TASK_STEP", "10"),
        ];
        assert_eq!(env(&stepped), shard(3, 4));
        // Surrounding blanks are tolerated.
        let blanks = [
            ("SLURM_ARRAY_TASK_ID", " 2 "),
            ("SLURM_ARRAY_TASK_COUNT", "2\n"),
        ];
        assert_eq!(env(&blanks), shard(2, 2));
    }

    fn err(vars: &[(&str, &str)]) -> String {
        env(vars).expect_err("refused")
    }

    #[test]
    fn bad_values_are_refused_naming_the_variable() {
        let e = err(&[
            ("SLURM_ARRAY_TASK_ID", "two"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert!(e.contains("SLURM_ARRAY_TASK_ID=`two`"), "{e}");
        let e = err(&[
            ("SLURM_ARRAY_TASK_ID", "-1"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert!(e.contains("SLURM_ARRAY_TASK_ID=`-1` is negative"), "{e}");
        let e = err(&[
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_STEP", "-2"),
        ]);
        assert!(e.contains("SLURM_ARRAY_TASK_STEP=`-2` is negative"), "{e}");
        let e = err(&[("SLURM_ARRAY_TASK_ID", "1"), ("SLURM_ARRAY_TASK_COUNT", "")]);
        assert!(e.contains("SLURM_ARRAY_TASK_COUNT=``"), "{e}");
        let e = err(&[
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "0"),
        ]);
        assert!(e.contains("COUNT=0"), "{e}");
        let e = err(&[
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
            ("SLURM_ARRAY_TASK_STEP", "0"),
        ]);
        assert!(e.contains("STEP=0"), "{e}");
    }

    #[test]
    fn ids_outside_the_array_are_refused() {
        // 0-based ID without MIN: MIN defaults to 1.
        let e = err(&[
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert!(
            e.contains("below SLURM_ARRAY_TASK_MIN=1 (its default)"),
            "{e}"
        );
        let e = err(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert!(e.contains("task 5 of an array of 4"), "{e}");
        let e = err(&[
            ("SLURM_ARRAY_TASK_ID", "9"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "4"),
        ]);
        assert!(e.contains("above SLURM_ARRAY_TASK_MAX=4"), "{e}");
        let e = err(&[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "5"),
            ("SLURM_ARRAY_TASK_MAX", "2"),
        ]);
        assert!(e.contains("below SLURM_ARRAY_TASK_MIN=5"), "{e}");
        let e = err(&[
            ("SLURM_ARRAY_TASK_ID", "15"),
            ("SLURM_ARRAY_TASK_MIN", "10"),
            ("SLURM_ARRAY_TASK_MAX", "40"),
            ("SLURM_ARRAY_TASK_STEP", "10"),
        ]);
        assert!(e.contains("multiple of STEP=10"), "{e}");
    }

    #[test]
    fn uneven_or_unknown_arrays_are_refused() {
        // --array=1,2,7: three tasks between 1 and 7.
        let e = err(&[
            ("SLURM_ARRAY_TASK_ID", "7"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "7"),
        ]);
        assert!(e.contains("not evenly spaced"), "{e}");
        let e = err(&[("SLURM_ARRAY_TASK_ID", "1")]);
        assert!(e.contains("shard count is unknown"), "{e}");
    }

    #[test]
    fn dir_name_and_indices() {
        let s = Shard { k: 2, n: 4 };
        assert_eq!(s.dir_name(), "shard-2-of-4");
        assert_eq!(s.indices(10), vec![1, 5, 9]);
        assert_eq!(Shard::ALL.indices(3), vec![0, 1, 2]);
    }

    #[test]
    fn replace_dir_swaps_the_whole_directory() {
        let base = std::env::temp_dir().join(format!("squeal-replace-dir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let dir = base.join("shard-1-of-2");
        replace_dir(&dir, &[("a", b"one"), ("b", b"two")]).unwrap();
        assert_eq!(std::fs::read(dir.join("a")).unwrap(), b"one");
        // A re-run replaces every file and drops the ones it does not write.
        std::fs::write(dir.join("stale"), b"x").unwrap();
        replace_dir(&dir, &[("a", b"three")]).unwrap();
        assert_eq!(std::fs::read(dir.join("a")).unwrap(), b"three");
        assert!(!dir.join("b").exists() && !dir.join("stale").exists());
        // No temporary directories are left beside it.
        let names: Vec<String> = std::fs::read_dir(&base)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, vec!["shard-1-of-2".to_string()]);
        // A file that cannot be written leaves the old directory as it was.
        assert!(replace_dir(&dir, &[("no/such/sub", b"x")]).is_err());
        assert_eq!(std::fs::read(dir.join("a")).unwrap(), b"three");
        std::fs::remove_dir_all(&base).unwrap();
    }
}
