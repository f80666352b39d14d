//! What the controller sees of the plant's state: a sensor model between the truth and the
//! controller, applied once per control tick. In order:
//!
//! 1. the bias is added to the position (and to a measured velocity);
//! 2. Gaussian noise from a seeded ChaCha8 generator is added (the same seed gives the same
//!    noise, bit for bit);
//! 3. the position is quantised by the encoder: `round(x·counts_per_m) / counts_per_m`;
//! 4. the velocity is the measured one (with its own bias and noise), or estimated from the
//!    positions of step 3 — a backward difference `(x_k − x_{k−1})/h`, or that difference
//!    through a first-order low-pass with cut-off `f_c` discretised exactly for the period h
//!    (`v_k = α·v_{k−1} + (1 − α)·(x_k − x_{k−1})/h`, `α = exp(−2π·f_c·h)`);
//! 5. the measurement is delayed by a whole number of control ticks: at tick k the controller
//!    gets the measurement made at tick `k − delay` (the first one until there is one that old).
//!
//! States beyond the velocity (an actuator's force) are passed through unchanged.

use std::collections::VecDeque;

use crate::input::Num;
use crate::plant::StateVector;

/// How the controller's velocity is obtained.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case", tag = "velocity")]
pub enum VelocitySource {
    /// Measured (the true velocity plus bias and noise).
    #[default]
    Measured,
    /// `(x_k − x_{k−1})/h` of the quantised positions (0 at the first tick).
    BackwardDifference,
    /// The backward difference through a first-order low-pass of cut-off `cutoff_hz`.
    FilteredDifference {
        /// Cut-off frequency in Hz (> 0).
        cutoff_hz: f64,
    },
}

/// The sensor of a scenario (`[sensor]` and `[noise]`); the default is ideal: the controller
/// sees the truth.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct SensorSpec {
    /// Standard deviation of the position noise in m (default 0).
    pub position_std_m: f64,
    /// Standard deviation of the velocity noise in m/s, for a measured velocity (default 0).
    pub velocity_std_m_s: f64,
    /// Encoder resolution in counts per m (`None`: the position is not quantised).
    pub counts_per_m: Option<f64>,
    /// Constant offset added to the position, in m (default 0).
    pub position_bias_m: f64,
    /// Constant offset added to a measured velocity, in m/s (default 0).
    pub velocity_bias_m_s: f64,
    /// Where the velocity comes from (default measured).
    pub velocity: VelocitySource,
    /// StateVector delay in control ticks (default 0).
    pub delay_ticks: u32,
}

impl SensorSpec {
    /// Whether the controller sees the truth itself.
    pub fn is_ideal(&self) -> bool {
        *self == Self::default()
    }

    /// One line for the run header (`None` for an ideal sensor).
    pub fn describe(&self) -> Option<String> {
        if self.is_ideal() {
            return None;
        }
        let mut parts = Vec::new();
        if let Some(c) = self.counts_per_m {
            parts.push(format!("encoder {} counts/m ({:.3e} m)", Num(c), 1.0 / c));
        }
        if self.position_std_m > 0.0 {
            parts.push(format!("position noise σ = {} m", Num(self.position_std_m)));
        }
        if self.position_bias_m != 0.0 {
            parts.push(format!("position bias {} m", Num(self.position_bias_m)));
        }
        parts.push(match self.velocity {
            VelocitySource::Measured => {
                let mut s = "velocity measured".to_owned();
                if self.velocity_std_m_s > 0.0 {
                    s += &format!(" (σ = {} m/s)", Num(self.velocity_std_m_s));
                }
                if self.velocity_bias_m_s != 0.0 {
                    s += &format!(" (bias {} m/s)", Num(self.velocity_bias_m_s));
                }
                s
            }
            VelocitySource::BackwardDifference => "velocity from a backward difference".into(),
            VelocitySource::FilteredDifference { cutoff_hz } => {
                format!(
                    "velocity from a difference filtered at {} Hz",
                    Num(cutoff_hz)
                )
            }
        });
        if self.delay_ticks > 0 {
            let s = if self.delay_ticks == 1 { "" } else { "s" };
            parts.push(format!("delay {} tick{s}", self.delay_ticks));
        }
        Some(parts.join(", "))
    }
}

/// A running sensor: its generator, the last position, the filter's state and the delay line.
pub struct Sensor {
    spec: SensorSpec,
    period_s: f64,
    rng: rand_chacha::ChaCha8Rng,
    position: Option<rand_distr::Normal<f64>>,
    velocity: Option<rand_distr::Normal<f64>>,
    last_position: Option<f64>,
    filtered: f64,
    line: VecDeque<StateVector>,
}

