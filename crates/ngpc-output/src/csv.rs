//! The CSVs: their columns in one table (the run CSV `ngpc run --csv` writes while the runs run,
//! and the sweep CSV of `ngpc sweep --csv`), the run CSV's output, and the reader `ngpc plot`
//! and `ngpc sweep merge` read them back with. Written and read through the `csv` crate: a
//! cell that needs quoting (a label or a swept string with a comma) is quoted.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::atomic::Target;
use super::{Output, OutputError, RunDesc, RunSink, Status, Summary, sink_as};
use ngpc_scenario::Scenario;
use ngpc_sim::naming::Naming;
pub use ngpc_sim::naming::{RUN_KEYS, RUN_SCENARIO};
use ngpc_sim::plant::PlantKind;
use ngpc_sim::signals::{RowSink, RunInfo, Signal, Trace};

/// The sweep CSV's first column; the swept keys follow, then [`SWEEP_RUN`], then the summary's
/// [`Summary::METRICS`], then [`SWEEP_TAIL`].
pub const SWEEP_VARIANT: &str = "variant";

/// The sweep CSV's columns after the swept keys, before the metrics.
pub const SWEEP_RUN: [&str; 4] = ["plant", "controller", "kind", "status"];

/// A signal's column heading in the run CSV: `name[unit]` (`name` where a formula model gives
/// no unit), named as `naming` names it.
pub fn heading(s: Signal, naming: &Naming) -> String {
    naming.heading(s)
}

/// A heading's name and unit: `time[s]` → (`time`, `s`); (`plant`, ``) without a unit.
pub fn parse_heading(h: &str) -> (&str, &str) {
    match h.split_once('[') {
        Some((name, unit)) => (name, unit.trim_end_matches(']')),
        None => (h, ""),
    }
}

/// The signals any of `infos` has, in column order.
pub fn columns(infos: &[RunInfo]) -> Vec<Signal> {
    Signal::ALL
        .iter()
        .copied()
        .filter(|s| infos.iter().any(|i| s.present(i)))
        .collect()
}

/// The run CSV's header: [`RUN_KEYS`], then a heading per column, then [`RUN_SCENARIO`].
pub fn run_header(cols: &[Signal], naming: &Naming) -> Vec<String> {
    let mut h: Vec<String> = RUN_KEYS.iter().map(|k| k.to_string()).collect();
    h.extend(cols.iter().map(|s| heading(*s, naming)));
    h.push(RUN_SCENARIO.to_owned());
    h
}

/// The sweep CSV's last columns, after the metrics: the run's scenario and what its metrics
/// are of and in (the summary's fields of these names), so a picture of the CSV names them.
pub const SWEEP_TAIL: [&str; 5] = [
    "scenario",
    "output",
    "output_unit",
    "input_unit",
    "disturbance_unit",
];

/// The sweep CSV's header for the swept `keys`.
pub fn sweep_header(keys: &[String]) -> Vec<String> {
    let mut h = vec![SWEEP_VARIANT.to_owned()];
    h.extend(keys.iter().cloned());
    h.extend(SWEEP_RUN.map(String::from));
    h.extend(Summary::METRICS.iter().map(|m| m.to_string()));
    h.extend(SWEEP_TAIL.map(String::from));
    h
}

/// A CSV writer as this crate writes them (`,`, `\n`, quoting only where a cell needs it).
pub fn writer<W: Write>(out: W) -> csv::Writer<W> {
    csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(out)
}

/// One record as a CSV line (its newline included).
pub fn line<I, T>(cells: I) -> String
where
    I: IntoIterator<Item = T>,
    T: AsRef<[u8]>,
{
    let mut w = writer(Vec::new());
    w.write_record(cells).expect("writing to memory");
    String::from_utf8(w.into_inner().expect("writing to memory")).expect("cells are text")
}

/// The run CSV (`--csv`): one row per control tick, [`RUN_KEYS`] then every signal any run of
/// the job has (an empty cell where a run does not have it), then the scenario's name
/// ([`RUN_SCENARIO`]); the header names the units. Each
/// run writes to a segment of its own while it runs; the segments are joined in order.
pub struct RunCsv {
    path: PathBuf,
    target: Option<Target>,
    out: Option<std::io::BufWriter<std::fs::File>>,
    cols: Vec<Signal>,
    /// The scenario's name, the last cell of every row.
    scenario: String,
    error: Option<std::io::Error>,
}

impl RunCsv {
    /// The CSV to `path`.
    pub fn new(path: &Path) -> Self {
        Self {
            path: path.to_owned(),
            target: None,
            out: None,
            cols: Vec::new(),
            scenario: String::new(),
            error: None,
        }
    }

    /// Writes `bytes`, keeping the first error for [`Output::finish`].
    fn write(&mut self, bytes: &[u8]) {
        if self.error.is_none()
            && let Some(out) = self.out.as_mut()
            && let Err(e) = out.write_all(bytes)
        {
            self.error = Some(e);
        }
    }

