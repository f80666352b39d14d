//! `[[controller]]` tables: the kind, the keys every kind has (label, order, horizon), the
//! kind's own keys as its row of [`KindKeys`] lists them, anti-windup, and a trial build for
//! the nominal model.

use toml::Spanned;

use super::error::ScenarioError;
use super::read::{Ctx, Entries, RawTable, quoted};
use ngpc_core::model::{MAX_STATE, ModelSpec};
use ngpc_sim::control::gains::MAX_CONTROL_ORDER;
use ngpc_sim::control::{
    AntiWindup, BuildError, ControlError, ControllerKind, ControllerSpec, GainError, KindKeys, Law,
    PidGains, Start, Tuning, build_controller,
};

/// Maximum number of controllers in one scenario.
pub const MAX_CONTROLLERS: usize = 16;

/// `[[controller]]` tables: the kind, its own keys, and a build for the nominal model.
pub(super) fn controllers(
    cx: &Ctx<'_>,
    tables: Spanned<Vec<Spanned<RawTable>>>,
    nominal: &ModelSpec,
) -> Result<Vec<ControllerSpec>, ScenarioError> {
    let line = cx.line(tables.span());
    let tables = tables.into_inner();
    if tables.is_empty() || tables.len() > MAX_CONTROLLERS {
        return Err(cx.err(
            line,
            "controller",
            format!("{} entries", tables.len()),
            format!("give 1 to {MAX_CONTROLLERS} [[controller]] tables"),
        ));
    }
    // G2 where the model runs (its nominal state), whose sign p0 must have.
    let m = nominal.slider();
    let mut x = [0.0; MAX_STATE];
    m.nominal_state(&mut x[..m.state_dim()]);
    let g2 = m.disturbance_gain(&x[..m.state_dim()]);
    let mut out: Vec<ControllerSpec> = Vec::new();
    for (idx, table) in tables.into_iter().enumerate() {
        let e = Entries::new(cx, format!("controller[{idx}]"), table);
        let spec = controller(e, nominal, g2, &out)?;
        out.push(spec);
    }
    Ok(out)
}

