//! A sweep's outputs, planned the way `ngpc run` plans its own before any work: distinct from
//! each other and from the inputs, each written under a temporary name beside its target
//! (rows streamed in as they come: memory does not grow with the sweep), and all renamed into
//! place only when all are complete. The recordings' folder is replaced whole, so that it holds
//! one sweep's recordings, never a mix of two.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::rows::{Row, ShardHeader};
use crate::run::StudyError;
use ngpc_output::atomic::{Registered, Target, canonical, check_distinct, create_partial, sync};
use ngpc_output::csv;

/// What a sweep writes.
#[derive(Clone, Debug, Default)]
pub struct SweepOutputs {
    /// The rows as CSV (a shard's starts with its [`ShardHeader`] line).
    pub csv: Option<PathBuf>,
    /// The rows as a JSON array.
    pub json: Option<PathBuf>,
    /// A folder for each variant's recording and run CSV (`<scenario>-v<index>.rrd`, `.csv`),
    /// replaced whole.
    pub record: Option<PathBuf>,
}

/// The file a folder of recordings holds to say a sweep wrote it (the sweep's hash and
/// arguments): a folder with it, and recordings only, may be replaced by the next sweep.
pub const RECORD_MARKER: &str = ".ngpc-sweep";

/// The outputs planned: their temporary files open.
pub(super) struct Planned {
    csv: Option<(Target, ::csv::Writer<BufWriter<std::fs::File>>)>,
    json: Option<(Target, BufWriter<std::fs::File>, usize)>,
    record: Option<(PathBuf, tempfile::TempDir, Registered)>,
}

fn flagged(flag: &str, e: StudyError) -> StudyError {
    e.prefixed(&format!("{flag} "))
}

/// The recordings' folder checked: a folder (or nothing yet) that holds nothing but an
/// earlier sweep's recordings, with none of the other files inside.
fn check_record_dir(dir: &Path, others: &[(&str, &Path)]) -> Result<(), StudyError> {
    let shown = dir.display();
    if dir.exists() && !dir.is_dir() {
        return Err(StudyError::Refused(format!(
            "--record {shown}: not a folder; give a folder for the recordings"
        )));
    }
    let abs = canonical(dir);
    for (what, p) in others {
        if canonical(p).starts_with(&abs) {
            return Err(StudyError::Refused(format!(
                "--record {shown}: {what} {} is inside it, and the sweep replaces the folder \
                 whole; keep it elsewhere",
                p.display()
            )));
        }
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let name = name.to_string_lossy();
        // A variant's recording or run CSV.
        let is_recording = (name.ends_with(".rrd") || name.ends_with(".csv"))
            && e.file_type().is_ok_and(|t| t.is_file());
        if name != RECORD_MARKER && !is_recording {
            return Err(StudyError::Refused(format!(
                "--record {shown}: holds `{name}`, which no sweep wrote; the sweep replaces \
                 the folder whole: give a new or empty folder, or one an earlier sweep wrote"
            )));
        }
    }
    Ok(())
}

impl Planned {
    /// Plans every output before any work: `inputs` are the files read (named as the user
    /// knows them); a shard's CSV starts with `shard`; the CSV header has the swept `keys`.
    pub(super) fn new(
        o: &SweepOutputs,
        inputs: &[(&str, &Path)],
        shard: Option<ShardHeader>,
        keys: &[String],
    ) -> Result<Self, StudyError> {
        let mut named: Vec<(&str, &Path)> = Vec::new();
        if let Some(p) = &o.csv {
            named.push(("--csv", p));
        }
        if let Some(p) = &o.json {
            named.push(("--json", p));
        }
        check_distinct(&named, inputs)?;
        let record = match &o.record {
            Some(dir) => {
                let others: Vec<(&str, &Path)> = named.iter().chain(inputs).copied().collect();
                check_record_dir(dir, &others)?;
                let (tmp, registered) = temp_dir_beside(dir)?;
                Some((dir.clone(), tmp, registered))
            }
            None => None,
        };
        let csv = match &o.csv {
            Some(p) => {
                let t = Target::plan(p).map_err(|e| flagged("--csv", e.into()))?;
                let mut f = BufWriter::new(t.open()?);
                if let Some(h) = shard {
                    writeln!(f, "{}", h.line()).map_err(|e| StudyError::cannot_write(p, e))?;
                }
                let mut w = csv::writer(f);
                w.write_record(csv::sweep_header(keys))
                    .map_err(|e| StudyError::cannot_write(p, e))?;
                Some((t, w))
            }
            None => None,
        };
        let json = match &o.json {
            Some(p) => {
                let t = Target::plan(p).map_err(|e| flagged("--json", e.into()))?;
                let f = BufWriter::new(t.open()?);
                Some((t, f, 0))
            }
            None => None,
        };
        Ok(Self { csv, json, record })
    }