    /// Appends a run's segment (and removes it).
    fn append(&mut self, seg: CsvSegment) {
        if self.error.is_some() {
            return;
        }
        let CsvSegment { file, rows, .. } = seg;
        let copied = match rows.into_inner() {
            Ok(_) => std::fs::File::open(file.path()).and_then(|mut f| {
                let out = self.out.as_mut().expect("planned");
                std::io::copy(&mut f, out).map(|_| ())
            }),
            Err(e) => Err(e.into_error()),
        };
        if let Err(e) = copied {
            self.error = Some(e);
        }
    }
}

impl Output for RunCsv {
    fn file(&self) -> Option<(&str, &Path)> {
        Some(("--csv", &self.path))
    }

    fn plan(&mut self, sc: &Scenario, runs: &[RunDesc]) -> Result<(), OutputError> {
        let target = Target::plan(&self.path)?;
        let infos: Vec<RunInfo> = runs.iter().map(|r| r.info).collect();
        self.cols = columns(&infos);
        self.scenario = sc.name.clone();
        self.out = Some(std::io::BufWriter::with_capacity(1 << 20, target.open()?));
        self.target = Some(target);
        let header = line(run_header(&self.cols, &sc.naming));
        self.write(header.as_bytes());
        Ok(())
    }

    fn sink(&mut self, run: &RunDesc) -> Result<Option<Box<dyn RunSink>>, OutputError> {
        let dir = self.target.as_ref().expect("planned").scratch_dir();
        let seg = CsvSegment::create(&dir, &self.cols, &self.scenario, run)
            .map_err(|e| OutputError::Write(format!("cannot write a CSV segment: {e}")))?;
        Ok(Some(Box::new(seg)))
    }

    fn collect(&mut self, _: &RunDesc, row: &Summary, sink: Option<Box<dyn RunSink>>) {
        if row.status != Status::Skipped
            && let Some(seg) = sink_as::<CsvSegment>(sink)
        {
            self.append(seg);
        }
    }

    fn finish(&mut self) -> Result<(), OutputError> {
        if let Some(e) = self.error.take() {
            return Err(OutputError::cannot_write(&self.path, e));
        }
        let file = self
            .out
            .take()
            .expect("planned")
            .into_inner()
            .map_err(|e| OutputError::cannot_write(&self.path, e.into_error()))?;
        super::atomic::sync(&file).map_err(|e| OutputError::cannot_write(&self.path, e))
    }

    fn into_target(self: Box<Self>) -> Option<Target> {
        self.target
    }
}

/// One run's CSV rows, in a temporary file of their own until they are joined (its row sink).
pub struct CsvSegment {
    file: tempfile::NamedTempFile,
    /// The file in the registry of temporary files (after `file`: removed, then forgotten).
    _registered: super::atomic::Registered,
    rows: csv::Writer<std::fs::File>,
    cols: Vec<Signal>,
    plant: PlantKind,
    label: String,
    scenario: String,
    /// A cell's text, reused.
    cell: String,
}

impl CsvSegment {
    fn create(dir: &Path, cols: &[Signal], scenario: &str, run: &RunDesc) -> std::io::Result<Self> {
        let (file, registered) = super::atomic::create_partial(
            || {
                tempfile::Builder::new()
                    .prefix(".ngpc-csv-run.")
                    .suffix(".partial")
                    .tempfile_in(dir)
            },
            |f| f.path().to_owned(),
        )?;
        let rows = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .buffer_capacity(1 << 20)
            .from_writer(file.reopen()?);
        Ok(Self {
            file,
            _registered: registered,
            rows,
            cols: cols.to_vec(),
            plant: run.plant,
            label: run.label.clone(),
            scenario: scenario.to_owned(),
            cell: String::new(),
        })
    }

    /// Row `k` of `trace` (an empty cell for a signal the run does not have, `nan` for a value
    /// that is not finite).
    fn write_row(&mut self, trace: &Trace, k: usize) -> csv::Result<()> {
        use std::fmt::Write as _;
        self.rows.write_field(self.plant.name())?;
        self.rows.write_field(&self.label)?;
        for s in &self.cols {
            self.cell.clear();
            if trace.has(*s) {
                // No negative zero in a file (+ 0.0 turns −0.0 into 0.0 and nothing else).
                let v = trace.col(*s)[k] + 0.0;
                if v.is_finite() {
                    let _ = write!(self.cell, "{v}");
                } else {
                    self.cell.push_str("nan");
                }
            }
            self.rows.write_field(&self.cell)?;
        }
        self.rows.write_field(&self.scenario)?;
        self.rows.write_record(None::<&[u8]>)
    }
}

impl RowSink for CsvSegment {
    fn batch_rows(&self) -> usize {
        super::BATCH_ROWS
    }
    fn rows(&mut self, trace: &Trace, range: std::ops::Range<usize>) {
        // A write error shows again when the segment is joined (its last flush), which fails
        // the job.
        for k in range {
            if self.write_row(trace, k).is_err() {
                return;
            }
        }
    }
}

