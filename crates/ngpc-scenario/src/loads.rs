//! `[[load]]` entries: external forces on the carriage — a step, a ramp, a sine or a table —
//! summed into one [`LoadProfile`].

use toml::Spanned;

use super::error::ScenarioError;
use super::read::{Ctx, Entries, RawTable, quoted};
use ngpc_sim::input::Num;
use ngpc_sim::plant::{Load, LoadProfile};

/// The keys of each kind of `[[load]]`.
const LOAD_KINDS: &[(&str, &[&str])] = &[
    ("step", &["kind", "time_s", "force_n"]),
    ("ramp", &["kind", "start_s", "end_s", "force_n"]),
    (
        "sine",
        &[
            "kind",
            "amplitude_n",
            "frequency_hz",
            "phase_rad",
            "start_s",
        ],
    ),
    ("table", &["kind", "time_s", "force_n"]),
];

/// The most `[[load]]` entries a scenario may have.
const MAX_LOADS: usize = 64;

/// The largest load force a scenario may give, in N.
const MAX_LOAD_N: f64 = 1e6;

/// The most points of a `table` load.
const MAX_TABLE_POINTS: usize = 100_000;

/// What a load's times and forces may be: times within the run, forces up to [`MAX_LOAD_N`].
struct Limits {
    duration_s: f64,
    time_allowed: String,
    force_allowed: String,
}

impl Limits {
    fn new(duration_s: f64) -> Self {
        Self {
            duration_s,
            time_allowed: format!("a time in s, 0 to the duration ({} s)", Num(duration_s)),
            force_allowed: format!("a force in N along the axis, |F| <= {MAX_LOAD_N}"),
        }
    }

    fn time_ok(&self, x: f64) -> bool {
        (0.0..=self.duration_s).contains(&x)
    }

    fn force_ok(x: f64) -> bool {
        x.abs() <= MAX_LOAD_N
    }

    fn time(&self, e: &Entries<'_>, k: &str, v: &Spanned<f64>) -> Result<f64, ScenarioError> {
        e.cx.num(&e.key(k), v, |x| self.time_ok(x), &self.time_allowed)
    }

    fn force(&self, e: &Entries<'_>, k: &str, v: &Spanned<f64>) -> Result<f64, ScenarioError> {
        e.cx.num(&e.key(k), v, Self::force_ok, &self.force_allowed)
    }
}

/// The `[[load]]` entries.
pub(super) fn loads(
    cx: &Ctx<'_>,
    tables: Vec<Spanned<RawTable>>,
    duration_s: f64,
) -> Result<LoadProfile, ScenarioError> {
    if tables.len() > MAX_LOADS {
        return Err(cx.err(
            cx.line(tables[MAX_LOADS].span()),
            "load",
            format!("{} entries", tables.len()),
            format!("at most {MAX_LOADS} [[load]] entries"),
        ));
    }
    loads_indexed(cx, tables.into_iter().enumerate().collect(), duration_s)
}

/// `[[load]]` entries given with their index in the file (an arm's, grouped by joint).
pub(super) fn loads_indexed(
    cx: &Ctx<'_>,
    tables: Vec<(usize, Spanned<RawTable>)>,
    duration_s: f64,
) -> Result<LoadProfile, ScenarioError> {
    let limits = Limits::new(duration_s);
    let mut parts = Vec::new();
    for (i, table) in tables {
        let e = Entries::new(cx, format!("load[{i}]"), table);
        parts.push(load(e, &limits)?);
    }
    Ok(LoadProfile { parts })
}

/// One `[[load]]` entry, with the keys of its kind only.
fn load(mut e: Entries<'_>, limits: &Limits) -> Result<Load, ScenarioError> {
    let names: Vec<&str> = LOAD_KINDS.iter().map(|k| k.0).collect();
    let kind = e
        .choice("kind", |s| names.contains(&s).then(|| s.to_owned()), &names)?
        .ok_or_else(|| {
            e.cx.err(
                e.line,
                &e.key("kind"),
                "missing",
                format!("every load needs a kind: one of {}", quoted(&names)),
            )
        })?
        .into_inner();
    let load = match kind.as_str() {
        "step" => step(&mut e, limits)?,
        "ramp" => ramp(&mut e, limits)?,
        "sine" => sine(&mut e, limits)?,
        _ => table(&mut e, limits)?,
    };
    let allowed = LOAD_KINDS
        .iter()
        .find(|k| k.0 == kind)
        .map(|k| k.1)
        .unwrap_or_default();
    e.finish(allowed, &format!("the keys of a \"{kind}\" load"))?;
    Ok(load)
}

