//! Outputs written as a whole or not at all: each under a temporary name beside its target,
//! synced, and renamed over the target only when every output of the job is complete.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::Failure;

/// Syncs `file` to the disk; a device or a pipe (which has nothing to sync: `EINVAL`,
/// `ENOTSUP`) is not an error.
pub fn sync(file: &std::fs::File) -> std::io::Result<()> {
    match file.sync_all() {
        Err(e) if !matches!(e.raw_os_error(), Some(libc::EINVAL) | Some(libc::ENOTSUP)) => Err(e),
        _ => Ok(()),
    }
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
    },
    /// The target itself (a device, a pipe).
    Direct {
        /// The target.
        path: PathBuf,
    },
}

impl Target {
    /// The target for `path`: refused for a folder; the folder made where it is missing.
    pub fn plan(path: &Path) -> Result<Self, Failure> {
        match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => Err(Failure::BadInput(format!(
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
                let tmp = tempfile::Builder::new()
                    .prefix(&format!(".{name}."))
                    .suffix(".partial")
                    .permissions(std::os::unix::fs::PermissionsExt::from_mode(
                        0o666 & !umask(),
                    ))
                    .tempfile_in(&dir)
                    .map_err(|e| {
                        Failure::Failed(format!(
                            "{}: cannot create a file in {}: {e}",
                            path.display(),
                            dir.display()
                        ))
                    })?;
                Ok(Target::Temp {
                    tmp,
                    path: path.to_owned(),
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
    pub fn open(&self) -> Result<std::fs::File, Failure> {
        std::fs::OpenOptions::new()
            .write(true)
            .truncate(matches!(self, Target::Temp { .. }))
            .open(self.write_path())
            .map_err(|e| Failure::cannot_write(self.path(), e))
    }

    /// Writes `bytes` as the whole file, synced.
    pub fn write_all(&self, bytes: &[u8]) -> Result<(), Failure> {
        let mut f = self.open()?;
        f.write_all(bytes)
            .and_then(|()| sync(&f))
            .map_err(|e| Failure::cannot_write(self.path(), e))
    }

    /// Renames the temporary file over the target.
    pub fn commit(self) -> Result<(), Failure> {
        match self {
            Target::Temp { tmp, path } => tmp
                .persist(&path)
                .map(|_| ())
                .map_err(|e| Failure::cannot_write(&path, e.error)),
            Target::Direct { .. } => Ok(()),
        }
    }
}

/// Writes `bytes` to `path` as a whole or not at all: under a temporary name beside it (with
/// the permissions a plain create would give), synced, then renamed over it; a device such as
/// `/dev/null` is written directly.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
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

fn create_parent(path: &Path) -> Result<(), Failure> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| {
            Failure::Failed(format!("{}: cannot create the folder: {e}", dir.display()))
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
pub fn check_distinct(outputs: &[(&str, &Path)], inputs: &[(&str, &Path)]) -> Result<(), Failure> {
    for (i, (what, p)) in outputs.iter().enumerate() {
        let c = canonical(p);
        for (other, q) in &outputs[..i] {
            if canonical(q) == c {
                return Err(Failure::BadInput(format!(
                    "{other} {} and {what} {} are the same file: give each output its own path",
                    q.display(),
                    p.display()
                )));
            }
        }
        for (input, q) in inputs {
            if canonical(q) == c {
                return Err(Failure::BadInput(format!(
                    "{what} {} is {input} ({}): an output must not overwrite an input",
                    p.display(),
                    q.display()
                )));
            }
        }
    }
    Ok(())
}
