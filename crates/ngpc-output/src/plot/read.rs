//! Reading back the CSVs `ngpc run --csv` and `ngpc sweep --csv` write, for `ngpc plot`:
//! their columns found by the table the writers use ([`crate::csv`]).

use std::collections::HashMap;
use std::path::Path;

use super::{Curves, RunFigure, SweepAbout, SweepRow, SweepTable};
use crate::OutputError;
use crate::csv::{
    CsvReader, RUN_KEYS, RUN_SCENARIO, SWEEP_RUN, SWEEP_TAIL, SWEEP_VARIANT, parse_heading,
};
use ngpc_core::model::SliderOutput;
use ngpc_sim::signals::Signal;

/// What a CSV holds: the ticks of runs (`ngpc run/compare --csv`) or a sweep's rows.
pub enum Table {
    /// Runs.
    Runs(RunFigure),
    /// A sweep.
    Sweep(SweepTable),
}

/// Reads a run CSV or a sweep CSV (told apart by their header), record by record (a CSV of an
/// hour's run is gigabytes; only the curves are kept).
pub fn read_csv(path: &Path) -> Result<Table, OutputError> {
    let mut r = CsvReader::open(path)?;
    let header: Vec<String> = match r.next_any()? {
        Some(h) => h.iter().map(str::to_owned).collect(),
        None => {
            return Err(r.bad("empty; expected the CSV of `ngpc run --csv` or `ngpc sweep --csv`"));
        }
    };
    match header.first().map(String::as_str) {
        Some(first) if first == RUN_KEYS[0] => read_runs(path, &header, r).map(Table::Runs),
        Some(SWEEP_VARIANT) => read_sweep(&header, r).map(Table::Sweep),
        _ => Err(r.bad(format!(
            "line 1: not a CSV of `ngpc run --csv` (first column `{}`) or `ngpc sweep --csv` (first column `{SWEEP_VARIANT}`)",
            RUN_KEYS[0]
        ))),
    }
}

/// A cell as a number (NaN where it is empty).
fn number(r: &CsvReader, column: &str, cell: &str) -> Result<f64, OutputError> {
    if cell.is_empty() {
        return Ok(f64::NAN);
    }
    cell.parse().map_err(|_| {
        r.bad(format!(
            "line {}: column {column}: `{cell}` is not a number",
            r.line()
        ))
    })
}

fn read_runs(path: &Path, header: &[String], mut r: CsvReader) -> Result<RunFigure, OutputError> {
    let find = |s: Signal| {
        header
            .iter()
            .position(|h| parse_heading(h).0 == s.name())
            .ok_or_else(|| r.bad(format!("line 1: no column `{}`", s.name())))
    };
    let unit = |i: usize| parse_heading(&header[i]).1.to_owned();
    let (t, ref_col, e) = (
        find(Signal::Time)?,
        find(Signal::Reference)?,
        find(Signal::Error)?,
    );
    // Only controllers with an estimate log it: the CSV of a job without one has no column.
    let est = header
        .iter()
        .position(|h| parse_heading(h).0 == Signal::DisturbanceEstimate.name());
    let (truth, u) = (
        find(Signal::TrueLumpedDisturbance)?,
        find(Signal::UApplied)?,
    );
    // The first state's column follows the time: a family's is `position` (its output is y on
    // the axis), a formula model's is named after the state, which is its output.
    let first_state = header
        .get(t + 1)
        .map(|h| parse_heading(h).0)
        .filter(|n| *n != Signal::Position.name() && *n != Signal::Reference.name());
    // A family's output by its unit: `velocity` in m/s, else `position`.
    let family_output = if unit(ref_col) == SliderOutput::Velocity.unit() {
        SliderOutput::Velocity
    } else {
        SliderOutput::Position
    };
    // The scenario's name (the last column; a CSV written before it was there: the file's).
    let scenario = header.iter().rposition(|h| h == RUN_SCENARIO);
    let mut fig = RunFigure {
        title: path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        y_name: first_state.unwrap_or(family_output.name()).to_owned(),
        y_unit: unit(ref_col),
        b_unit: unit(truth),
        u_unit: unit(u),
        runs: Vec::new(),
    };
    // Each run's place in the figure by (plant, label): one look-up a row, whatever the count.
    let mut index: HashMap<(String, String), usize> = HashMap::new();
    while let Some(cells) = r.next(header.len())? {
        let cells = cells.clone();
        let num = |i: usize| number(&r, &header[i], &cells[i]);
        let key = (cells[0].to_owned(), cells[1].to_owned());
        let next = fig.runs.len();
        if next == 0
            && let Some(name) = scenario.map(|i| &cells[i]).filter(|n| !n.is_empty())
        {
            fig.title = name.to_owned();
        }
        let p = *index.entry(key).or_insert(next);
        if p == next {
            fig.runs.push(Curves {
                plant: cells[0].to_owned(),
                label: cells[1].to_owned(),
                ..Default::default()
            });
        }
        let c = &mut fig.runs[p];
        let (rv, ev) = (num(ref_col)?, num(e)?);
        c.t.push(num(t)?);
        c.r.push(rv);
        c.y.push(rv - ev);
        if let Some(est) = est
            && !cells[est].is_empty()
        {
            c.estimate.get_or_insert_with(Vec::new).push(num(est)?);
        }
        c.truth.push(num(truth)?);
        c.u.push(num(u)?);
    }
    if fig.runs.is_empty() {
        return Err(r.bad("no rows"));
    }
    let estimate = est.map_or(Signal::DisturbanceEstimate.name(), |i| header[i].as_str());
    let [t, ref_col, e, truth, u] = [t, ref_col, e, truth, u].map(|i| header[i].as_str());
    let columns = [t, ref_col, e, estimate, truth, u];
    for c in &fig.runs {
        drawable(c, columns).map_err(|what| r.bad(what))?;
    }
    Ok(fig)
}

