//! Outputs written as a whole or not at all: each under a temporary name beside its target,
//! synced, and renamed over the target only when every output of the job is complete; several
//! targets are renamed all or none ([`commit_all`]). Every temporary file is registered so that
//! a process stopped at once (a second SIGINT or SIGTERM) removes them first ([`undo_all_and_hold`]).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

use super::OutputError;

/// Syncs `file` to the disk; a device or a pipe (which has nothing to sync: `EINVAL`,
/// `ENOTSUP`) is not an error.
pub fn sync(file: &std::fs::File) -> std::io::Result<()> {
    match file.sync_all() {
        Err(e) if !matches!(e.raw_os_error(), Some(libc::EINVAL) | Some(libc::ENOTSUP)) => Err(e),
        _ => Ok(()),
    }
}

/// What to undo before the process stops at once, or when a commit of several targets fails.
enum Undo {
    /// A temporary file or folder: removed.
    Remove(PathBuf),
    /// A target already renamed into place: its earlier contents put back from `backup`, or
    /// the target removed where there was none.
    Restore {
        target: PathBuf,
        backup: Option<PathBuf>,
    },
}

impl Undo {
    /// Does it (errors ignored: the path may be gone already).
    fn run(&self) {
        match self {
            Undo::Remove(p) => {
                let _ = if p.is_dir() {
                    std::fs::remove_dir_all(p)
                } else {
                    std::fs::remove_file(p)
                };
            }
            Undo::Restore {
                target,
                backup: Some(b),
            } => {
                let _ = std::fs::rename(b, target);
            }
            Undo::Restore {
                target,
                backup: None,
            } => {
                let _ = std::fs::remove_file(target);
            }
        }
    }
}

/// Every temporary path of the process with what to undo, by registration number.
struct Registry {
    next: u64,
    undo: Vec<(u64, Undo)>,
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry {
    next: 0,
    undo: Vec::new(),
});

fn registry() -> MutexGuard<'static, Registry> {
    REGISTRY.lock().unwrap_or_else(|e| e.into_inner())
}

impl Registry {
    fn add(&mut self, undo: Undo) -> Registered {
        let id = self.next;
        self.next += 1;
        self.undo.push((id, undo));
        Registered(id)
    }
}

/// A temporary path in the registry; dropping it takes it out (its owner removes or keeps the
/// path itself).
#[derive(Debug)]
pub struct Registered(u64);

impl Drop for Registered {
    fn drop(&mut self) {
        registry().undo.retain(|(id, _)| *id != self.0);
    }
}

/// Creates a temporary file or folder with `create` and registers the path `path_of` gives
/// for removal should the process stop at once, under one lock: a stop cannot fall between
/// the creation and the registration.
pub fn create_partial<T>(
    create: impl FnOnce() -> std::io::Result<T>,
    path_of: impl FnOnce(&T) -> PathBuf,
) -> std::io::Result<(T, Registered)> {
    let mut reg = registry();
    let it = create()?;
    let path = path_of(&it);
    Ok((it, reg.add(Undo::Remove(path))))
}

/// Removes every registered temporary file and folder and puts back every target a commit in
/// progress had already replaced, newest first; then keeps the registry locked, so that no
/// thread creates another: for a process about to exit at once (a second signal).
pub fn undo_all_and_hold() {
    let reg = registry();
    for (_, u) in reg.undo.iter().rev() {
        u.run();
    }
    std::mem::forget(reg);
}

/// Where one output goes: a temporary file beside its target, renamed over it when every
/// output is complete, or — for a target that exists and is not a regular file (a device, a
/// pipe) — the target itself.
pub enum Target {
    /// A temporary file beside `path`.
    Temp {
        /// The temporary file (removed if dropped uncommitted).
        tmp: tempfile::NamedTempFile,
        /// The target.
        path: PathBuf,
        /// The temporary file in the registry (after `tmp`: it is removed, then forgotten).
        registered: Registered,
    },
    /// The target itself (a device, a pipe).
    Direct {
        /// The target.
        path: PathBuf,
    },
}

