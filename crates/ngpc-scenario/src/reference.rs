//! `[reference]`: a step, a smooth step or a sine for the model's output, in m for a position
//! and m/s for a velocity.

use toml::Spanned;

use super::error::ScenarioError;
use super::read::{Ctx, Entries, RawTable, quoted};
use ngpc_core::model::SliderOutput;
use ngpc_core::reference::Reference;
use ngpc_sim::input::Num;
use ngpc_sim::plant::urdf::SliderSpec;

/// The kinds of reference and the keys each has beside `kind`, its amplitude and its initial
/// value.
const REFERENCE_KINDS: [(&str, &[&str]); 3] = [
    ("step", &["time_s"]),
    ("smooth-step", &["time_s", "duration_s"]),
    ("sine", &["frequency_hz", "phase_rad"]),
];

/// The largest amplitude and initial value, in the output's unit.
const LIMIT: f64 = 1.0;

/// `[reference]`, for the model's output (keys in m for a position, m/s for a velocity), with
/// the keys of its kind only, at levels the plant `slider` can reach.
pub(super) fn reference(
    cx: &Ctx<'_>,
    table: Spanned<RawTable>,
    output: SliderOutput,
    slider: &SliderSpec,
    own_unit: Option<&str>,
) -> Result<Reference, ScenarioError> {
    let mut e = Entries::new(cx, "reference", table);
    let kinds: Vec<&str> = REFERENCE_KINDS.iter().map(|k| k.0).collect();
    let kind_v = e
        .choice("kind", |s| kinds.iter().find(|k| **k == s).copied(), &kinds)?
        .ok_or_else(|| {
            cx.err(
                e.line,
                "reference.kind",
                "missing",
                format!("the reference needs a kind: one of {}", quoted(&kinds)),
            )
        })?;
    let kind = *kind_v.get_ref();
    let kind_line = cx.line(kind_v.span());
    let (amp, init) = level_keys(&e, output)?;
    let aliases = own_unit.and_then(|u| unit_keys(u, (amp, init)));
    // A formula model's output in its own unit: `amplitude_<unit>` / `initial_<unit>` beside
    // the slider's names (one of each pair).
    let (amp, init): (&str, &str) = match &aliases {
        Some((a, i)) => (
            pick(&e, amp, a)?,
            if e.map.contains_key(i.as_str()) {
                i.as_str()
            } else {
                init
            },
        ),
        None => (amp, init),
    };
    if let Some((_, i)) = &aliases
        && init == i.as_str()
        && e.map.contains_key(level_keys(&e, output)?.1)
    {
        return Err(both(&e, level_keys(&e, output)?.1, i));
    }
    let unit = own_unit.unwrap_or(output.unit());
    let within = format!("within ±{LIMIT} {unit}");
    let Some(amp_v) = e.f64(amp)? else {
        let mut allowed = vec![amp.to_owned()];
        allowed.extend(aliases.iter().map(|(a, _)| a.clone()));
        let allowed = allowed.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>();
        // A level key in another unit is named, with the keys this output takes.
        if let Some((k, v)) = e
            .map
            .iter()
            .filter(|(k, _)| k.starts_with("amplitude_"))
            .min_by_key(|(_, v)| v.span().start)
        {
            return Err(cx.err(
                cx.line(v.span()),
                &e.key(k),
                v.get_ref().to_string(),
                format!(
                    "not a key of the reference: the output is in {unit}, so its amplitude is \
                     {}",
                    allowed.join(" or ")
                ),
            ));
        }
        return Err(cx.err(
            kind_line,
            &e.key(amp),
            "missing",
            format!(
                "the reference needs its amplitude in {unit} ({})",
                allowed.join(" or ")
            ),
        ));
    };
    let amplitude = cx.num(
        &e.key(amp),
        &amp_v,
        |x| x.abs() <= LIMIT,
        &format!("the amplitude must be {within}"),
    )?;
    let init_v = e.f64(init)?;
    let initial = cx.opt(&e.key(init), &init_v, 0.0, |x| x.abs() <= LIMIT, &within)?;
    let in_run = format!(
        "from 0 s to before the end of the run (timing.duration_s = {} s)",
        Num(cx.duration_s)
    );
    let reference = match kind {
        "step" => Reference::Step {
            amplitude,
            time_s: e.opt_num(
                "time_s",
                0.0,
                |x| (0.0..cx.duration_s).contains(&x),
                &format!("the step time must be {in_run}"),
            )?,
            initial,
        },
        "smooth-step" => smooth_step(&mut e, amplitude, initial, kind_line)?,
        _ => sine(&mut e, amplitude, initial)?,
    };
    let mut keys = vec!["kind", amp, init];
    keys.extend(
        REFERENCE_KINDS
            .iter()
            .find(|k| k.0 == kind)
            .map_or(&[][..], |k| k.1),
    );
    let lines = Levels {
        amplitude: (e.key(amp), cx.line(amp_v.span()), amplitude),
        initial: (
            e.key(init),
            init_v.as_ref().map_or(kind_line, |v| cx.line(v.span())),
        ),
    };
    e.finish(&keys, &format!("the keys of a \"{kind}\" reference"))?;
    reach(cx, &reference, output, slider, &lines)?;
    Ok(reference)
}