/// Refuses a run with a curve that has no point to draw: no tick where the time and the value
/// are both finite (every cell empty, NaN or inf), which would draw a blank plot. `columns` are
/// the headings of time, reference, error, estimate, truth and effort.
fn drawable(c: &Curves, columns: [&str; 6]) -> Result<(), String> {
    let [time, reference, error, estimate, truth, u] = columns;
    let none = |v: &[f64]| {
        !c.t.iter()
            .zip(v)
            .any(|(t, v)| t.is_finite() && v.is_finite())
    };
    let mut curves: Vec<(&str, &[f64])> = vec![
        (time, &c.t),
        (reference, &c.r),
        // The output is drawn as reference − error.
        (error, &c.y),
        (truth, &c.truth),
        (u, &c.u),
    ];
    if let Some(b) = &c.estimate {
        curves.insert(3, (estimate, b));
    }
    match curves.iter().find(|(_, v)| none(v)) {
        Some((column, _)) => Err(format!(
            "column `{column}` of run {} / {}: nothing finite to draw ({} rows, each empty, NaN \
             or inf{})",
            c.plant,
            c.label,
            c.t.len(),
            if *column == time {
                ""
            } else {
                " where the time is finite"
            }
        )),
        None => Ok(()),
    }
}

fn read_sweep(header: &[String], mut r: CsvReader) -> Result<SweepTable, OutputError> {
    let plant = header
        .iter()
        .position(|h| h == SWEEP_RUN[0])
        .ok_or_else(|| r.bad(format!("line 1: no column `{}`", SWEEP_RUN[0])))?;
    if header.get(plant..plant + SWEEP_RUN.len()) != Some(&SWEEP_RUN.map(String::from)[..]) {
        return Err(r.bad(format!(
            "line 1: expected `{}` after the swept keys",
            SWEEP_RUN.join(",")
        )));
    }
    let first_metric = plant + SWEEP_RUN.len();
    // The scenario and units after the metrics (a CSV written before them has none).
    let tail = header.len() >= first_metric + SWEEP_TAIL.len()
        && header[header.len() - SWEEP_TAIL.len()..]
            .iter()
            .eq(SWEEP_TAIL.iter());
    let end = header.len() - if tail { SWEEP_TAIL.len() } else { 0 };
    let mut t = SweepTable {
        keys: header[1..plant].to_vec(),
        metrics: header[first_metric..end].to_vec(),
        rows: Vec::new(),
        about: SweepAbout::default(),
    };
    // Each column's value while every row agrees (`Some(None)` once two differ).
    let mut seen: [Option<Option<String>>; SWEEP_TAIL.len()] = Default::default();
    while let Some(cells) = r.next(header.len())? {
        let cells = cells.clone();
        if tail {
            for (k, s) in seen.iter_mut().enumerate() {
                let v = &cells[end + k];
                match s {
                    None => *s = Some(Some(v.to_owned())),
                    Some(Some(x)) if x != v => *s = Some(None),
                    _ => {}
                }
            }
        }
        let metrics = cells
            .iter()
            .take(end)
            .skip(first_metric)
            .zip(&t.metrics)
            .map(|(c, name)| {
                if c.is_empty() {
                    Ok(f64::NAN)
                } else {
                    c.parse().map_err(|_| {
                        r.bad(format!("line {}: {name}: `{c}` is not a number", r.line()))
                    })
                }
            })
            .collect::<Result<Vec<f64>, OutputError>>()?;
        let variant = cells[0].parse().map_err(|_| {
            r.bad(format!(
                "line {}: {SWEEP_VARIANT}: `{}` is not a variant's index",
                r.line(),
                &cells[0]
            ))
        })?;
        t.rows.push(SweepRow {
            variant,
            values: cells
                .iter()
                .take(plant)
                .skip(1)
                .map(str::to_owned)
                .collect(),
            plant: cells[plant].to_owned(),
            controller: cells[plant + 1].to_owned(),
            status: cells[plant + 3].to_owned(),
            metrics,
        });
    }
    let [scenario, output, output_unit, input_unit, disturbance_unit] = seen.map(Option::flatten);
    t.about = SweepAbout {
        scenario,
        output,
        output_unit,
        input_unit,
        disturbance_unit,
    };
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Summary;
    use crate::csv::{line, run_header, sweep_header};
    use ngpc_sim::naming::Naming;

    fn read_text(text: &str) -> Table {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.csv");
        std::fs::write(&p, text).unwrap();
        read_csv(&p).unwrap()
    }

    #[test]
    fn a_swept_string_with_a_comma_keeps_its_columns() {
        let keys = ["reference.kind".to_owned(), "plant.coulomb_n".to_owned()];
        let mut text = line(sweep_header(&keys));
        let mut row = vec![
            "0",
            "\"sine, slow\"",
            "0.2",
            "engine",
            "pid, tuned",
            "pid",
            "ok",
        ];
        let metrics: Vec<String> = (0..Summary::METRICS.len()).map(|i| i.to_string()).collect();
        row.extend(metrics.iter().map(String::as_str));
        row.extend(["friction", "velocity", "m/s", "V", "N"]);
        text.push_str(&line(&row));
        let Table::Sweep(t) = read_text(&text) else {
            panic!("a sweep")
        };
        assert_eq!(t.keys, keys);
        assert_eq!(t.metrics, Summary::METRICS);
        let r = &t.rows[0];
        assert_eq!(r.values, ["\"sine, slow\"", "0.2"]);
        assert_eq!(
            (r.plant.as_str(), r.controller.as_str()),
            ("engine", "pid, tuned")
        );
        assert_eq!(r.status, "ok");
        assert_eq!(r.metrics[3], 3.0);
        assert_eq!(
            r.metrics.len(),
            Summary::METRICS.len(),
            "the tail is not a metric"
        );
        assert_eq!(t.about.scenario.as_deref(), Some("friction"));
        assert_eq!(t.about.unit("iae"), "(m/s)·s");
        assert_eq!(t.about.unit("max_abs_u"), "V");
    }

    #[test]
    fn a_run_csv_reads_back_by_the_writer_s_headings() {
        let cols = [
            Signal::Time,
            Signal::Reference,
            Signal::Error,
            Signal::DisturbanceEstimate,
            Signal::TrueLumpedDisturbance,
            Signal::UApplied,
        ];
        let mut text = line(run_header(&cols, &Naming::family(SliderOutput::Velocity)));
        text.push_str(&line([
            "model",
            "pid, tuned",
            "0",
            "1",
            "0.25",
            "",
            "0.5",
            "2",
            "my scenario",
        ]));
        let Table::Runs(fig) = read_text(&text) else {
            panic!("runs")
        };
        assert_eq!((fig.y_unit.as_str(), fig.u_unit.as_str()), ("m/s", "u"));
        assert_eq!(fig.y_name, "velocity");
        assert_eq!(
            fig.title, "my scenario",
            "the scenario's name, not the file's"
        );
        let c = &fig.runs[0];
        assert_eq!(c.label, "pid, tuned");
        assert_eq!(
            (c.t[0], c.r[0], c.y[0], c.truth[0], c.u[0]),
            (0.0, 1.0, 0.75, 0.5, 2.0)
        );
        assert!(c.estimate.is_none(), "an empty cell is no estimate");
    }

    #[test]
    fn a_run_csv_without_an_estimate_column_reads() {
        // What `ngpc run --csv` writes for a job whose controllers have no estimate (ngpc, pid).
        let cols = [
            Signal::Time,
            Signal::Reference,
            Signal::Error,
            Signal::TrueLumpedDisturbance,
            Signal::UApplied,
        ];
        let mut text = line(run_header(&cols, &Naming::family(SliderOutput::Position)));
        text.push_str(&line([
            "engine", "ngpc", "0", "0.01", "0.01", "0.5", "2", "s",
        ]));
        text.push_str(&line([
            "engine", "ngpc", "0.001", "0.01", "0.009", "0.5", "3", "s",
        ]));
        let Table::Runs(fig) = read_text(&text) else {
            panic!("runs")
        };
        let c = &fig.runs[0];
        assert_eq!(c.t, [0.0, 0.001]);
        assert_eq!(c.u, [2.0, 3.0]);
        assert!(c.estimate.is_none());
    }
}
