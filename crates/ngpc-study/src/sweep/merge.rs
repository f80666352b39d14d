//! `ngpc sweep merge`: shard CSVs joined into exactly what the whole sweep writes, or refused.
//! The shards must prove they are every slice of one sweep: the same sweep hash, shard count,
//! variant count and rows per variant in their first lines, each slice once, and in each one
//! every row of every variant it owns, in order, complete (ok, diverged or failed), with
//! numbers where the metrics are. The files are read as a stream, one row at a time.

use std::io::{BufWriter, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use super::rows::ShardHeader;
use crate::run::{StudyError, Summary};
use ngpc_output::OutputError;
use ngpc_output::atomic::{Target, canonical, check_distinct, sync};
use ngpc_output::csv::{self, CsvReader};

/// What a merge joined.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Merged {
    /// Shards read.
    pub shards: usize,
    /// Variants of the whole sweep.
    pub variants: usize,
    /// Rows written.
    pub rows: usize,
}

/// One shard opened: its header read.
struct Shard {
    path: PathBuf,
    header: ShardHeader,
    reader: CsvReader,
    columns: ::csv::StringRecord,
}

fn bad(path: &Path, what: impl std::fmt::Display) -> StudyError {
    StudyError::Refused(format!("{}: {what}", path.display()))
}

/// The statuses a finished row may have.
const FINISHED: [&str; 3] = ["ok", "diverged", "failed"];

impl Shard {
    fn open(path: &Path) -> Result<Self, StudyError> {
        let mut reader = CsvReader::open(path)?;
        ends_with_a_line_end(path)?;
        let not_a_shard = || {
            bad(
                path,
                "not a shard: its first line is not `# ngpc sweep shard K/N: …`; write shards \
                 with `ngpc sweep … --shard K/N --csv FILE`",
            )
        };
        let first = reader.next_any()?.ok_or_else(|| bad(path, "empty"))?;
        let header = match first.iter().collect::<Vec<_>>().as_slice() {
            [line] => ShardHeader::parse(line).ok_or_else(not_a_shard)?,
            _ => return Err(not_a_shard()),
        };
        let (k, n) = header.shard;
        if n == 0 || k == 0 || k > n || header.rows_per_variant == 0 {
            return Err(bad(path, format!("shard {k}/{n}: not a slice of a sweep")));
        }
        let columns = reader
            .next_any()?
            .cloned()
            .ok_or_else(|| bad(path, "no column header after its first line"))?;
        let keys = columns
            .len()
            .checked_sub(5 + Summary::METRICS.len() + csv::SWEEP_TAIL.len());
        let want = keys.map(|nk| {
            let keys: Vec<String> = columns.iter().skip(1).take(nk).map(str::to_owned).collect();
            csv::sweep_header(&keys)
        });
        if want.is_none_or(|w| !w.iter().eq(columns.iter())) {
            return Err(bad(path, "line 2: not a sweep's column header"));
        }
        Ok(Self {
            path: path.to_owned(),
            header,
            reader,
            columns,
        })
    }

    /// The next row, which must be variant `v`'s, complete; its (plant, controller).
    fn row_of(&mut self, v: usize) -> Result<(::csv::StringRecord, (String, String)), StudyError> {
        let width = self.columns.len();
        let rec = self.reader.next(width)?.cloned().ok_or_else(|| {
            bad(
                &self.path,
                format!(
                    "ends before variant {v}'s rows: rows are missing (an interrupted or cut \
                     shard?); run the shard again"
                ),
            )
        })?;
        let line = self.reader.line();
        let here = |what: String| bad(&self.path, format!("line {line}: {what}"));
        if rec.get(0) != Some(v.to_string().as_str()) {
            return Err(here(format!(
                "variant `{}` where variant {v}'s row is due: rows are missing or repeated",
                rec.get(0).unwrap_or_default()
            )));
        }
        let at = width - 4 - Summary::METRICS.len() - csv::SWEEP_TAIL.len();
        let status = rec.get(at + 3).unwrap_or_default();
        if !FINISHED.contains(&status) {
            return Err(here(if matches!(status, "interrupted" | "skipped") {
                format!("status `{status}`: the shard was interrupted; run it again")
            } else {
                format!(
                    "status `{status}`; a row's status is one of {}",
                    FINISHED.join(", ")
                )
            }));
        }
        for (name, cell) in Summary::METRICS.iter().zip(rec.iter().skip(at + 4)) {
            if !cell.is_empty() && !cell.parse::<f64>().is_ok_and(f64::is_finite) {
                return Err(here(format!("`{cell}` in column `{name}` is not a number")));
            }
        }
        let pair = (
            rec.get(at).unwrap_or_default().to_owned(),
            rec.get(at + 1).unwrap_or_default().to_owned(),
        );
        Ok((rec, pair))
    }
}