/// The dotted keys of the reference's levels with their lines (the kind's line where the
/// initial value is not given), and the amplitude.
struct Levels {
    amplitude: (String, usize, f64),
    initial: (String, usize),
}

/// The levels the reference asks for during the run must be ones the plant can reach: a
/// position within the joint's travel (its `<limit>`: end stops on both plants), a velocity
/// within the joint's velocity limit (beyond it the actuator's force is cut).
fn reach(
    cx: &Ctx<'_>,
    r: &Reference,
    output: SliderOutput,
    slider: &SliderSpec,
    lines: &Levels,
) -> Result<(), ScenarioError> {
    let (lo, hi, what) = match output {
        SliderOutput::Position => (
            slider.lower_m,
            slider.upper_m,
            format!(
                "the joint's travel [{}, {}] m (its <limit>)",
                Num(slider.lower_m),
                Num(slider.upper_m)
            ),
        ),
        SliderOutput::Velocity => {
            let v = slider.velocity_limit_m_s;
            (
                -v,
                v,
                format!(
                    "the joint's velocity limit ±{} m/s (its <limit velocity>; the actuator's \
                     force is cut beyond it)",
                    Num(v)
                ),
            )
        }
    };
    let inside = |x: f64| x >= lo && x <= hi;
    // The initial level is asked for before a step's time, throughout a smooth step's
    // transition and as a sine's centre; the final level (or the sine's peaks) after.
    let (initial, asked_first, finals) = match *r {
        Reference::Step {
            amplitude,
            time_s,
            initial,
        } => (initial, time_s > 0.0, [initial + amplitude; 2]),
        Reference::SmoothStep {
            amplitude, initial, ..
        } => (initial, true, [initial + amplitude; 2]),
        Reference::Sine {
            amplitude, offset, ..
        } => (
            offset,
            true,
            [offset - amplitude.abs(), offset + amplitude.abs()],
        ),
    };
    let unit = output.unit();
    if asked_first && !inside(initial) {
        let (key, line) = &lines.initial;
        return Err(cx.err(
            *line,
            key,
            Num(initial).to_string(),
            format!("the initial level must lie within {what}"),
        ));
    }
    if let Some(x) = finals.iter().find(|x| !inside(**x)) {
        let (key, line, amplitude) = &lines.amplitude;
        return Err(cx.err(
            *line,
            key,
            Num(*amplitude).to_string(),
            format!("the reference reaches {} {unit}, outside {what}", Num(*x)),
        ));
    }
    Ok(())
}

/// The keys of the amplitude and the initial value in the output's unit; those in the other
/// unit are refused, naming the right ones.
fn level_keys(
    e: &Entries<'_>,
    output: SliderOutput,
) -> Result<(&'static str, &'static str), ScenarioError> {
    let (amp, init, other_amp, other_init) = match output {
        SliderOutput::Position => ("amplitude_m", "initial_m", "amplitude_m_s", "initial_m_s"),
        SliderOutput::Velocity => ("amplitude_m_s", "initial_m_s", "amplitude_m", "initial_m"),
    };
    for k in [other_amp, other_init] {
        if let Some(v) = e.map.get(k) {
            return Err(e.cx.err(
                e.cx.line(v.span()),
                &e.key(k),
                v.get_ref().to_string(),
                format!(
                    "the model's output is the {} in {}: write {amp} and {init}",
                    output.name(),
                    output.unit()
                ),
            ));
        }
    }
    Ok((amp, init))
}