impl Sensor {
    /// The sensor of `spec` at control period `period_s`, its noise seeded by `seed`; `None`
    /// where a value is out of range (negative deviation, non-positive resolution or
    /// cut-off), which a scenario refuses first.
    pub fn new(spec: SensorSpec, period_s: f64, seed: u64) -> Option<Self> {
        use rand::SeedableRng;
        // With any noise both deviates are drawn at every tick, position first: the noise of
        // a seed does not depend on the other settings.
        let noisy = spec.position_std_m != 0.0 || spec.velocity_std_m_s != 0.0;
        let normal = |std: f64| -> Option<Option<rand_distr::Normal<f64>>> {
            if !noisy {
                Some(None)
            } else {
                rand_distr::Normal::new(0.0, std).ok().map(Some)
            }
        };
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let valid = [spec.position_std_m, spec.velocity_std_m_s]
            .iter()
            .all(|x| x.is_finite() && *x >= 0.0)
            && spec.counts_per_m.is_none_or(positive)
            && spec.position_bias_m.is_finite()
            && spec.velocity_bias_m_s.is_finite()
            && match spec.velocity {
                VelocitySource::FilteredDifference { cutoff_hz } => positive(cutoff_hz),
                _ => true,
            }
            && positive(period_s);
        if !valid {
            return None;
        }
        Some(Self {
            position: normal(spec.position_std_m)?,
            velocity: normal(spec.velocity_std_m_s)?,
            spec,
            period_s,
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed),
            last_position: None,
            filtered: 0.0,
            line: VecDeque::with_capacity(spec.delay_ticks as usize + 1),
        })
    }

    /// What the controller sees at this tick of the true state `m`.
    pub fn read(&mut self, m: &StateVector) -> StateVector {
        use rand::Rng;
        let s = &self.spec;
        let mut seen = *m;
        let state = seen.state_mut();
        let np = self.position.map_or(0.0, |d| self.rng.sample(d));
        let nv = self.velocity.map_or(0.0, |d| self.rng.sample(d));
        let mut x = state[0] + s.position_bias_m + np;
        if let Some(c) = s.counts_per_m {
            x = (x * c).round() / c;
        }
        let h = self.period_s;
        // A one-state model (a formula model's) has no velocity to measure.
        let v = match s.velocity {
            _ if state.len() < 2 => 0.0,
            VelocitySource::Measured => state[1] + s.velocity_bias_m_s + nv,
            VelocitySource::BackwardDifference => self.last_position.map_or(0.0, |p| (x - p) / h),
            VelocitySource::FilteredDifference { cutoff_hz } => {
                let diff = self.last_position.map_or(0.0, |p| (x - p) / h);
                let alpha = (-2.0 * std::f64::consts::PI * cutoff_hz * h).exp();
                self.filtered = alpha * self.filtered + (1.0 - alpha) * diff;
                self.filtered
            }
        };
        self.last_position = Some(x);
        state[0] = x;
        if let Some(sv) = state.get_mut(1) {
            *sv = v;
        }
        let delay = s.delay_ticks as usize;
        if delay == 0 {
            return seen;
        }
        self.line.push_back(seen);
        if self.line.len() > delay + 1 {
            self.line.pop_front();
        }
        // Until `delay` ticks have passed, the oldest measurement there is (the first).
        self.line[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(x: f64, v: f64) -> StateVector {
        StateVector::new(&[x, v])
    }

    #[test]
    fn an_ideal_sensor_passes_the_truth() {
        let mut s = Sensor::new(SensorSpec::default(), 1e-3, 7).unwrap();
        for k in 0..10 {
            let t = m(k as f64 * 0.1, -(k as f64));
            assert_eq!(s.read(&t), t);
        }
        assert!(SensorSpec::default().is_ideal());
    }

    #[test]
    fn the_encoder_rounds_to_the_nearest_count() {
        let spec = SensorSpec {
            counts_per_m: Some(1000.0),
            ..Default::default()
        };
        let mut s = Sensor::new(spec, 1e-3, 0).unwrap();
        for (x, q) in [
            (0.0, 0.0),
            (0.0004, 0.0),
            (0.0006, 0.001),
            (-0.0016, -0.002),
            (0.0123456, 0.012),
        ] {
            let seen = s.read(&m(x, 0.5));
            assert_eq!(seen.position_m(), q, "{x}");
            assert_eq!(
                seen.velocity_m_s(),
                0.5,
                "a measured velocity is not quantised"
            );
        }
    }

    #[test]
    fn the_bias_is_added_before_the_encoder() {
        let spec = SensorSpec {
            counts_per_m: Some(100.0),
            position_bias_m: 0.004,
            velocity_bias_m_s: -0.25,
            ..Default::default()
        };
        let mut s = Sensor::new(spec, 1e-3, 0).unwrap();
        let seen = s.read(&m(0.0072, 1.0));
        assert_eq!(seen.position_m(), 0.01); // 0.0112 → 1 count of 0.01
        assert_eq!(seen.velocity_m_s(), 0.75);
    }

    #[test]
    fn a_backward_difference_of_the_quantised_position() {
        let h = 0.01;
        let spec = SensorSpec {
            counts_per_m: Some(1000.0),
            velocity: VelocitySource::BackwardDifference,
            ..Default::default()
        };
        let mut s = Sensor::new(spec, h, 0).unwrap();
        let xs = [0.0, 0.0012, 0.0031, 0.0031, 0.0026];
        let q = [0.0, 0.001, 0.003, 0.003, 0.003];
        let mut prev: Option<f64> = None;
        for (x, q) in xs.iter().zip(q) {
            let seen = s.read(&m(*x, 99.0));
            assert_eq!(seen.position_m(), q);
            let want = prev.map_or(0.0, |p| (q - p) / h);
            assert_eq!(seen.velocity_m_s(), want);
            prev = Some(q);
        }
    }

    #[test]
    fn the_filtered_difference_is_a_first_order_lag_of_the_difference() {
        let (h, fc) = (1e-3, 20.0);
        let spec = SensorSpec {
            velocity: VelocitySource::FilteredDifference { cutoff_hz: fc },
            ..Default::default()
        };
        let mut s = Sensor::new(spec, h, 0).unwrap();
        // A constant true velocity of 0.1 m/s: the difference is 0.1 from the second tick, and
        // the filter's output approaches it as 1 − α^k, α = exp(−2π·fc·h).
        let alpha = (-2.0 * std::f64::consts::PI * fc * h).exp();
        let mut v = 0.0;
        for k in 0..200 {
            let seen = s.read(&m(0.1 * k as f64 * h, 0.1));
            if k > 0 {
                let want = 0.1 * (1.0 - alpha.powi(k));
                assert!((seen.velocity_m_s() - want).abs() < 1e-12, "{k}");
            }
            v = seen.velocity_m_s();
        }
        // After 200 ticks (≈ 25 time constants) it has converged.
        assert!((v - 0.1).abs() < 1e-9, "{v}");
    }

    #[test]
    fn a_delay_of_d_ticks_hands_over_the_measurement_of_d_ticks_ago() {
        let spec = SensorSpec {
            delay_ticks: 3,
            ..Default::default()
        };
        let mut s = Sensor::new(spec, 1e-3, 0).unwrap();
        for k in 0..10 {
            let seen = s.read(&m(k as f64, 10.0 * k as f64));
            let from = (k as usize).saturating_sub(3) as f64;
            assert_eq!(seen.position_m(), from, "tick {k}");
            assert_eq!(seen.velocity_m_s(), 10.0 * from, "tick {k}");
        }
    }

    #[test]
    fn noise_comes_from_the_seed() {
        let spec = SensorSpec {
            position_std_m: 1e-4,
            velocity_std_m_s: 1e-3,
            counts_per_m: Some(1e5),
            ..Default::default()
        };
        let read = |seed| {
            let mut s = Sensor::new(spec, 1e-3, seed).unwrap();
            (0..100)
                .map(|k| s.read(&m(k as f64 * 1e-4, 0.1)))
                .collect::<Vec<_>>()
        };
        assert_eq!(read(1), read(1));
        assert_ne!(read(1), read(2));
        // Quantised even with noise: every position is a whole number of counts.
        assert!(
            read(3)
                .iter()
                .all(|s| (s.position_m() * 1e5 - (s.position_m() * 1e5).round()).abs() < 1e-6)
        );
    }

    #[test]
    fn out_of_range_settings_are_refused() {
        for spec in [
            SensorSpec {
                counts_per_m: Some(0.0),
                ..Default::default()
            },
            SensorSpec {
                position_std_m: -1.0,
                ..Default::default()
            },
            SensorSpec {
                velocity: VelocitySource::FilteredDifference { cutoff_hz: 0.0 },
                ..Default::default()
            },
        ] {
            assert!(Sensor::new(spec, 1e-3, 0).is_none(), "{spec:?}");
        }
    }
}