/// A key a load of `kind` must have.
fn need(e: &mut Entries<'_>, kind: &str, k: &str) -> Result<Spanned<f64>, ScenarioError> {
    e.need_f64(k, &format!("a \"{kind}\" load needs `{k}`"))
}

fn step(e: &mut Entries<'_>, limits: &Limits) -> Result<Load, ScenarioError> {
    let t = need(e, "step", "time_s")?;
    let f = need(e, "step", "force_n")?;
    Ok(Load::Step {
        time_s: limits.time(e, "time_s", &t)?,
        force_n: limits.force(e, "force_n", &f)?,
    })
}

fn ramp(e: &mut Entries<'_>, limits: &Limits) -> Result<Load, ScenarioError> {
    let (a, b) = (need(e, "ramp", "start_s")?, need(e, "ramp", "end_s")?);
    let f = need(e, "ramp", "force_n")?;
    let start_s = limits.time(e, "start_s", &a)?;
    Ok(Load::Ramp {
        start_s,
        end_s: e.cx.num(
            &e.key("end_s"),
            &b,
            |x| x > start_s,
            &format!(
                "the ramp's end must come after its start ({} s)",
                Num(start_s)
            ),
        )?,
        force_n: limits.force(e, "force_n", &f)?,
    })
}

fn sine(e: &mut Entries<'_>, limits: &Limits) -> Result<Load, ScenarioError> {
    let cx = e.cx;
    let a = need(e, "sine", "amplitude_n")?;
    let fr = need(e, "sine", "frequency_hz")?;
    let ph = e.f64("phase_rad")?;
    let st = e.f64("start_s")?;
    let nyquist = 0.5 / cx.step_s;
    Ok(Load::Sine {
        amplitude_n: limits.force(e, "amplitude_n", &a)?,
        frequency_hz: cx.num(
            &e.key("frequency_hz"),
            &fr,
            |x| x > 0.0 && x < nyquist,
            &format!(
                "a frequency in Hz, > 0 and below half the physics rate ({} Hz): the load is \
                 sampled at each physics step",
                Num(nyquist)
            ),
        )?,
        phase_rad: cx.opt(&e.key("phase_rad"), &ph, 0.0, |_| true, "a phase in rad")?,
        start_s: cx.opt(
            &e.key("start_s"),
            &st,
            0.0,
            |x| limits.time_ok(x),
            &limits.time_allowed,
        )?,
    })
}

/// A `table` load: forces at increasing times, one per time.
fn table(e: &mut Entries<'_>, limits: &Limits) -> Result<Load, ScenarioError> {
    let cx = e.cx;
    let (tl, times) = numbers(e, "time_s")?;
    let (fl, forces) = numbers(e, "force_n")?;
    if times.len() != forces.len() {
        return Err(cx.err(
            fl,
            &e.key("force_n"),
            format!("{} values", forces.len()),
            format!("one force per time: time_s has {}", times.len()),
        ));
    }
    if let Some(w) = times
        .windows(2)
        .position(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(cx.err(
            tl,
            &e.key("time_s"),
            format!("{} then {}", Num(times[w]), Num(times[w + 1])),
            "the times must increase",
        ));
    }
    if let Some(t) = times
        .iter()
        .find(|t| !(t.is_finite() && limits.time_ok(**t)))
    {
        return Err(cx.err(
            tl,
            &e.key("time_s"),
            Num(*t).to_string(),
            &limits.time_allowed,
        ));
    }
    if let Some(f) = forces
        .iter()
        .find(|f| !(f.is_finite() && Limits::force_ok(**f)))
    {
        return Err(cx.err(
            fl,
            &e.key("force_n"),
            Num(*f).to_string(),
            &limits.force_allowed,
        ));
    }
    Ok(Load::Table {
        times_s: times,
        forces_n: forces,
    })
}

/// A `table` load's array `k`, with its line: 1 to [`MAX_TABLE_POINTS`] numbers.
fn numbers(e: &mut Entries<'_>, k: &str) -> Result<(usize, Vec<f64>), ScenarioError> {
    let cx = e.cx;
    let v = e.map.remove(k).ok_or_else(|| {
        cx.err(
            e.line,
            &e.key(k),
            "missing",
            format!("a \"table\" load needs `{k}` = [ ... ]"),
        )
    })?;
    let line = cx.line(v.span());
    let xs: Option<Vec<f64>> = v.get_ref().as_array().and_then(|a| {
        a.iter()
            .map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
            .collect()
    });
    match xs {
        Some(xs) if !xs.is_empty() && xs.len() <= MAX_TABLE_POINTS => Ok((line, xs)),
        _ => Err(cx.err(
            line,
            &e.key(k),
            v.get_ref().type_str(),
            format!("an array of 1 to {MAX_TABLE_POINTS} numbers"),
        )),
    }
}