impl Target {
    /// The target for `path`: refused for a folder; the folder made where it is missing.
    pub fn plan(path: &Path) -> Result<Self, OutputError> {
        match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => Err(OutputError::Refused(format!(
                "{}: is a folder; give a file name",
                path.display()
            ))),
            Ok(m) if !m.is_file() => Ok(Target::Direct {
                path: path.to_owned(),
            }),
            _ => {
                create_parent(path)?;
                let dir = folder_of(path);
                let name = path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let (tmp, registered) = create_partial(
                    || {
                        tempfile::Builder::new()
                            .prefix(&format!(".{name}."))
                            .suffix(".partial")
                            .permissions(std::os::unix::fs::PermissionsExt::from_mode(
                                0o666 & !umask(),
                            ))
                            .tempfile_in(&dir)
                    },
                    |t| t.path().to_owned(),
                )
                .map_err(|e| {
                    OutputError::Write(format!(
                        "{}: cannot create a file in {}: {e}",
                        path.display(),
                        dir.display()
                    ))
                })?;
                Ok(Target::Temp {
                    tmp,
                    path: path.to_owned(),
                    registered,
                })
            }
        }
    }

    /// Where to write.
    pub fn write_path(&self) -> &Path {
        match self {
            Target::Temp { tmp, .. } => tmp.path(),
            Target::Direct { path } => path,
        }
    }

    /// The target's path.
    pub fn path(&self) -> &Path {
        match self {
            Target::Temp { path, .. } | Target::Direct { path } => path,
        }
    }

    /// A folder for scratch files that go with this output: beside the target, or the system's
    /// temporary folder for a device.
    pub fn scratch_dir(&self) -> PathBuf {
        match self {
            Target::Temp { path, .. } => folder_of(path),
            Target::Direct { .. } => std::env::temp_dir(),
        }
    }

    /// Opens the file to write (truncated, unless it is a device).
    pub fn open(&self) -> Result<std::fs::File, OutputError> {
        std::fs::OpenOptions::new()
            .write(true)
            .truncate(matches!(self, Target::Temp { .. }))
            .open(self.write_path())
            .map_err(|e| OutputError::cannot_write(self.path(), e))
    }

    /// Writes `bytes` as the whole file, synced.
    pub fn write_all(&self, bytes: &[u8]) -> Result<(), OutputError> {
        let mut f = self.open()?;
        f.write_all(bytes)
            .and_then(|()| sync(&f))
            .map_err(|e| OutputError::cannot_write(self.path(), e))
    }

    /// Renames the temporary file over the target.
    pub fn commit(self) -> Result<(), OutputError> {
        commit_all([self])
    }
}

/// A target renamed into place by [`commit_all`], with how to undo it.
struct Replaced {
    target: PathBuf,
    backup: Option<PathBuf>,
    _registered: Registered,
}

/// Keeps `path`'s present contents beside it (`.NAME.PID.N.backup`: a hard link, or a copy
/// where the file system has none), if it is a regular file.
fn backup_of(path: &Path) -> Result<Option<PathBuf>, OutputError> {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.is_file() => {}
        _ => return Ok(None),
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let backup = folder_of(path).join(format!(".{name}.{}.{n}.backup", std::process::id()));
    std::fs::hard_link(path, &backup)
        .or_else(|_| std::fs::copy(path, &backup).map(|_| ()))
        .map_err(|e| {
            OutputError::Write(format!(
                "{}: cannot keep its earlier contents ({}) while replacing it: {e}",
                path.display(),
                backup.display()
            ))
        })?;
    Ok(Some(backup))
}