/// The level keys in a formula model's own output unit (`rad` → `amplitude_rad`,
/// `initial_rad`; `m/s` → `amplitude_m_s`), when they differ from the slider's `names`.
fn unit_keys(unit: &str, names: (&str, &str)) -> Option<(String, String)> {
    let mut suffix = String::new();
    for c in unit.chars() {
        if c.is_ascii_alphanumeric() {
            suffix.push(c);
        } else if !suffix.ends_with('_') && !suffix.is_empty() {
            suffix.push('_');
        }
    }
    let suffix = suffix.trim_end_matches('_');
    if suffix.is_empty() {
        return None;
    }
    let (a, i) = (format!("amplitude_{suffix}"), format!("initial_{suffix}"));
    (a != names.0).then_some((a, i))
}

/// The amplitude key given: the slider's `canonical` or the output unit's `alias`, not both.
fn pick<'k>(e: &Entries<'_>, canonical: &'k str, alias: &'k str) -> Result<&'k str, ScenarioError> {
    match (e.map.contains_key(canonical), e.map.contains_key(alias)) {
        (true, true) => Err(both(e, canonical, alias)),
        (false, true) => Ok(alias),
        _ => Ok(canonical),
    }
}

fn both(e: &Entries<'_>, canonical: &str, alias: &str) -> ScenarioError {
    let v = &e.map[alias];
    e.cx.err(
        e.cx.line(v.span()),
        &e.key(alias),
        v.get_ref().to_string(),
        format!("`{canonical}` is given too: they name one level, give one of them"),
    )
}

/// A smooth step's start (`time_s`) and the `duration_s` it needs (missing: at the kind's
/// line).
fn smooth_step(
    e: &mut Entries<'_>,
    amplitude: f64,
    initial: f64,
    kind_line: usize,
) -> Result<Reference, ScenarioError> {
    let cx = e.cx;
    // Both are read before either is checked: a wrong type is reported before a bad value.
    let t = e.f64("time_s")?;
    let d = e.f64("duration_s")?;
    let start_s = cx.opt(
        "reference.time_s",
        &t,
        0.0,
        |x| (0.0..cx.duration_s).contains(&x),
        &format!(
            "the start time must be from 0 s to before the end of the run (timing.duration_s = \
             {} s)",
            Num(cx.duration_s)
        ),
    )?;
    let Some(d) = d else {
        return Err(cx.err(
            kind_line,
            "reference.duration_s",
            "missing",
            "a smooth-step needs duration_s > 0",
        ));
    };
    let duration_s = cx.num(
        "reference.duration_s",
        &d,
        |x| x > 0.0,
        "the transition must last > 0 s",
    )?;
    Ok(Reference::SmoothStep {
        amplitude,
        start_s,
        duration_s,
        initial,
    })
}

/// A sine's `frequency_hz` (default 1), below the Nyquist frequency of the control rate (the
/// controller sees the reference at its ticks: a faster sine aliases), and `phase_rad`
/// (default 0), about the initial value.
fn sine(e: &mut Entries<'_>, amplitude: f64, initial: f64) -> Result<Reference, ScenarioError> {
    let cx = e.cx;
    // Both are read before either is checked: a wrong type is reported before a bad value.
    let f = e.f64("frequency_hz")?;
    let ph = e.f64("phase_rad")?;
    let nyquist = cx.control_nyquist_hz();
    Ok(Reference::Sine {
        amplitude,
        frequency_hz: cx.opt(
            "reference.frequency_hz",
            &f,
            1.0,
            |x| x >= 0.0 && x < nyquist,
            &format!(
                "the frequency must be >= 0 Hz and below half the control rate ({} Hz): the \
                 controller samples the reference at its ticks",
                Num(nyquist)
            ),
        )?,
        phase_rad: cx.opt("reference.phase_rad", &ph, 0.0, |_| true, "finite")?,
        offset: initial,
    })
}