/// One `[[controller]]` table; `earlier` are the ones before it (whose labels it may not
/// repeat), `g2` the nominal model's disturbance gain (whose sign p0 must have).
fn controller(
    mut e: Entries<'_>,
    nominal: &ModelSpec,
    g2: f64,
    earlier: &[ControllerSpec],
) -> Result<ControllerSpec, ScenarioError> {
    let cx = e.cx;
    // Where a build error is told: the line of the key it is about (taken below).
    let lines: Vec<(&str, Option<usize>)> = ["order", "horizon_s", "p0"]
        .into_iter()
        .map(|k| (k, e.line_of(k)))
        .collect();
    let kind_v = kind(&mut e)?;
    let kind = *kind_v.get_ref();
    let row = KindKeys::of(kind);
    let order = e
        .int_in(
            "order",
            0..=MAX_CONTROL_ORDER as i64,
            &format!("the control order r must be an integer from 0 to {MAX_CONTROL_ORDER}"),
        )?
        .map_or(KindKeys::DEFAULT_ORDER, |r| r as usize);
    let horizon_s = e.opt_num(
        "horizon_s",
        KindKeys::DEFAULT_HORIZON_S,
        |x| x > 0.0,
        "the predictive time T must be > 0 s",
    )?;
    let label = label(&mut e, kind, cx.line(kind_v.span()), earlier)?;
    refuse_gains(&e, row)?;
    // The observer's rate p0·G2 a p0 example gives: twice the design's natural rate
    // k0^(1/ρ) (the geometric mean of the error polynomial's pole magnitudes), as the paper's
    // p0 = 20 on the slider (G2 = 1/m = 1, k0 = 280/3, ρ = 2: 2·9.66).
    let rho = nominal.slider().relative_degree();
    let design_rate = ngpc_sim::control::Gains::new(rho, order, horizon_s)
        .ok()
        .and_then(|g| g.k.first().map(|k0| k0.abs().powf(1.0 / rho as f64)))
        .filter(|w| w.is_finite() && *w > 0.0);
    let tuning = tuning(&mut e, row, g2, design_rate)?;
    if tuning.gains.is_some() {
        refuse_tuning_keys(&e, &lines)?;
    }
    let law = Law::new(kind, tuning);
    refuse_anti_windup(&e, row)?;
    let anti_windup = anti_windup(&mut e, horizon_s)?;
    let kind_key = e.key("kind");
    e.finish(row.keys, &format!("the keys of kind \"{kind}\""))?;
    let spec = ControllerSpec {
        label,
        order,
        horizon_s,
        law,
        anti_windup,
    };
    // Build it once now, so gain and model errors surface here with the key they are about:
    // the order, the horizon or p0 at its line (the kind's line when it is the default), the
    // kind where the model does not fit it.
    if let Err(err) = build_controller(&spec, nominal) {
        let kind_line = cx.line(kind_v.span());
        let allowed = format!("for the nominal model \"{}\": {err}", nominal.kind());
        let (line, key, value) = match key_of(&err) {
            "kind" => (kind_line, kind_key, format!("\"{kind}\"")),
            k => {
                let value = match k {
                    "order" => spec.order.to_string(),
                    "horizon_s" => ngpc_sim::input::Num(spec.horizon_s).to_string(),
                    _ => ngpc_sim::input::Num(spec.law.p0().unwrap_or(f64::NAN)).to_string(),
                };
                match lines.iter().find(|(n, _)| *n == k).and_then(|(_, l)| *l) {
                    Some(line) => (line, sibling_key(&kind_key, k), value),
                    None => (
                        kind_line,
                        sibling_key(&kind_key, k),
                        format!("{value} (the default)"),
                    ),
                }
            }
        };
        return Err(cx.err(line, &key, value, allowed));
    }
    Ok(spec)
}

/// `controller[i].k` from `controller[i].kind`.
fn sibling_key(kind_key: &str, k: &str) -> String {
    match kind_key.strip_suffix("kind") {
        Some(prefix) => format!("{prefix}{k}"),
        None => k.to_owned(),
    }
}

/// The key a build error is about: the control order (its error polynomial), the predictive
/// time (its numerics), the observer constant, or else the kind (the model does not fit it).
fn key_of(err: &BuildError) -> &'static str {
    match err {
        BuildError::Gains(GainError::ControlOrder { .. } | GainError::NotHurwitz { .. }) => "order",
        BuildError::Gains(GainError::Horizon { .. } | GainError::Numerics { .. }) => "horizon_s",
        BuildError::Control(c) => match **c {
            ControlError::NotHurwitz { .. } | ControlError::GainSet { .. } => "order",
            ControlError::ObserverGain { .. } => "p0",
            _ => "kind",
        },
        _ => "kind",
    }
}

/// `kind`, which every controller needs.
fn kind(e: &mut Entries<'_>) -> Result<Spanned<ControllerKind>, ScenarioError> {
    let names: Vec<&str> = ControllerKind::ALL.iter().map(|k| k.name()).collect();
    match e.choice("kind", ControllerKind::from_name, &names)? {
        Some(k) => Ok(k),
        None => Err(e.cx.err(
            e.line,
            &e.key("kind"),
            "missing",
            format!("every controller needs a kind: one of {}", quoted(&names)),
        )),
    }
}