/// Renames every target into place, all or none: before a file is replaced its earlier
/// contents are kept beside it, and when a later rename fails every target renamed before it
/// is put back from what was kept, byte for byte (or removed where there was no file), the
/// later temporary files are removed, and the error is returned. A device or pipe written
/// directly has nothing to rename (nor to put back).
pub fn commit_all(targets: impl IntoIterator<Item = Target>) -> Result<(), OutputError> {
    let mut replaced: Vec<Replaced> = Vec::new();
    let undo = |replaced: &mut Vec<Replaced>| {
        for r in replaced.drain(..).rev() {
            Undo::Restore {
                target: r.target,
                backup: r.backup,
            }
            .run();
        }
    };
    for t in targets {
        let Target::Temp { tmp, path, .. } = t else {
            continue;
        };
        // The backup made and registered under one lock: a stop cannot fall between them.
        let kept = {
            let mut reg = registry();
            backup_of(&path).map(|backup| {
                let registered = reg.add(Undo::Restore {
                    target: path.clone(),
                    backup: backup.clone(),
                });
                (backup, registered)
            })
        };
        let (backup, registered) = match kept {
            Ok(k) => k,
            Err(e) => {
                undo(&mut replaced);
                return Err(e);
            }
        };
        let entry = Replaced {
            target: path.clone(),
            backup,
            _registered: registered,
        };
        if let Err(e) = tmp.persist(&path) {
            if let Some(b) = &entry.backup {
                let _ = std::fs::remove_file(b);
            }
            drop(entry);
            undo(&mut replaced);
            return Err(OutputError::cannot_write(&path, e.error));
        }
        replaced.push(entry);
    }
    // Committed: under one lock every target's undo becomes the removal of its backup (a stop
    // from here on keeps all of the new files and leaves no backup), then the backups go.
    let backups: Vec<(PathBuf, Registered)> = {
        let mut reg = registry();
        reg.undo
            .retain(|(id, _)| !replaced.iter().any(|r| r._registered.0 == *id));
        replaced
            .iter()
            .filter_map(|r| r.backup.clone())
            .map(|b| (b.clone(), reg.add(Undo::Remove(b))))
            .collect()
    };
    drop(replaced);
    for (b, _registered) in backups {
        let _ = std::fs::remove_file(&b);
    }
    Ok(())
}

/// Writes `bytes` to `path` as a whole or not at all: under a temporary name beside it (with
/// the permissions a plain create would give), synced, then renamed over it; a device such as
/// `/dev/null` is written directly.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let t = Target::plan(path)?;
    t.write_all(bytes)?;
    t.commit()
}

/// The folder `path` is in (`.` for a bare name).
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
        _ => PathBuf::from("."),
    }
}

/// The process's umask (what a plain `File::create` would apply), read without changing it.
fn umask() -> u32 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("Umask:"))
                .and_then(|v| u32::from_str_radix(v.trim(), 8).ok())
        })
        .unwrap_or(0o022)
}

fn create_parent(path: &Path) -> Result<(), OutputError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| {
            OutputError::Write(format!("{}: cannot create the folder: {e}", dir.display()))
        })?;
    }
    Ok(())
}

/// `p` made absolute with its folders' links resolved as far as they exist, for comparing
/// paths that may not exist yet.
pub fn canonical(p: &Path) -> PathBuf {
    if let Ok(c) = std::fs::canonicalize(p) {
        return c;
    }
    let parent = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
        _ => std::env::current_dir().unwrap_or_else(|_| PathBuf::from(".")),
    };
    let base = if parent == p {
        parent
    } else {
        canonical(&parent)
    };
    match p.file_name() {
        Some(n) => base.join(n),
        None => base,
    }
}

/// Refuses two outputs on one path, or an output on an input (each named as the user named
/// it: `--csv`, `the scenario`).
pub fn check_distinct(
    outputs: &[(&str, &Path)],
    inputs: &[(&str, &Path)],
) -> Result<(), OutputError> {
    for (i, (what, p)) in outputs.iter().enumerate() {
        let c = canonical(p);
        for (other, q) in &outputs[..i] {
            if canonical(q) == c {
                return Err(OutputError::Refused(format!(
                    "{other} {} and {what} {} are the same file: give each output its own path",
                    q.display(),
                    p.display()
                )));
            }
        }
        for (input, q) in inputs {
            if canonical(q) == c {
                return Err(OutputError::Refused(format!(
                    "{what} {} is {input} ({}): an output must not overwrite an input",
                    p.display(),
                    q.display()
                )));
            }
        }
    }
    Ok(())
}