/// The largest CSV read back (by `ngpc plot` and `ngpc sweep merge`), in bytes (1 GiB): about
/// 3 million ticks of a run CSV (some 330 bytes a row with every signal: two plants for 25 min
/// at 1 kHz), or 4 million sweep rows. It bounds what reading costs: `plot` keeps six numbers
/// of every tick for its curves (measured: 33 MB of peak RSS for a 133 MB run CSV, so some
/// 270 MB at the limit).
pub const MAX_CSV_BYTES: u64 = 1 << 30;

/// The longest record read back, in bytes (1 MiB): a run CSV's row is under 1 kB, a sweep
/// row's length grows with its swept values only; it bounds the one record a reader holds
/// (`/dev/zero` is one endless record).
pub const MAX_CSV_RECORD_BYTES: u64 = 1 << 20;

/// A CSV read back record by record (a CSV of an hour's run is gigabytes: nothing is kept
/// beyond the record at hand), within [`MAX_CSV_BYTES`] and [`MAX_CSV_RECORD_BYTES`] (see
/// [`ngpc_sim::input`]); errors name the file and the line.
pub struct CsvReader {
    path: PathBuf,
    inner: csv::Reader<ngpc_sim::input::Bounded>,
    record: csv::StringRecord,
    /// The line of the record at hand (1: the header).
    line: usize,
}

impl CsvReader {
    /// Opens `path`, a CSV of at most [`MAX_CSV_BYTES`].
    pub fn open(path: &Path) -> Result<Self, OutputError> {
        let file = ngpc_sim::input::open(path, "CSV", MAX_CSV_BYTES)
            .map_err(|e| OutputError::Refused(e.to_string()))?
            .with_record_limit(MAX_CSV_RECORD_BYTES);
        let inner = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(file);
        Ok(Self {
            path: path.to_owned(),
            inner,
            record: csv::StringRecord::new(),
            line: 0,
        })
    }

    /// "`path`: `what`" (refused).
    pub fn bad(&self, what: impl std::fmt::Display) -> OutputError {
        bad(&self.path, what)
    }

    /// The line number of the record at hand.
    pub fn line(&self) -> usize {
        self.line
    }

    /// Reads the next record into place: `false` at the end.
    fn advance(&mut self) -> Result<bool, OutputError> {
        self.inner.get_mut().mark();
        match self.inner.read_record(&mut self.record) {
            Ok(more) => {
                self.line += usize::from(more);
                Ok(more)
            }
            Err(e) => Err(match e.kind() {
                csv::ErrorKind::Io(io) => {
                    OutputError::Refused(self.inner.get_ref().error(io, self.line + 1).to_string())
                }
                csv::ErrorKind::Utf8 { pos, err } => self.bad(format!(
                    "cannot read the CSV: line {}, cell {}: not UTF-8 after {} bytes of the \
                     cell; a CSV is UTF-8 text",
                    pos.as_ref().map_or(self.line as u64 + 1, |p| p.line()),
                    err.field() + 1,
                    err.valid_up_to()
                )),
                _ => self.bad(format!("cannot read the CSV: {e}")),
            }),
        }
    }

    /// The next record, any width (`None` at the end).
    pub fn next_any(&mut self) -> Result<Option<&csv::StringRecord>, OutputError> {
        Ok(self.advance()?.then_some(&self.record))
    }

    /// The next record, which must have `width` cells like the header.
    pub fn next(&mut self, width: usize) -> Result<Option<&csv::StringRecord>, OutputError> {
        if !self.advance()? {
            return Ok(None);
        }
        if self.record.len() != width {
            return Err(self.bad(format!(
                "line {}: {} cells, the header has {width}",
                self.line,
                self.record.len()
            )));
        }
        Ok(Some(&self.record))
    }
}

fn bad(path: &Path, what: impl std::fmt::Display) -> OutputError {
    OutputError::Refused(format!("{}: {what}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cell_with_a_comma_or_a_quote_is_quoted_and_reads_back_whole() {
        let l = line(["engine", "pid, tuned", "say \"hi\"", "", "1.5"]);
        assert_eq!(l, "engine,\"pid, tuned\",\"say \"\"hi\"\"\",,1.5\n");
        let mut r = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(l.as_bytes());
        let rec = r.records().next().unwrap().unwrap();
        assert_eq!(
            rec.iter().collect::<Vec<_>>(),
            ["engine", "pid, tuned", "say \"hi\"", "", "1.5"]
        );
    }

    #[test]
    fn headings_carry_their_units() {
        assert_eq!(parse_heading("time[s]"), ("time", "s"));
        assert_eq!(parse_heading("plant"), ("plant", ""));
        let h = heading(Signal::Velocity, &Naming::default());
        assert_eq!(parse_heading(&h), (Signal::Velocity.name(), "m/s"));
    }
}