/// `label` (the kind's name unless given): an entity path part, distinct from the earlier
/// ones; an error is at its line, or the kind's (`kind_line`) when it is not given.
fn label(
    e: &mut Entries<'_>,
    kind: ControllerKind,
    kind_line: usize,
    earlier: &[ControllerSpec],
) -> Result<String, ScenarioError> {
    let label_v = e.string("label")?;
    let line = label_v.as_ref().map_or(kind_line, |l| e.cx.line(l.span()));
    let label = label_v.map_or_else(|| kind.name().to_owned(), Spanned::into_inner);
    let refuse = |allowed: &str| {
        e.cx.err(line, &e.key("label"), format!("{label:?}"), allowed)
    };
    if label.is_empty()
        || label.len() > 64
        || !label
            .chars()
            .all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_')
    {
        return Err(refuse(
            "1 to 64 letters, digits, '-' and '_' (it is an entity path part)",
        ));
    }
    if earlier.iter().any(|o| o.label == label) {
        return Err(refuse(
            "each controller needs a distinct label (set `label` to tell two of one kind apart)",
        ));
    }
    Ok(label)
}

/// Given PID gains on another kind are named as such, before the generic unknown-key check.
fn refuse_gains(e: &Entries<'_>, row: &KindKeys) -> Result<(), ScenarioError> {
    for k in ["kp", "ki", "kd"] {
        if !row.takes(k)
            && let Some(line) = e.line_of(k)
        {
            let owner = KindKeys::all()
                .iter()
                .find(|r| r.takes(k))
                .map_or("", |r| r.kind.name());
            return Err(e.cx.err(
                line,
                &e.key(k),
                "given",
                format!(
                    "kp, ki, kd are for kind = \"{owner}\", not \"{}\"",
                    row.kind
                ),
            ));
        }
    }
    Ok(())
}

/// `, e.g. p0 = …` for a model whose disturbance gain is `g2`: the sign of G2 and the size that
/// puts the observer's rate p0·G2 at twice the design's natural rate (nothing when G2 is 0 or
/// not finite: no p0 is right then).
fn p0_example(g2: f64, design_rate: Option<f64>) -> String {
    if !(g2.is_finite() && g2 != 0.0) {
        return String::new();
    }
    let rate = 2.0 * design_rate.unwrap_or(10.0);
    let p0 = ngpc_sim::input::floor_sig(rate / g2.abs(), 2).copysign(g2);
    format!(
        ", e.g. p0 = {} (an observer rate p0·G2 = {} 1/s, twice the design's k0^(1/rho))",
        ngpc_sim::input::Num(p0),
        ngpc_sim::input::Num(p0 * g2)
    )
}

/// The kind's own keys: `disturbance_n`, `p0`, `start`, or the given gains `kp`, `ki`, `kd`.
fn tuning(
    e: &mut Entries<'_>,
    row: &KindKeys,
    g2: f64,
    design_rate: Option<f64>,
) -> Result<Tuning, ScenarioError> {
    let mut t: Tuning = row.default_tuning();
    if row.takes("disturbance_n") {
        t.disturbance_n = e.opt_num("disturbance_n", 0.0, |_| true, "any finite force in N")?;
    }
    if row.takes("p0") {
        let allowed = format!(
            "p0 must be non-zero with the sign of G2 = {} (Lemma 1: the estimate converges at \
             the rate p0·G2 > 0){}",
            ngpc_sim::input::Num(g2),
            p0_example(g2, design_rate)
        );
        t.p0 = e.opt_num(
            "p0",
            KindKeys::DEFAULT_P0,
            |x| x * g2.signum() > 0.0,
            &allowed,
        )?;
    }
    if row.takes("start") {
        let rules = [("bumpless", Start::Bumpless), ("paper", Start::Paper)];
        if let Some(s) = e.named("start", &rules)? {
            t.start = s.into_inner();
        }
    }
    if row.takes("kp") {
        t.gains = given_gains(e)?;
    }
    Ok(t)
}

