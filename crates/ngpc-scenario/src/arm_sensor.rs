//! `[sensor.<joint>]` of an arm scenario: what the controller sees of each joint — an encoder,
//! noise, biases, the velocity's source and a delay — in the joint's own units (rad for a
//! revolute or continuous joint, m for a prismatic one). `[sensor.all]` is the sensor of every
//! joint without a table of its own. The model is the slider's (`ngpc_sim::sensor`), one per
//! joint, each joint's noise from its own generator seeded by the scenario's `seed`.
//!
//! ```toml
//! [sensor.shoulder]
//! counts_per_rev = 4096          # an encoder: 4096 counts a revolution (revolute joints)
//! velocity = "backward-difference"
//!
//! [sensor.quill]
//! counts_per_m = 1e5             # 10 µm counts (prismatic joints)
//! position_std = 2e-6            # noise, m
//! delay_ticks = 1
//! ```

use std::collections::BTreeMap;

use toml::Spanned;

use super::error::ScenarioError;
use super::read::{Ctx, Entries, RawTable, quoted};
use super::sensor::{delay_ticks, velocity_source};
use ngpc_core::rigid::JointKind;
use ngpc_sim::input::Num;
use ngpc_sim::plant::ArmSpec;
use ngpc_sim::sensor::{SensorSpec, VelocitySource};

/// The keys of a joint's sensor table.
const KEYS: &[&str] = &[
    "counts_per_rev",
    "counts_per_m",
    "position_std",
    "position_bias",
    "velocity",
    "velocity_cutoff_hz",
    "velocity_std",
    "velocity_bias",
    "delay_ticks",
];

/// The table naming every joint without one of its own.
pub const ALL_JOINTS: &str = "all";

/// The finest encoder, in counts per rad or per m (as the slider's: an exact count number).
const MAX_COUNTS: f64 = 1e12;

/// Each joint's sensor (ideal where none is written), from the `[sensor.*]` tables.
pub(super) fn read_sensors(
    cx: &Ctx<'_>,
    tables: BTreeMap<Spanned<String>, Spanned<RawTable>>,
    spec: &ArmSpec,
) -> Result<Vec<SensorSpec>, ScenarioError> {
    let names: Vec<&str> = spec.joints.iter().map(|j| j.name.as_str()).collect();
    let mut own: Vec<Option<SensorSpec>> = vec![None; names.len()];
    let mut all = None;
    for (name, table) in tables {
        let joint = names.iter().position(|n| *n == name.get_ref());
        match joint {
            Some(i) => {
                own[i] = Some(read_one(cx, name.get_ref(), spec.joints[i].kind, table)?);
            }
            None if name.get_ref() == ALL_JOINTS => {
                all = Some(table);
            }
            None => {
                return Err(cx.err(
                    cx.line(name.span()),
                    &format!("sensor.{}", name.get_ref()),
                    "a table",
                    format!(
                        "a sensor per controlled joint: [sensor.JOINT] with JOINT one of {}, or \
                         [sensor.{ALL_JOINTS}] for every joint without its own",
                        quoted(&names)
                    ),
                ));
            }
        }
    }
    // An encoder in `all` must fit a joint it reaches: counts_per_rev a revolute one,
    // counts_per_m a prismatic one (else it would be dropped unsaid).
    if let Some(table) = &all {
        for (key, prismatic) in [("counts_per_rev", false), ("counts_per_m", true)] {
            let Some(v) = table.get_ref().get(key) else {
                continue;
            };
            let fits = own
                .iter()
                .zip(&spec.joints)
                .any(|(o, j)| o.is_none() && (j.kind == JointKind::Prismatic) == prismatic);
            if !fits {
                return Err(cx.err(
                    cx.line(v.span()),
                    &format!("sensor.{ALL_JOINTS}.{key}"),
                    v.get_ref().to_string(),
                    format!(
                        "no {} joint without a sensor table of its own takes it (an encoder is \
                         counts_per_rev on a revolute joint, counts_per_m on a prismatic one)",
                        if prismatic { "prismatic" } else { "revolute" }
                    ),
                ));
            }
        }
    }
    let mut out = Vec::with_capacity(names.len());
    for (i, s) in own.into_iter().enumerate() {
        out.push(match (s, &all) {
            (Some(s), _) => s,
            (None, Some(table)) => read_one(cx, ALL_JOINTS, spec.joints[i].kind, table.clone())?,
            (None, None) => SensorSpec::default(),
        });
    }
    Ok(out)
}

