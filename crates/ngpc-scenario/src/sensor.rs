//! `[noise]` and `[sensor]`: what the controller sees — noise, an encoder, the velocity's
//! source, biases and a delay.

use serde::Deserialize;
use toml::Spanned;

use super::error::ScenarioError;
use super::read::{Ctx, Entries, RawTable};
use ngpc_sim::LoopMode;
use ngpc_sim::input::Num;
use ngpc_sim::plant::urdf::SliderSpec;
use ngpc_sim::sensor::{SensorSpec, VelocitySource};

/// `[noise]` as written (its keys do not depend on a kind, so serde checks them).
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawNoise {
    position_std_m: Option<Spanned<f64>>,
    velocity_std_m_s: Option<Spanned<f64>>,
}

/// StateVector noise added to what the controller sees (the plant's truth is logged).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct NoiseSpec {
    /// Standard deviation of the position noise in m.
    position_std_m: f64,
    /// Standard deviation of the velocity noise in m/s.
    velocity_std_m_s: f64,
}

/// `[noise]` and `[sensor]`, validated, with their lines for [`SensorTables::check_loop`].
pub(super) struct SensorTables {
    pub(super) spec: SensorSpec,
    noise: NoiseSpec,
    noise_line: Option<usize>,
    sensor_line: Option<usize>,
}

impl SensorTables {
    /// `[noise]`, then `[sensor]` (which refuses velocity noise on an estimated velocity) on
    /// the plant `slider` (whose travel bounds the encoder's count).
    pub(super) fn read(
        cx: &Ctx<'_>,
        noise: Option<Spanned<RawNoise>>,
        sensor: Option<Spanned<RawTable>>,
        slider: &SliderSpec,
    ) -> Result<Self, ScenarioError> {
        let noise_line = noise.as_ref().map(|n| cx.line(n.span()));
        let noise = read_noise(cx, noise.as_ref().map(|n| n.get_ref()))?;
        let sensor_line = sensor.as_ref().map(|n| cx.line(n.span()));
        let travel_m = slider.upper_m - slider.lower_m;
        let spec = read_sensor(cx, sensor, noise, noise_line, travel_m)?;
        Ok(Self {
            spec,
            noise,
            noise_line,
            sensor_line,
        })
    }

    /// A sensor model needs the sampled loop: the continuous one has no samples to corrupt.
    pub(super) fn check_loop(
        &self,
        cx: &Ctx<'_>,
        model_loop: LoopMode,
    ) -> Result<(), ScenarioError> {
        if model_loop != LoopMode::Continuous || self.spec.is_ideal() {
            return Ok(());
        }
        let (line, what) = if self.noise != NoiseSpec::default() {
            (self.noise_line, "noise")
        } else {
            (self.sensor_line, "sensor")
        };
        Err(cx.err(
            line.unwrap_or(0),
            what,
            "given",
            "a sensor model (noise, encoder, estimated velocity, bias, delay) needs timing.model_loop = \"sampled\" (the continuous loop has no samples to corrupt)",
        ))
    }
}

fn read_noise(cx: &Ctx<'_>, n: Option<&RawNoise>) -> Result<NoiseSpec, ScenarioError> {
    let Some(n) = n else {
        return Ok(NoiseSpec::default());
    };
    let nonneg = |x: f64| x >= 0.0;
    Ok(NoiseSpec {
        position_std_m: cx.opt(
            "noise.position_std_m",
            &n.position_std_m,
            0.0,
            nonneg,
            "a standard deviation >= 0 m",
        )?,
        velocity_std_m_s: cx.opt(
            "noise.velocity_std_m_s",
            &n.velocity_std_m_s,
            0.0,
            nonneg,
            "a standard deviation >= 0 m/s",
        )?,
    })
}

/// The keys of `[sensor]`.
const SENSOR_KEYS: &[&str] = &[
    "counts_per_m",
    "position_bias_m",
    "velocity",
    "velocity_cutoff_hz",
    "velocity_bias_m_s",
    "delay_ticks",
];

/// The finest encoder, in counts per m: a count of 1 pm (the bound keeps `x·counts_per_m`, a
/// count number, an exact integer of f64 for positions up to 9 km).
const MAX_COUNTS_PER_M: f64 = 1e12;

/// The longest sensor delay, in control ticks.
const MAX_DELAY_TICKS: i64 = 10_000;