/// With given gains `kp`, `ki`, `kd` the `pid` uses them alone: `order`, `horizon_s` and `p0`
/// (what the pole-matched tuning is made from) would be ignored, so they are refused at their
/// line (`lines`: where each was, taken before the table was read).
fn refuse_tuning_keys(
    e: &Entries<'_>,
    lines: &[(&str, Option<usize>)],
) -> Result<(), ScenarioError> {
    for (k, line) in lines {
        if let Some(line) = *line {
            return Err(e.cx.err(
                line,
                &e.key(k),
                "given",
                "with kp, ki, kd given the pid uses those gains alone: order, horizon_s and p0 \
                 are for its pole-matched tuning (without kp, ki, kd); remove it, or the gains",
            ));
        }
    }
    Ok(())
}

/// `kp`, `ki`, `kd`: all three, or none for the pole-matched tuning.
fn given_gains(e: &mut Entries<'_>) -> Result<Option<PidGains>, ScenarioError> {
    let cx = e.cx;
    let (kp, ki, kd) = (e.f64("kp")?, e.f64("ki")?, e.f64("kd")?);
    match (&kp, &ki, &kd) {
        (None, None, None) => Ok(None),
        (Some(kp), Some(ki), Some(kd)) => Ok(Some(PidGains {
            kp: cx.num(&e.key("kp"), kp, |_| true, "finite")?,
            ki: cx.num(&e.key("ki"), ki, |_| true, "finite")?,
            kd: cx.num(&e.key("kd"), kd, |_| true, "finite")?,
        })),
        _ => {
            let span = kp
                .as_ref()
                .or(ki.as_ref())
                .or(kd.as_ref())
                .map(|v| v.span())
                .expect("one is given");
            Err(cx.err(
                cx.line(span),
                &e.key("kp/ki/kd"),
                "partly given",
                "give all three of kp, ki, kd, or none (pole-matched tuning)",
            ))
        }
    }
}

/// Anti-windup keys on a kind that is not an integral form, named as such.
fn refuse_anti_windup(e: &Entries<'_>, row: &KindKeys) -> Result<(), ScenarioError> {
    let Some(why) = row.no_anti_windup else {
        return Ok(());
    };
    let Some(line) = e.line_of("anti_windup").or(e.line_of("tracking_time_s")) else {
        return Ok(());
    };
    let integral: Vec<&str> = KindKeys::all()
        .iter()
        .filter(|r| r.no_anti_windup.is_none())
        .map(|r| r.kind.name())
        .collect();
    Err(e.cx.err(
        line,
        &e.key("anti_windup"),
        "given",
        format!(
            "anti-windup is for the integral forms ({}); \"{}\" {why}",
            integral.join(", "),
            row.kind
        ),
    ))
}

/// `anti_windup` (none unless given) and the back-calculation's `tracking_time_s` (default
/// 0.1·horizon_s, at least the control period).
fn anti_windup(e: &mut Entries<'_>, horizon_s: f64) -> Result<AntiWindup, ScenarioError> {
    let cx = e.cx;
    let mode = e.choice(
        "anti_windup",
        |s| AntiWindup::NAMES.contains(&s).then_some(s.to_owned()),
        &AntiWindup::NAMES,
    )?;
    let tracking = e.f64("tracking_time_s")?;
    let period = cx.period_s;
    match mode.as_ref().map(|v| v.get_ref().as_str()) {
        Some("back-calculation") => Ok(AntiWindup::BackCalculation {
            tracking_time_s: cx.opt(
                &e.key("tracking_time_s"),
                &tracking,
                (0.1 * horizon_s).max(period),
                |x| x >= period,
                &format!(
                    "the tracking time T_t must be at least the control period ({} s) for the \
                     sampled back-calculation to be stable (default 0.1·horizon_s)",
                    ngpc_sim::input::Num(period)
                ),
            )?,
        }),
        other => {
            if let Some(v) = &tracking {
                return Err(cx.bad(
                    &e.key("tracking_time_s"),
                    v,
                    "tracking_time_s is the back-calculation's: set anti_windup = \"back-calculation\"",
                ));
            }
            Ok(match other {
                Some("conditional") => AntiWindup::Conditional,
                _ => AntiWindup::None,
            })
        }
    }
}
