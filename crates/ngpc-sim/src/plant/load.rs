//! External loads on the carriage along its axis over time (a scenario's `[[load]]` entries):
//! steps, ramps, sines and piecewise-constant tables, summed. Both plants sample the profile
//! at the start of every physics step and hold it over the step (as an engine holds an
//! external force), so the two see the same load.

/// One part of a load profile; forces in N along the joint axis (positive pushes the carriage
/// towards +x), times in s.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Load {
    /// `force_n` from `time_s` on (0 before).
    Step {
        /// When it starts, s.
        time_s: f64,
        /// Its force, N.
        force_n: f64,
    },
    /// 0 until `start_s`, then linear to `force_n` at `end_s`, held after.
    Ramp {
        /// When it starts rising, s.
        start_s: f64,
        /// When it reaches `force_n`, s (> `start_s`).
        end_s: f64,
        /// Its final force, N.
        force_n: f64,
    },
    /// `amplitude_n · sin(2π·frequency_hz·(t − start_s) + phase_rad)` from `start_s` on.
    Sine {
        /// Amplitude, N.
        amplitude_n: f64,
        /// Frequency, Hz.
        frequency_hz: f64,
        /// Phase at `start_s`, rad.
        phase_rad: f64,
        /// When it starts, s.
        start_s: f64,
    },
    /// Piecewise constant: `forces_n[i]` from `times_s[i]` until the next time (0 before the
    /// first; the last held).
    Table {
        /// Increasing times, s.
        times_s: Vec<f64>,
        /// One force per time, N.
        forces_n: Vec<f64>,
    },
}

impl Load {
    /// Its force at time `t`, N.
    pub fn at(&self, t: f64) -> f64 {
        match self {
            Load::Step { time_s, force_n } => {
                if t >= *time_s {
                    *force_n
                } else {
                    0.0
                }
            }
            Load::Ramp {
                start_s,
                end_s,
                force_n,
            } => {
                if t <= *start_s {
                    0.0
                } else if t >= *end_s {
                    *force_n
                } else {
                    force_n * (t - start_s) / (end_s - start_s)
                }
            }
            Load::Sine {
                amplitude_n,
                frequency_hz,
                phase_rad,
                start_s,
            } => {
                if t < *start_s {
                    0.0
                } else {
                    amplitude_n
                        * (2.0 * std::f64::consts::PI * frequency_hz * (t - start_s) + phase_rad)
                            .sin()
                }
            }
            Load::Table { times_s, forces_n } => {
                // The last time not after t.
                match times_s.partition_point(|x| *x <= t) {
                    0 => 0.0,
                    i => forces_n[i - 1],
                }
            }
        }
    }

    /// A short description for the run header.
    pub fn describe(&self) -> String {
        use crate::input::Num;
        match *self {
            Load::Step { time_s, force_n } => {
                format!("step {} N at {} s", Num(force_n), Num(time_s))
            }
            Load::Ramp {
                start_s,
                end_s,
                force_n,
            } => format!(
                "ramp to {} N over {}–{} s",
                Num(force_n),
                Num(start_s),
                Num(end_s)
            ),
            Load::Sine {
                amplitude_n,
                frequency_hz,
                ..
            } => format!("sine {} N at {} Hz", Num(amplitude_n), Num(frequency_hz)),
            Load::Table { ref times_s, .. } => format!("table of {} steps", times_s.len()),
        }
    }
}

/// The sum of a scenario's loads.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct LoadProfile {
    /// Its parts.
    pub parts: Vec<Load>,
}

impl LoadProfile {
    /// The total load at time `t`, N.
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        self.parts.iter().map(|l| l.at(t)).sum()
    }

    /// Whether there is no load at all.
    pub fn is_empty(&self) -> bool {
        self.parts.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_of_load_over_time() {
        let step = Load::Step {
            time_s: 5.0,
            force_n: 0.5,
        };
        assert_eq!(step.at(4.999), 0.0);
        assert_eq!(step.at(5.0), 0.5);
        let ramp = Load::Ramp {
            start_s: 1.0,
            end_s: 3.0,
            force_n: -2.0,
        };
        assert_eq!(
            [0.5, 1.0, 2.0, 2.5, 3.0, 9.0].map(|t| ramp.at(t)),
            [0.0, 0.0, -1.0, -1.5, -2.0, -2.0]
        );
        let sine = Load::Sine {
            amplitude_n: 2.0,
            frequency_hz: 0.25,
            phase_rad: 0.0,
            start_s: 1.0,
        };
        assert_eq!(sine.at(0.5), 0.0);
        assert!((sine.at(2.0) - 2.0).abs() < 1e-12, "a quarter period in");
        assert!(sine.at(3.0).abs() < 1e-12);
        let table = Load::Table {
            times_s: vec![1.0, 2.0, 4.0],
            forces_n: vec![0.3, -0.1, 0.0],
        };
        assert_eq!(
            [0.0, 1.0, 1.5, 2.0, 3.9, 4.0, 100.0].map(|t| table.at(t)),
            [0.0, 0.3, 0.3, -0.1, -0.1, 0.0, 0.0]
        );
        let all = LoadProfile {
            parts: vec![step, ramp, table],
        };
        assert_eq!(all.at(6.0), 0.5 - 2.0);
        assert_eq!(LoadProfile::default().at(3.0), 0.0);
    }
}