/// One joint's sensor table (`name` is the joint's, or `all` read for a joint of `kind`).
fn read_one(
    cx: &Ctx<'_>,
    name: &str,
    kind: JointKind,
    table: Spanned<RawTable>,
) -> Result<SensorSpec, ScenarioError> {
    let mut e = Entries::new(cx, format!("sensor.{name}"), table);
    let prismatic = kind == JointKind::Prismatic;
    let (unit, rate) = if prismatic {
        ("m", "m/s")
    } else {
        ("rad", "rad/s")
    };
    let mut spec = SensorSpec::default();
    let (own_key, other_key) = if prismatic {
        ("counts_per_m", "counts_per_rev")
    } else {
        ("counts_per_rev", "counts_per_m")
    };
    if let Some(v) = e.f64(other_key)? {
        // `all` may carry both kinds' keys; a joint's own table only its kind's.
        if name != ALL_JOINTS {
            return Err(cx.bad(
                &e.key(other_key),
                &v,
                format!(
                    "this joint is {}: its encoder is `{own_key}`",
                    if prismatic { "prismatic" } else { "revolute" }
                ),
            ));
        }
    }
    if let Some(c) = e.f64(own_key)? {
        let per_unit = if prismatic {
            1.0
        } else {
            1.0 / std::f64::consts::TAU
        };
        let counts = cx.num(
            &e.key(own_key),
            &c,
            |x| x >= 1.0 && x * per_unit <= MAX_COUNTS,
            &format!(
                "the encoder's counts per {}, at least 1 and at most {MAX_COUNTS:e} per {unit}; \
                 e.g. {}",
                if prismatic { "m" } else { "revolution" },
                if prismatic {
                    "1e5 for 10 µm counts"
                } else {
                    "4096"
                }
            ),
        )?;
        spec.counts_per_m = Some(counts * per_unit);
    }
    let nonneg = |x: f64| (0.0..=1.0).contains(&x);
    spec.position_std_m = e.opt_num(
        "position_std",
        0.0,
        nonneg,
        &format!("a standard deviation from 0 to 1 {unit}"),
    )?;
    spec.position_bias_m = e.opt_num(
        "position_bias",
        0.0,
        |x| x.abs() <= 1.0,
        &format!("a constant offset in {unit}, |bias| <= 1"),
    )?;
    let vstd = e.f64("velocity_std")?;
    let vbias = e.f64("velocity_bias")?;
    spec.velocity = velocity_source(&mut e)?;
    if spec.velocity != VelocitySource::Measured
        && let Some((k, v)) = [("velocity_std", &vstd), ("velocity_bias", &vbias)]
            .into_iter()
            .find_map(|(k, v)| Some((k, v.as_ref()?)))
    {
        return Err(cx.bad(
            &e.key(k),
            v,
            "for a measured velocity; an estimated one carries the position's noise and bias",
        ));
    }
    let key = |k: &str| format!("sensor.{name}.{k}");
    spec.velocity_std_m_s = cx.opt(
        &key("velocity_std"),
        &vstd,
        0.0,
        |x| (0.0..=10.0).contains(&x),
        &format!("a standard deviation from 0 to 10 {rate}"),
    )?;
    spec.velocity_bias_m_s = cx.opt(
        &key("velocity_bias"),
        &vbias,
        0.0,
        |x| x.abs() <= 10.0,
        &format!("a constant offset in {rate}, |bias| <= 10"),
    )?;
    spec.delay_ticks = delay_ticks(&mut e)?;
    e.finish(KEYS, "a joint's sensor, in the joint's units")?;
    Ok(spec)
}

/// One line for the run's header, in the joint's units (`None` for an ideal sensor).
pub(super) fn describe(s: &SensorSpec, kind: JointKind) -> Option<String> {
    if s.is_ideal() {
        return None;
    }
    let prismatic = kind == JointKind::Prismatic;
    let (unit, rate) = if prismatic {
        ("m", "m/s")
    } else {
        ("rad", "rad/s")
    };
    let mut parts = Vec::new();
    if let Some(c) = s.counts_per_m {
        parts.push(if prismatic {
            format!("encoder {} counts/m ({:.3e} m)", Num(c), 1.0 / c)
        } else {
            let rev = c * std::f64::consts::TAU;
            format!(
                "encoder {} counts/rev ({:.3e} rad)",
                Num(rev.round()),
                1.0 / c
            )
        });
    }
    if s.position_std_m > 0.0 {
        parts.push(format!(
            "position noise σ = {} {unit}",
            Num(s.position_std_m)
        ));
    }
    if s.position_bias_m != 0.0 {
        parts.push(format!("position bias {} {unit}", Num(s.position_bias_m)));
    }
    parts.push(match s.velocity {
        VelocitySource::Measured => {
            let mut v = "velocity measured".to_owned();
            if s.velocity_std_m_s > 0.0 {
                v += &format!(" (σ = {} {rate})", Num(s.velocity_std_m_s));
            }
            if s.velocity_bias_m_s != 0.0 {
                v += &format!(" (bias {} {rate})", Num(s.velocity_bias_m_s));
            }
            v
        }
        VelocitySource::BackwardDifference => "velocity from a backward difference".into(),
        VelocitySource::FilteredDifference { cutoff_hz } => format!(
            "velocity from a difference filtered at {} Hz",
            Num(cutoff_hz)
        ),
    });
    if s.delay_ticks > 0 {
        let plural = if s.delay_ticks == 1 { "" } else { "s" };
        parts.push(format!("delay {} tick{plural}", s.delay_ticks));
    }
    Some(parts.join(", "))
}