/// A file whose last byte is not a line end was cut mid-row (a device or a pipe is read as
/// a stream: its rows are checked as they come).
fn ends_with_a_line_end(path: &Path) -> Result<(), StudyError> {
    if !std::fs::metadata(path).is_ok_and(|m| m.is_file()) {
        return Ok(());
    }
    let mut f = std::fs::File::open(path).map_err(|e| bad(path, format!("cannot read: {e}")))?;
    if f.seek(SeekFrom::End(-1)).is_ok() {
        let mut last = [0u8];
        if f.read_exact(&mut last).is_ok() && last[0] != b'\n' {
            return Err(bad(
                path,
                "its last line has no end: the file was cut mid-row; copy or run it again",
            ));
        }
    }
    Ok(())
}

/// The shards opened and proved to be every slice of one sweep, in slice order.
fn open_all(files: &[PathBuf]) -> Result<Vec<Shard>, StudyError> {
    if files.is_empty() {
        return Err(StudyError::Refused(
            "sweep merge: no shard files given; give every shard of one sweep".into(),
        ));
    }
    for (i, f) in files.iter().enumerate() {
        if let Some(g) = files[..i].iter().find(|g| canonical(g) == canonical(f)) {
            return Err(bad(f, format!("given twice (as {} too)", g.display())));
        }
    }
    let shards: Vec<Shard> = files
        .iter()
        .map(|f| Shard::open(f))
        .collect::<Result<_, _>>()?;
    let (f, first) = (shards[0].header, shards[0].path.clone());
    let n = f.shard.1;
    let mut by_slice: Vec<Option<Shard>> = (0..n).map(|_| None).collect();
    for s in shards {
        let h = s.header;
        if (h.sweep, h.shard.1, h.variants, h.rows_per_variant)
            != (f.sweep, f.shard.1, f.variants, f.rows_per_variant)
        {
            return Err(bad(
                &s.path,
                format!(
                    "a shard of another sweep than {}: `{}` against `{}` (another scenario, \
                     other values or plants, another version)",
                    first.display(),
                    h.line(),
                    f.line()
                ),
            ));
        }
        if let Some(other) = &by_slice[h.shard.0 - 1] {
            return Err(bad(
                &s.path,
                format!(
                    "shard {}/{n}, and so is {}: give each shard once",
                    h.shard.0,
                    other.path.display()
                ),
            ));
        }
        if let Some(other) = by_slice.iter().flatten().find(|o| o.columns != s.columns) {
            return Err(bad(
                &s.path,
                format!("its columns differ from {}'s", other.path.display()),
            ));
        }
        by_slice[h.shard.0 - 1] = Some(s);
    }
    let missing: Vec<String> = (1..=n)
        .filter(|k| by_slice[k - 1].is_none())
        .map(|k| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(StudyError::Refused(format!(
            "sweep merge: shard {} missing; a merge needs every shard of the sweep",
            missing.join(", ")
        )));
    }
    Ok(by_slice.into_iter().flatten().collect())
}

/// Joins shard CSVs into `out`, which then holds what the whole sweep writes: one header, rows
/// by variant. Refuses (nothing written) unless the shards are every slice of one
/// sweep, each whole.
pub fn merge(files: &[PathBuf], out: &Path) -> Result<Merged, StudyError> {
    let inputs: Vec<(&str, &Path)> = files.iter().map(|f| ("a shard", f.as_path())).collect();
    check_distinct(&[("--csv", out)], &inputs)?;
    let mut shards = open_all(files)?;
    let target = Target::plan(out).map_err(|e| match e {
        OutputError::Refused(m) => OutputError::Refused(format!("--csv {m}")),
        e => e,
    })?;
    let h = shards[0].header;
    let mut w = csv::writer(BufWriter::new(target.open()?));
    let write_err = |e: ::csv::Error| StudyError::cannot_write(out, e);
    w.write_record(&shards[0].columns).map_err(write_err)?;
    let mut first_pairs: Vec<(String, String)> = Vec::new();
    for v in 0..h.variants {
        let shard = &mut shards[v % h.shard.1];
        for r in 0..h.rows_per_variant {
            let (rec, pair) = shard.row_of(v)?;
            if v == 0 {
                first_pairs.push(pair);
            } else if first_pairs[r] != pair {
                return Err(bad(
                    &shard.path,
                    format!(
                        "line {}: variant {v} row {} is {}/{} where variant 0's is {}/{}",
                        shard.reader.line(),
                        r + 1,
                        pair.0,
                        pair.1,
                        first_pairs[r].0,
                        first_pairs[r].1
                    ),
                ));
            }
            w.write_record(&rec).map_err(write_err)?;
        }
    }
    for s in &mut shards {
        if s.reader.next_any()?.is_some() {
            return Err(bad(
                &s.path,
                format!(
                    "line {}: a row after the shard's last variant",
                    s.reader.line()
                ),
            ));
        }
    }
    let f = w
        .into_inner()
        .map_err(|e| StudyError::cannot_write(out, e.error()))?
        .into_inner()
        .map_err(|e| StudyError::cannot_write(out, e.error()))?;
    sync(&f).map_err(|e| StudyError::cannot_write(out, e))?;
    target.commit()?;
    Ok(Merged {
        shards: shards.len(),
        variants: h.variants,
        rows: h.variants * h.rows_per_variant,
    })
}