    /// The folder a variant's recording goes to while the sweep runs.
    pub(super) fn record_dir(&self) -> Option<&Path> {
        self.record.as_ref().map(|(_, t, _)| t.path())
    }

    /// Writes one row to every output.
    pub(super) fn row(&mut self, r: &Row) -> Result<(), StudyError> {
        if let Some((t, w)) = &mut self.csv {
            w.write_record(r.cells())
                .map_err(|e| StudyError::cannot_write(t.path(), e))?;
        }
        if let Some((t, f, n)) = &mut self.json {
            let sep = if *n == 0 { "[\n" } else { ",\n" };
            f.write_all(sep.as_bytes())
                .and_then(|()| f.write_all(r.json_element().as_bytes()))
                .map_err(|e| StudyError::cannot_write(t.path(), e))?;
            *n += 1;
        }
        Ok(())
    }

    /// Completes every output (flushed, synced; the recordings' folder gets its marker), then
    /// renames them all into place; an error before the renames leaves no output.
    pub(super) fn finish(self, marker: &str) -> Result<(), StudyError> {
        let csv = match self.csv {
            Some((t, w)) => {
                let f = w
                    .into_inner()
                    .map_err(|e| StudyError::cannot_write(t.path(), e.error()))?
                    .into_inner()
                    .map_err(|e| StudyError::cannot_write(t.path(), e.error()))?;
                sync(&f).map_err(|e| StudyError::cannot_write(t.path(), e))?;
                Some(t)
            }
            None => None,
        };
        let json = match self.json {
            Some((t, mut f, n)) => {
                let end = if n == 0 { "[]\n" } else { "\n]\n" };
                f.write_all(end.as_bytes())
                    .and_then(|()| f.flush())
                    .map_err(|e| StudyError::cannot_write(t.path(), e))?;
                let f = f
                    .into_inner()
                    .map_err(|e| StudyError::cannot_write(t.path(), e.error()))?;
                sync(&f).map_err(|e| StudyError::cannot_write(t.path(), e))?;
                Some(t)
            }
            None => None,
        };
        if let Some((dir, tmp, _)) = &self.record {
            std::fs::write(tmp.path().join(RECORD_MARKER), marker)
                .map_err(|e| StudyError::cannot_write(dir, e))?;
        }
        ngpc_output::atomic::commit_all([csv, json].into_iter().flatten())?;
        if let Some((dir, tmp, _registered)) = self.record {
            replace_dir(&dir, tmp)?;
        }
        Ok(())
    }
}

/// A temporary folder beside `dir` (its parent made where missing), registered for removal
/// should the process stop at once.
fn temp_dir_beside(dir: &Path) -> Result<(tempfile::TempDir, Registered), StudyError> {
    let parent = match dir.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
        _ => PathBuf::from("."),
    };
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recordings".into());
    std::fs::create_dir_all(&parent)
        .and_then(|()| {
            create_partial(
                || {
                    tempfile::Builder::new()
                        .prefix(&format!(".{name}."))
                        .suffix(".partial")
                        .tempdir_in(&parent)
                },
                |t| t.path().to_owned(),
            )
        })
        .map_err(|e| {
            StudyError::Failed(format!(
                "--record {}: cannot create a folder in {}: {e}",
                dir.display(),
                parent.display()
            ))
        })
}

/// Puts the finished folder `tmp` in the place of `dir`: the old folder (if any) is moved
/// aside, the new one renamed in, the old one removed. When another sweep puts its folder there
/// first, this one replaces it the same way (the last sweep to finish wins, whole).
fn replace_dir(dir: &Path, tmp: tempfile::TempDir) -> Result<(), StudyError> {
    let fail = |e: std::io::Error| {
        StudyError::Failed(format!(
            "--record {}: cannot put the recordings in place: {e}",
            dir.display()
        ))
    };
    let tmp = tmp.keep();
    for _ in 0..3 {
        let aside = if dir.exists() {
            // The earlier folder moved aside is not removed on a stop: it is the user's.
            let a = temp_dir_beside(dir)?.0.keep();
            std::fs::remove_dir(&a).map_err(fail)?;
            std::fs::rename(dir, &a).map_err(fail)?;
            Some(a)
        } else {
            None
        };
        match std::fs::rename(&tmp, dir) {
            Ok(()) => {
                if let Some(a) = aside {
                    let _ = std::fs::remove_dir_all(a);
                }
                return Ok(());
            }
            // Another sweep's folder got there in between: move it aside in turn.
            Err(e) if dir.exists() => {
                if let Some(a) = aside {
                    let _ = std::fs::remove_dir_all(a);
                }
                let _ = e;
            }
            Err(e) => {
                let _ = std::fs::remove_dir_all(&tmp);
                return Err(fail(e));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&tmp);
    Err(StudyError::Failed(format!(
        "--record {}: other processes kept writing the folder; the recordings are not kept",
        dir.display()
    )))
}
