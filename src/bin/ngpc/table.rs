//! The summary table `ngpc run` and `ngpc compare` print.

use std::fmt::Write as _;

use ngpc_testbed::input::{Num, Sig};
use ngpc_testbed::run::{Status, Summary};
use ngpc_testbed::scenario::Scenario;

/// `v` to the tables' significant digits, or `-` when the metric is undefined (no overshoot,
/// never settled).
fn opt(v: Option<f64>) -> String {
    match v {
        Some(x) => Sig::new(x).to_string(),
        None => "-".into(),
    }
}

/// The run header and one line per summary row; `duration_s` is the simulated time asked for.
pub fn runs(sc: &Scenario, duration_s: f64, rows: &[Summary]) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "scenario {} ({}), {} s, physics step {} s, control period {} s",
        sc.name,
        sc.source.display(),
        Num(duration_s),
        Num(sc.step_s),
        Num(sc.period_s())
    );
    // A family's output is x or v; a formula model's has its state's name and `units`.
    let first = rows.first();
    let unit = first.map_or("m", |r| r.output_unit.as_str());
    let y = match first.map(|r| r.output.as_str()) {
        None | Some("position") => "x",
        Some("velocity") => "v",
        Some(name) => name,
    };
    let with = |name: &str, unit: &str| {
        if unit.is_empty() {
            name.to_owned()
        } else {
            format!("{name} [{unit}]")
        }
    };
    let b_unit = first.map_or("N", |r| r.disturbance_unit.as_str());
    let u_name = match first.map_or("u", |r| r.input_unit.as_str()) {
        "u" => "max|u|".to_owned(),
        u => with("max|u|", u),
    };
    // The controller column fits the longest label; the time in saturation shows where any
    // run's effort was cut.
    let w = rows
        .iter()
        .map(|r| r.controller.len())
        .max()
        .unwrap_or(0)
        .max(16);
    let saturated = rows
        .iter()
        .any(|r| r.metrics.as_ref().is_some_and(|m| m.saturated_time_s > 0.0));
    // With ρ_d < ρ an integral form's estimate is not b in b_true's frame: its own column.
    let eq_kinds: Vec<&str> = sc
        .equivalent_estimate_kinds()
        .iter()
        .map(|k| k.name())
        .collect();
    let equivalent = |r: &Summary| eq_kinds.contains(&r.kind.as_str());
    let eq_col = rows.iter().any(equivalent);
    if eq_col {
        let (rho, rho_d) = (sc.relative_degrees().0, sc.effective_disturbance_rho());
        let _ = writeln!(
            o,
            "rho_d = {} < rho = {rho}: b_hat and b_true are b as it enters y^(rho) (the \
             observer's estimate); b_eq is an integral form's estimate (eq. 29), the equivalent \
             input disturbance its integral holds, in the same unit but not b_true's frame",
            rho_d.unwrap_or(0)
        );
    }
    let heads = [
        with(&format!("final {y}"), unit),
        with("ss |e|", unit),
        with("peak", unit),
        "overshoot%".to_owned(),
        "settle [s]".to_owned(),
        with(
            "IAE",
            &if unit.is_empty() {
                String::new()
            } else {
                format!("{unit}*s")
            },
        ),
        u_name,
        with("b_hat", b_unit),
        with("b_true", b_unit),
    ];
    // Each column as wide as its heading where a model's names and units make it longer than
    // the default (`final theta [rad]`), so that every value ends under its heading's end.
    let ws: [usize; 9] = std::array::from_fn(|i| COLUMN_WIDTHS[i].max(heads[i].chars().count()));
    let mut line = format!("{:<7} {:<w$}", "plant", "controller");
    for (h, cw) in heads.iter().zip(ws) {
        line += &format!(" {h:>cw$}");
    }
    if eq_col {
        line += &format!(" {:>10}", with("b_eq", b_unit));
    }
    if saturated {
        line += "    sat [s]";
    }
    let _ = writeln!(o, "{line}");
    for r in rows {
        row(&mut o, r, (w, ws), saturated, eq_col.then(|| equivalent(r)));
    }
    o
}

/// The value columns' widths when their headings are no longer (final y, ss |e|, peak,
/// overshoot%, settle, IAE, max|u|, b_hat, b_true).
const COLUMN_WIDTHS: [usize; 9] = [12, 12, 10, 10, 10, 11, 9, 10, 10];

/// One summary row, `w` wide in the controller column; a run without metrics shows its status
/// and reason instead. `equivalent`: with a `b_eq` column, whether this row's estimate goes
/// there (not under `b_hat`).
fn row(
    o: &mut String,
    r: &Summary,
    (w, ws): (usize, [usize; 9]),
    saturated: bool,
    equivalent: Option<bool>,
) {
    let Some(m) = &r.metrics else {
        let _ = writeln!(
            o,
            "{:<7} {:<w$} {}: {}",
            r.plant.name(),
            r.controller,
            r.status.name(),
            r.reason.as_deref().unwrap_or("")
        );
        return;
    };
    let cells = [
        Sig::new(m.final_output).to_string(),
        Sig::new(m.steady_state_error).to_string(),
        Sig::new(m.peak_output).to_string(),
        opt(m.overshoot_pct),
        opt(m.settling_time_s),
        Sig::new(m.iae).to_string(),
        Sig::new(m.max_abs_u).to_string(),
        opt(m
            .final_disturbance_estimate_n
            .filter(|_| equivalent != Some(true))),
        opt(r.final_true_disturbance_n),
    ];
    let mut values = String::new();
    for (c, cw) in cells.iter().zip(ws) {
        values += &format!(" {c:>cw$}");
    }
    let _ = writeln!(
        o,
        "{:<7} {:<w$}{values}{}{}{}",
        r.plant.name(),
        r.controller,
        match equivalent {
            Some(true) => format!(" {:>10}", opt(m.final_disturbance_estimate_n)),
            Some(false) => format!(" {:>10}", "-"),
            None => String::new(),
        },
        if saturated {
            format!(" {:>10}", Sig::new(m.saturated_time_s))
        } else {
            String::new()
        },
        match r.status {
            // The time as the run's ticks reach it, not its sum's last digits.
            Status::Interrupted => format!(
                "  (interrupted at t = {} s)",
                Num(ngpc_testbed::numbers::round_sig(r.sim_time_s, 12))
            ),
            _ => String::new(),
        }
    );
}