/// `[sensor]`, with the `[noise]` already read: the encoder (one count shorter than the
/// joint's `travel_m`), the velocity's source, the biases and the delay (shorter than the run).
fn read_sensor(
    cx: &Ctx<'_>,
    table: Option<Spanned<RawTable>>,
    noise: NoiseSpec,
    noise_line: Option<usize>,
    travel_m: f64,
) -> Result<SensorSpec, ScenarioError> {
    let mut spec = SensorSpec {
        position_std_m: noise.position_std_m,
        velocity_std_m_s: noise.velocity_std_m_s,
        ..Default::default()
    };
    let Some(table) = table else {
        return Ok(spec);
    };
    let mut e = Entries::new(cx, "sensor", table);
    if let Some(c) = e.f64("counts_per_m")? {
        // One count (1/c m) shorter than the travel: a coarser encoder reads one value, or two,
        // over the whole travel.
        let (min, from) = if travel_m.is_finite() {
            let min = 1.0 / travel_m;
            let from = format!(
                "more than 1/travel = {} (one count shorter than the joint's travel, {} m)",
                Num(min),
                Num(travel_m)
            );
            (min, from)
        } else {
            (0.0, "> 0".to_owned())
        };
        spec.counts_per_m = Some(cx.num(
            "sensor.counts_per_m",
            &c,
            |x| x > min && x <= MAX_COUNTS_PER_M,
            &format!(
                "the encoder resolution in counts per m, {from} and at most {MAX_COUNTS_PER_M:e} \
                 (a count of 1 pm); e.g. 1e5 for 10 µm counts"
            ),
        )?);
    }
    spec.position_bias_m = e.opt_num(
        "position_bias_m",
        0.0,
        |x| x.abs() <= 1.0,
        "a constant offset in m, |bias| <= 1",
    )?;
    // Read before the source, checked after it: only a measured velocity takes a bias.
    let vbias = e.f64("velocity_bias_m_s")?;
    spec.velocity = velocity_source(&mut e)?;
    if spec.velocity != VelocitySource::Measured {
        if let Some(v) = &vbias {
            return Err(cx.bad(
                "sensor.velocity_bias_m_s",
                v,
                "a velocity bias is for a measured velocity; an estimated one carries the position's",
            ));
        }
        if spec.velocity_std_m_s != 0.0 {
            return Err(cx.err(
                noise_line.unwrap_or(e.line),
                "noise.velocity_std_m_s",
                Num(spec.velocity_std_m_s).to_string(),
                "velocity noise is for a measured velocity; an estimated one carries the position's noise",
            ));
        }
    }
    spec.velocity_bias_m_s = cx.opt(
        "sensor.velocity_bias_m_s",
        &vbias,
        0.0,
        |x| x.abs() <= 10.0,
        "a constant offset in m/s, |bias| <= 10",
    )?;
    spec.delay_ticks = delay_ticks(&mut e)?;
    e.finish(SENSOR_KEYS, "the sensor; its noise is in [noise]")?;
    Ok(spec)
}

/// `delay_ticks`: whole control ticks from 0, shorter than the run (a delay of the run's
/// length or more would hand the controller its first measurement only) and at most
/// [`MAX_DELAY_TICKS`]; 0 when not given.
pub(super) fn delay_ticks(e: &mut Entries<'_>) -> Result<u32, ScenarioError> {
    let cx = e.cx;
    let run_ticks = cx.run_ticks();
    let max_delay = MAX_DELAY_TICKS.min(run_ticks as i64 - 1).max(0);
    Ok(e.int_in(
        "delay_ticks",
        0..=max_delay,
        &format!(
            "the delay in whole control ticks, an integer from 0 to {MAX_DELAY_TICKS} and \
             shorter than the run ({} ticks of {} s): here at most {max_delay}",
            Num(run_ticks),
            Num(cx.period_s)
        ),
    )?
    .map_or(0, |n| n as u32))
}

/// `velocity` (measured unless given) and the filtered difference's `velocity_cutoff_hz`, at
/// most the Nyquist frequency of the control rate.
pub(super) fn velocity_source(e: &mut Entries<'_>) -> Result<VelocitySource, ScenarioError> {
    let cx = e.cx;
    let source = e.named(
        "velocity",
        &[
            ("measured", VelocitySource::Measured),
            ("backward-difference", VelocitySource::BackwardDifference),
            (
                "filtered-difference",
                VelocitySource::FilteredDifference { cutoff_hz: 0.0 },
            ),
        ],
    )?;
    let cutoff = e.f64("velocity_cutoff_hz")?;
    let nyquist = cx.control_nyquist_hz();
    let cutoff_key = e.key("velocity_cutoff_hz");
    match source.map(Spanned::into_inner) {
        Some(VelocitySource::FilteredDifference { .. }) => {
            let c = cutoff.as_ref().ok_or_else(|| {
                cx.err(
                    e.line,
                    &cutoff_key,
                    "missing",
                    "a filtered difference needs its cut-off frequency in Hz",
                )
            })?;
            Ok(VelocitySource::FilteredDifference {
                cutoff_hz: cx.num(
                    &cutoff_key,
                    c,
                    |x| x > 0.0 && x <= nyquist,
                    &format!(
                        "the cut-off must be > 0 Hz and at most half the control rate ({} Hz)",
                        Num(nyquist)
                    ),
                )?,
            })
        }
        other => {
            if let Some(c) = &cutoff {
                return Err(cx.bad(
                    &cutoff_key,
                    c,
                    "the cut-off is the filtered difference's: set velocity = \"filtered-difference\"",
                ));
            }
            Ok(other.unwrap_or_default())
        }
    }
}
