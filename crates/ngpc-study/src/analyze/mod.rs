//! `ngpc analyze`: the loop's frequency response and stability margins at an operating point —
//! the exact linearisation of the nominal model and each controller ([`linear`], by AD), its
//! margins and poles ([`margins`]), and the response measured on the plants by stepped-sine
//! injection ([`measure`]).

pub mod linear;
pub mod margins;
pub mod measure;
pub mod moment;

use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{Complex, DMatrix};

use crate::run::StudyError;
use linear::{LinearError, OperatingPoint, StateSpace};
use margins::Margins;
use ngpc_scenario::Scenario;
use ngpc_sim::LoopMode;
use ngpc_sim::control::{ControllerSpec, Gains, build_controller};
use ngpc_sim::input::{Num, Sig};

/// The significant digits of a pole in z (near the unit circle the tables' four would read
/// 0.99996 as 1).
const Z_DIGITS: usize = 6;
use ngpc_sim::plant::PlantKind;

/// Frequencies of the linear table when none are asked for.
pub const DEFAULT_FREQUENCIES: usize = 30;

/// The default injection amplitude as a share of the loop's u scale: 5 % of
/// `max(|u*|, k0·|Δr|/|G1|)`, the holding u and the first controller's first command on the
/// reference's step ([`default_amplitude`]).
pub const DEFAULT_AMPLITUDE_SHARE: f64 = 0.05;

/// The longest sensor delay `analyze` takes, in control ticks. The delay's frequency response
/// is `z^-d` exactly and costs nothing, but the closed loop's poles (and the matrices the
/// JSON exports for python-control) hold one state per tick of it: their eigenvalues are
/// O(d³) work that no signal can stop partway.
pub const MAX_DELAY_TICKS: u32 = 256;

/// What to analyse.
#[derive(Clone, Debug, Default)]
pub struct Options<'a> {
    /// Controllers by label or kind (empty: all of the scenario's).
    pub controllers: Vec<String>,
    /// `(lo, hi, n)` in rad/s, log-spaced (None: around each loop's crossover, see
    /// [`auto_frequencies`]).
    pub frequencies: Option<(f64, f64, usize)>,
    /// The plants to measure the response on by stepped-sine injection (empty: none, the
    /// linearisation only).
    pub plants: Vec<PlantKind>,
    /// The injection's amplitudes in u's unit (empty: [`default_amplitude`]).
    pub amplitudes: Vec<f64>,
    /// Threads for the measurement (0: one per core).
    pub threads: usize,
    /// Set non-zero by a signal: the measurement stops.
    pub stop: Option<&'a AtomicUsize>,
    /// Where the loops are linearised.
    pub at: At,
}

/// Where the loops are linearised.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum At {
    /// At rest with the output at the reference's final value (an equilibrium).
    #[default]
    Rest,
    /// Frozen at the control tick in force at this time of each controller's run on the
    /// model plant, in s ([`moment::moment`]).
    Time(f64),
}

/// A point of a frequency response.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct FrequencyPoint {
    /// ω in rad/s.
    pub omega_rad_s: f64,
    /// 20·log10|L| in dB.
    pub gain_db: f64,
    /// ∠L in degrees, unwrapped along frequency from the lowest.
    pub phase_deg: f64,
    /// L itself (re, im).
    #[serde(skip)]
    pub l: Complex<f64>,
}

/// The loop's matrices, row-major nested lists (python-control's `ss(a, b, c, d[, dt])`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LoopMatrices {
    /// A.
    pub a: Vec<Vec<f64>>,
    /// B.
    pub b: Vec<Vec<f64>>,
    /// C.
    pub c: Vec<Vec<f64>>,
    /// D.
    pub d: Vec<Vec<f64>>,
    /// The sample time in s (`null`: continuous).
    pub dt: Option<f64>,
}

/// One controller's loop.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LoopReport {
    /// The controller's label.
    pub controller: String,
    /// The loop transfer L = −u_c/u_p broken at the plant input.
    #[serde(rename = "loop")]
    pub matrices: LoopMatrices,
    /// Where this loop is linearised (the report's point at rest; its own run's at `--at`).
    pub operating_point: OperatingPoint,
    /// ξ at the operating point (the controller's state; `null` without one).
    pub controller_state: Option<f64>,
    /// Closed-loop poles in s (rad/s) as `[re, im]`; a sampled loop's z-poles mapped by
    /// `s = ln(z)/T` (those at z ≈ 0, |z| < 1e-4, the delay line's, left out).
    pub closed_loop_poles: Vec<[f64; 2]>,
    /// A sampled loop's poles in z.
    pub closed_loop_poles_z: Option<Vec<[f64; 2]>>,
    /// The roots of the design polynomial `s^ρ + k_{ρ−1}s^{ρ−1} + … + k_0` (the NGPC family's).
    pub design_poles: Option<Vec<[f64; 2]>>,
    /// Whether the closed loop is stable, said before any margin.
    pub stability: Stability,
    /// Margins, peaks, bandwidth and notes (`null` margins for an unstable loop).
    #[serde(flatten)]
    pub margins: Margins,
    /// L at the table's frequencies.
    pub linear: Vec<FrequencyPoint>,
    /// L measured on the plants at the table's frequencies, per plant and amplitude.
    pub measured: Vec<measure::Measured>,
    /// The state-space loop (for the measured comparison and pictures).
    #[serde(skip)]
    pub system: Option<StateSpace>,
}

/// Whether a closed loop is stable, and why it is said to be.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Stability {
    /// "stable" (every pole inside the unit circle, or in the left half-plane), "marginal"
    /// (the rest on it, see `reason`) or "unstable" (a pole outside).
    pub verdict: &'static str,
    /// Which poles decide it.
    pub reason: String,
}

/// A pole this close to the stability boundary (|z| = 1, or Re s = 0 relative to the closed
/// loop's size) is on it: a few hundred times the rounding of the eigenvalues, far below the
/// slowest real pole of a loop (a PI's integral at s = −1e-7 rad/s sits at |z| = 1 − 1e-11 at
/// T = 0.1 ms, and is stable).
const ON_BOUNDARY: f64 = 1e-13;

/// A mode is unobservable (uncontrollable) when the smallest singular value of
/// `[λI − A; C]` (`[λI − A, B]`) is below this share of the matrix's size.
const RANK_TOL: f64 = 1e-9;

/// The smallest singular value of a complex matrix.
fn smallest_singular(m: DMatrix<Complex<f64>>) -> f64 {
    m.svd(false, false)
        .singular_values
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
}

/// The closed loop's verdict from its poles: a pole outside the boundary is "unstable"; one on
/// it is "marginal", and said for what it is — a mode the loop does not feed back (its state
/// unobservable from the controller's u, or one u_p does not move) neither grows nor decays,
/// it keeps what it starts with (a position integrating a velocity loop's velocity).
pub fn stability(sys: &StateSpace) -> Stability {
    let r = sys.realised();
    let acl = r.closed_loop();
    let eig = StateSpace::eigenvalues(&acl);
    let sampled = sys.sample_time_s.is_some();
    let scale = 1.0 + acl.norm();
    let (tol, what) = if sampled {
        (ON_BOUNDARY, "outside the unit circle")
    } else {
        (ON_BOUNDARY * scale, "in the right half-plane")
    };
    let edge = |p: &Complex<f64>| if sampled { p.norm() - 1.0 } else { p.re };
    let show = |p: &Complex<f64>| show_pole(p, sampled);
    let outside: Vec<&Complex<f64>> = eig.iter().filter(|p| edge(p) > tol).collect();
    if let Some(worst) = outside.iter().max_by(|a, b| edge(a).total_cmp(&edge(b))) {
        let size = if sampled {
            format!(" (|z| = {})", Sig::digits(worst.norm(), Z_DIGITS))
        } else {
            String::new()
        };
        return Stability {
            verdict: "unstable",
            reason: format!(
                "{} closed-loop pole{} {what}, the farthest at {}{size}",
                outside.len(),
                if outside.len() == 1 { "" } else { "s" },
                show(worst)
            ),
        };
    }
    let on: Vec<Complex<f64>> = eig
        .iter()
        .filter(|p| edge(p).abs() <= tol)
        .copied()
        .collect();
    if on.is_empty() {
        let slowest = eig
            .iter()
            .max_by(|a, b| edge(a).total_cmp(&edge(b)))
            .map(|p| {
                let s = match sys.sample_time_s {
                    Some(t) => p.ln() / t,
                    None => *p,
                };
                format!(
                    " (the slowest at {}: a time constant of {} s)",
                    show(p),
                    Sig::new(-1.0 / s.re)
                )
            })
            .unwrap_or_default();
        return Stability {
            verdict: "stable",
            reason: format!(
                "every closed-loop pole {}{slowest}",
                if sampled {
                    "inside the unit circle"
                } else {
                    "in the left half-plane"
                }
            ),
        };
    }
    let said: Vec<String> = on
        .iter()
        .map(|p| boundary_pole(&r, &acl, *p, scale))
        .collect();
    Stability {
        verdict: "marginal",
        reason: format!(
            "no pole {what}; {} on the boundary: {}; such a mode keeps what it starts with, neither growing nor decaying; it is not unstable",
            on.len(),
            said.join("; ")
        ),
    }
}

/// `z = …` (sampled) or `s = …`.
/// A pole as a message shows it: to the tables' digits in s, to [`Z_DIGITS`] in z (where
/// 0.99996 is not 1).
fn show_pole(p: &Complex<f64>, sampled: bool) -> String {
    let d = if sampled {
        Z_DIGITS
    } else {
        ngpc_sim::input::DIGITS
    };
    let v = if p.im == 0.0 {
        Sig::digits(p.re, d).to_string()
    } else {
        format!(
            "{}{}{}i",
            Sig::digits(p.re, d),
            if p.im < 0.0 { "-" } else { "+" },
            Sig::digits(p.im.abs(), d)
        )
    };
    if sampled {
        format!("z = {v}")
    } else {
        format!("s = {v}")
    }
}

/// What a closed-loop pole `p` on the boundary is, by the PBH tests on the closed loop of `r`
/// (state matrix `acl`): whether the controller's u reads it and whether u_p moves it.
fn boundary_pole(r: &StateSpace, acl: &DMatrix<f64>, p: Complex<f64>, scale: f64) -> String {
    let sampled = r.sample_time_s.is_some();
    let n = acl.nrows();
    // A pole at z = 1 (s = 0) computed to rounding is taken as the integrator it is.
    let exact = if sampled {
        Complex::new(1.0, 0.0)
    } else {
        Complex::new(0.0, 0.0)
    };
    let lam = if (p - exact).norm() <= 1e-6 * scale {
        exact
    } else {
        p
    };
    let shifted = DMatrix::from_fn(n, n, |i, j| {
        let v = Complex::new(-acl[(i, j)], 0.0);
        if i == j { v + lam } else { v }
    });
    let mut obs = DMatrix::zeros(n + 1, n);
    obs.view_mut((0, 0), (n, n)).copy_from(&shifted);
    for j in 0..n {
        obs[(n, j)] = Complex::new(r.c[(0, j)], 0.0);
    }
    let mut ctr = DMatrix::zeros(n, n + 1);
    ctr.view_mut((0, 0), (n, n)).copy_from(&shifted);
    for i in 0..n {
        ctr[(i, n)] = Complex::new(r.b[(i, 0)], 0.0);
    }
    let unobservable = smallest_singular(obs) <= RANK_TOL * scale;
    let uncontrollable = smallest_singular(ctr) <= RANK_TOL * scale;
    let kind = if lam == exact {
        "an integrator"
    } else {
        "an undamped mode"
    };
    let at = show_pole(&lam, sampled);
    match (unobservable, uncontrollable) {
        (true, true) => format!(
            "{kind} at {at} that the loop does not feed back and u_p does not move (unobservable from the controller's u, uncontrollable from the plant input)"
        ),
        (true, false) => format!(
            "{kind} at {at} that the loop does not feed back (unobservable from the controller's u: its law does not read that state)"
        ),
        (false, true) => {
            format!("{kind} at {at} that u_p does not move (uncontrollable from the plant input)")
        }
        (false, false) => format!("{kind} at {at} in the loop itself"),
    }
}

/// The failure of an analysis a signal stopped.
fn interrupted(stop: Option<&AtomicUsize>) -> StudyError {
    let sig = stop.map_or(0, |s| s.load(Ordering::Relaxed)) as i32;
    StudyError::Interrupted(sig)
}

/// `Err` once a signal has set `stop`.
pub fn check_stop(stop: Option<&AtomicUsize>) -> Result<(), StudyError> {
    if stop.is_some_and(|s| s.load(Ordering::Relaxed) != 0) {
        Err(interrupted(stop))
    } else {
        Ok(())
    }
}

/// The analysis of a scenario.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Report {
    /// The scenario's name.
    pub scenario: String,
    /// Where the loop is linearised: at rest, or (`--at t=S`) the first controller's point.
    pub operating_point: OperatingPoint,
    /// The moment the loops are frozen at (`--at t=S`: the time of the control tick in force
    /// at S; `null`: at rest).
    pub at_time_s: Option<f64>,
    /// That tick's number (`at_time_s = at_tick·T`).
    pub at_tick: Option<u64>,
    /// The control period in s (the sampled loop's sample time).
    pub period_s: f64,
    /// "sampled" or "continuous".
    pub loop_mode: &'static str,
    /// One per controller.
    pub controllers: Vec<LoopReport>,
    /// Remarks that hold for every loop (what the linearisation leaves out).
    pub notes: Vec<String>,
}

impl From<LinearError> for StudyError {
    fn from(e: LinearError) -> Self {
        StudyError::Refused(e.to_string())
    }
}

impl From<linear::EquilibriumError> for StudyError {
    fn from(e: linear::EquilibriumError) -> Self {
        LinearError::from(e).into()
    }
}

/// The controllers `names` picks (all when empty), in the scenario's order, each once: a name
/// is a label, or else a kind (every controller of that kind).
pub fn pick_controllers<'a>(
    sc: &'a Scenario,
    names: &[String],
) -> Result<Vec<&'a ControllerSpec>, StudyError> {
    if names.is_empty() {
        return Ok(sc.controllers.iter().collect());
    }
    let mut picked = vec![false; sc.controllers.len()];
    for n in names {
        let by_label: Vec<usize> = (0..sc.controllers.len())
            .filter(|&i| sc.controllers[i].label == *n)
            .collect();
        let hits = if by_label.is_empty() {
            (0..sc.controllers.len())
                .filter(|&i| sc.controllers[i].kind().name() == n)
                .collect()
        } else {
            by_label
        };
        if hits.is_empty() {
            let have: Vec<&str> = sc.controllers.iter().map(|c| c.label.as_str()).collect();
            return Err(StudyError::Refused(format!(
                "--controller {n}: {} has no such controller (it has: {})",
                sc.source.display(),
                have.join(", ")
            )));
        }
        for i in hits {
            picked[i] = true;
        }
    }
    Ok(sc
        .controllers
        .iter()
        .zip(picked)
        .filter_map(|(c, p)| p.then_some(c))
        .collect())
}

/// The operating point of the default analysis: at rest with the output at the reference's
/// final value, u holding it (Newton from the initial state with the output state moved
/// there).
pub fn rest_point(sc: &Scenario) -> Result<OperatingPoint, StudyError> {
    let model = sc.nominal.slider();
    let n = model.state_dim();
    let mut guess = sc.initial_state()[..n].to_vec();
    guess[0] = sc.reference.final_value();
    Ok(linear::operating_point(
        model.as_ref(),
        sc.reference.final_value(),
        &guess,
    )?)
}

/// `--frequencies LO:HI:N`: `(lo, hi, n)` in rad/s, as [`Options::frequencies`] takes it
/// (each part parsed; the range itself is checked where it is used).
pub fn parse_frequencies(s: &str) -> Result<(f64, f64, usize), StudyError> {
    let bad = || {
        StudyError::Refused(format!(
            "--frequencies {s}: expected LO:HI:N, e.g. 1:1000:30 (rad/s, N points)"
        ))
    };
    let parts: Vec<&str> = s.split(':').collect();
    let [lo, hi, n] = parts[..] else {
        return Err(bad());
    };
    Ok((
        lo.trim().parse().map_err(|_| bad())?,
        hi.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    ))
}

/// `n` log-spaced frequencies from `lo` to `hi`.
pub fn log_space(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if n <= 1 {
        return vec![lo];
    }
    (0..n)
        .map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
        .collect()
}

/// The default table: [`DEFAULT_FREQUENCIES`] from a twentieth of the gain crossover (or of
/// the closed loop's slowest pole) to twenty times it, below 0.9 of the Nyquist frequency.
pub fn auto_frequencies(m: &Margins, poles: &[[f64; 2]], nyquist: Option<f64>) -> (f64, f64) {
    let slow = poles
        .iter()
        .map(|p| p[0].hypot(p[1]))
        .filter(|r| *r > 0.0 && r.is_finite())
        .fold(f64::INFINITY, f64::min);
    let centre = m
        .gain_crossover_rad_s
        .or(m.bandwidth_rad_s)
        .unwrap_or(if slow.is_finite() { slow } else { 1.0 });
    let hi = (centre * 20.0).min(nyquist.map_or(f64::INFINITY, |w| 0.9 * w));
    ((centre / 20.0).min(hi / 10.0), hi)
}

/// The search range of the margins: wide around the loop's poles, up to the Nyquist frequency
/// when sampled.
fn search_range(sys: &StateSpace, closed: &[[f64; 2]]) -> (f64, f64) {
    let mags: Vec<f64> = StateSpace::eigenvalues(&sys.a)
        .iter()
        .map(|p| match sys.sample_time_s {
            Some(t) => p.ln().norm() / t,
            None => p.norm(),
        })
        .chain(closed.iter().map(|p| p[0].hypot(p[1])))
        .filter(|r| *r > 1e-9 && r.is_finite())
        .collect();
    let lo = mags.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = mags.iter().copied().fold(0.0, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > 0.0 {
        (lo * 1e-3, hi * 1e3)
    } else {
        (1e-3, 1e4)
    };
    match sys.sample_time_s {
        Some(t) => (lo.min(0.1 / t), (std::f64::consts::PI / t) * (1.0 - 1e-9)),
        None => (lo, hi),
    }
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// L at `omegas` with its phase unwrapped along them.
pub fn response(sys: &StateSpace, omegas: &[f64]) -> Vec<FrequencyPoint> {
    let mut last: Option<f64> = None;
    omegas
        .iter()
        .map(|&w| {
            let l = sys.response(w);
            let mut ph = l.im.atan2(l.re).to_degrees();
            if let Some(p) = last {
                ph -= 360.0 * ((ph - p) / 360.0).round();
            }
            if ph.is_finite() {
                last = Some(ph);
            }
            FrequencyPoint {
                omega_rad_s: w,
                gain_db: 20.0 * l.norm().log10(),
                phase_deg: ph,
                l,
            }
        })
        .collect()
}

/// What the linear loop leaves out of this scenario, said once.
fn scenario_notes(sc: &Scenario, sampled: bool) -> Vec<String> {
    let mut notes = vec![
        "linearised on the nominal model (the plant's [plant] values, friction, limits and \
         loads are not in L; the measured response shows them)"
            .to_owned(),
    ];
    let s = &sc.sensor_spec;
    if s.position_std_m != 0.0 || s.velocity_std_m_s != 0.0 {
        notes.push("sensor noise is not in the linear loop".into());
    }
    if s.counts_per_m.is_some() {
        notes.push("the encoder's rounding is not in the linear loop (a quantiser)".into());
    }
    if s.position_bias_m != 0.0 || s.velocity_bias_m_s != 0.0 {
        notes.push("sensor bias moves the operating point; it is not in the linear loop".into());
    }
    if sampled {
        notes.push(format!(
            "sampled loop at T = {} s: the plant by zero-order hold, exact; L is L(e^(jwT)), \
             up to the Nyquist frequency {} rad/s; the delay margin is a continuous delay added \
             to it",
            Num(sc.period_s()),
            Num(ngpc_sim::numbers::round_sig(
                std::f64::consts::PI / sc.period_s(),
                6
            ))
        ));
    }
    notes
}

/// z-poles this close to 0 are the delay line's (a nilpotent block, whose computed eigenvalues
/// scatter to about ε^(1/d)): left out of the s-plane list, where they would be s → −∞.
const ZERO_Z: f64 = 1e-4;

/// The closed-loop poles: in s, and in z when sampled.
type Poles = (Vec<[f64; 2]>, Option<Vec<[f64; 2]>>);

fn closed_poles(sys: &StateSpace) -> Poles {
    let eig = StateSpace::eigenvalues(&sys.closed_loop());
    match sys.sample_time_s {
        None => (eig.iter().map(|p| [p.re, p.im]).collect(), None),
        Some(t) => {
            let s = eig
                .iter()
                .filter(|z| z.norm() > ZERO_Z)
                .map(|z| {
                    let s = z.ln() / t;
                    [s.re, s.im]
                })
                .collect();
            (s, Some(eig.iter().map(|p| [p.re, p.im]).collect()))
        }
    }
}

/// Analyses each chosen controller's loop at rest at the reference's final value.
pub fn analyze(sc: &Scenario, opts: &Options) -> Result<Report, StudyError> {
    let sampled = sc.model_loop != LoopMode::Continuous;
    let period = sc.period_s();
    if let Some((lo, hi, n)) = opts.frequencies {
        check_frequencies(lo, hi, n, sampled.then_some(period))?;
    }
    let delay = sc.sensor_spec.delay_ticks;
    if sampled && delay > MAX_DELAY_TICKS {
        return Err(StudyError::Refused(format!(
            "{}: [sensor] delay_ticks = {delay}: analyze takes at most {MAX_DELAY_TICKS} ticks of \
             delay. The delay's own response is z^-d and costs nothing, but the closed loop's \
             poles (and the loop's matrices in the JSON) hold one state per tick, and their \
             eigenvalues are O(d^3) work that a signal cannot stop partway; analyse at most \
             {MAX_DELAY_TICKS} ticks (a longer control period counts the same delay in fewer)",
            sc.source.display()
        )));
    }
    check_stop(opts.stop)?;
    let rest = match opts.at {
        At::Rest => Some(rest_point(sc)?),
        At::Time(_) => None,
    };
    let model = sc.nominal.slider();
    let n = model.state_dim();
    let (sensor, delay) = if sampled {
        (linear::sensor(&sc.sensor_spec, n, period), delay as usize)
    } else {
        (linear::sensor(&Default::default(), n, period), 0)
    };
    let mut loops = Vec::new();
    let mut at_tick = None;
    for spec in pick_controllers(sc, &opts.controllers)? {
        check_stop(opts.stop)?;
        let ctrl = build_controller(spec, &sc.nominal)
            .map_err(|e| StudyError::Refused(format!("{}: {e}", spec.label)))?;
        let (op, k) = match (&rest, opts.at) {
            (Some(op), _) => (
                op.clone(),
                linear::controller(ctrl.as_ref(), &spec.label, op, period)?,
            ),
            (None, at) => {
                let (op, xi, reference, tick) =
                    moment::moment(sc, spec, t_of(at).unwrap_or(0.0), opts.stop)?;
                at_tick = Some(tick);
                let at = linear::ControllerPoint {
                    state: &op.state,
                    reference: &reference,
                    xi,
                    u: op.u,
                    period_s: period,
                };
                let k = linear::controller_at(ctrl.as_ref(), &spec.label, &at)?;
                (op, k)
            }
        };
        let (a, b) = linear::plant(model.as_ref(), &op)?;
        loops.push(loop_report(
            spec,
            model.relative_degree(),
            op,
            &k,
            (&a, &b),
            (&sensor, delay),
            (period, sampled),
            opts,
        )?);
    }
    check_stop(opts.stop)?;
    let operating_point = match (rest, loops.first()) {
        (Some(op), _) => op,
        (None, Some(l)) => l.operating_point.clone(),
        (None, None) => unreachable!("a scenario has a controller"),
    };
    let mut notes = scenario_notes(sc, sampled);
    let at_time_s = at_tick.map(|k| k as f64 * period);
    if let (Some(asked), Some(k), Some(t)) = (t_of(opts.at), at_tick, at_time_s)
        && (asked - t).abs() > 1e-9 * period
    {
        notes.push(format!(
            "--at t={}: not a control tick (T = {} s); frozen at the tick in force then, tick {k} at t = {} s",
            Num(asked),
            Num(period),
            Num(t)
        ));
    }
    Ok(Report {
        scenario: sc.name.clone(),
        operating_point,
        at_time_s,
        at_tick,
        period_s: period,
        loop_mode: if sampled { "sampled" } else { "continuous" },
        controllers: loops,
        notes,
    })
}

fn t_of(at: At) -> Option<f64> {
    match at {
        At::Rest => None,
        At::Time(t) => Some(t),
    }
}

/// One loop's report: the loop, its poles and margins, the table's response.
#[allow(clippy::too_many_arguments)]
fn loop_report(
    spec: &ControllerSpec,
    rho: usize,
    op: OperatingPoint,
    k: &linear::ControllerJacobian,
    plant: (&DMatrix<f64>, &DMatrix<f64>),
    (sensor, delay): (&linear::StateSpaceMimo, usize),
    (period_s, sampled): (f64, bool),
    opts: &Options<'_>,
) -> Result<LoopReport, StudyError> {
    let period = sampled.then_some(period_s);
    let sys = linear::loop_transfer(plant, k, sensor, delay, period);
    check_stop(opts.stop)?;
    let (poles, poles_z) = closed_poles(&sys);
    let stability = stability(&sys);
    check_stop(opts.stop)?;
    let (lo, hi) = search_range(&sys, &poles);
    let hints = margins::hints(&sys);
    let stopped = || opts.stop.is_some_and(|s| s.load(Ordering::Relaxed) != 0);
    let mut m = margins::margins_with(&|w| sys.response(w), lo, hi, &hints, &stopped)
        .ok_or_else(|| interrupted(opts.stop))?;
    if stability.verdict == "unstable" {
        m.withhold(&format!(
            "the closed loop is unstable ({})",
            stability.reason
        ));
    }
    let (flo, fhi, fnum) = opts.frequencies.unwrap_or_else(|| {
        // Below the control rate's Nyquist frequency even for a continuous loop, whose
        // measurement is of the sampled loop.
        let (lo, hi) = auto_frequencies(&m, &poles, Some(std::f64::consts::PI / period_s));
        (lo, hi, DEFAULT_FREQUENCIES)
    });
    let design_poles = Gains::new(rho, spec.order, spec.horizon_s)
        .ok()
        .filter(|_| spec.kind() != ngpc_core::control::ControllerKind::Pid)
        .map(|g| g.poles);
    let full = sys.realised();
    Ok(LoopReport {
        controller: spec.label.clone(),
        matrices: LoopMatrices {
            a: rows(&full.a),
            b: rows(&full.b),
            c: rows(&full.c),
            d: rows(&full.d),
            dt: full.sample_time_s,
        },
        operating_point: op,
        controller_state: k.has_state.then_some(k.xi),
        closed_loop_poles: poles,
        closed_loop_poles_z: poles_z,
        design_poles,
        stability,
        margins: m,
        linear: response(&sys, &log_space(flo, fhi, fnum)),
        measured: Vec::new(),
        system: Some(sys),
    })
}

/// The default injection amplitude: [`DEFAULT_AMPLITUDE_SHARE`] of `max(|u*|, k0·|Δr|/|G1|)`,
/// with Δr the reference's move from the initial output and k0 the first controller's design
/// gain (the u scale of the loop: what holds it, and what the step first asks for).
pub fn default_amplitude(sc: &Scenario, op: &OperatingPoint) -> f64 {
    let model = sc.nominal.slider();
    let n = model.state_dim();
    let x0 = sc.initial_state();
    let dr = (sc.reference.final_value() - model.output_of(&x0[..n])).abs();
    let k0 = sc
        .controllers
        .first()
        .and_then(|c| Gains::new(model.relative_degree(), c.order, c.horizon_s).ok())
        .map_or(0.0, |g| g.k[0]);
    let g1 = model.input_gain(&op.state).abs();
    let scale = op.u.abs().max(if g1 > 0.0 { k0 * dr / g1 } else { 0.0 });
    let a = DEFAULT_AMPLITUDE_SHARE * scale;
    if a.is_finite() && a > 0.0 { a } else { 0.01 }
}

/// Refuses to measure a slider whose effort limit is below the force that holds the point:
/// the loop would sit on the limit, with nothing of the injection passing.
fn check_effort(sc: &Scenario, op: &OperatingPoint) -> Result<(), StudyError> {
    if !sc.has_carriage() {
        return Ok(());
    }
    let hold = (op.u * sc.nominal.slider().kt_n_per_u()).abs();
    let limit = sc.slider.effort_limit_n;
    if hold >= limit {
        return Err(StudyError::Refused(format!(
            "{}: the effort limit {} N is not above the force that holds the operating point ({} N): the \
             actuator is saturated at rest, so no injection reaches the plant; raise effort_limit_n, or \
             analyse --linear-only",
            sc.source.display(),
            Num(limit),
            Num(hold)
        )));
    }
    Ok(())
}

/// A measured gain below this (1e-10 of the injection) is a carriage that did not move:
/// what is left of u_c's fundamental is rounding, and the point reads "stuck".
pub const STUCK_BELOW_DB: f64 = -200.0;

/// A measured point as reported: its phase put on the turn of the linear curve at its
/// frequency (so JSON, table and picture agree), a gain below [`STUCK_BELOW_DB`] made −∞
/// ("stuck"), and a point at which the effort limit cut u_plant (`saturated_fraction` > 0)
/// or whose window is not steady (`unreliable`, a start-up transient that swamps the
/// injection) given no gain or phase: what was measured there is not the loop.
fn settle_point(mut m: measure::Measured, linear: &[FrequencyPoint]) -> measure::Measured {
    if m.saturated_fraction > 0.0 || m.gain_db < STUCK_BELOW_DB || m.unreliable.is_some() {
        m.gain_db = f64::NEG_INFINITY;
        m.phase_deg = f64::NAN;
        m.loop_re = f64::NAN;
        m.loop_im = f64::NAN;
        return m;
    }
    if let Some(p) = linear.iter().find(|p| p.omega_rad_s == m.omega_rad_s)
        && p.phase_deg.is_finite()
        && m.phase_deg.is_finite()
    {
        m.phase_deg -= 360.0 * ((m.phase_deg - p.phase_deg) / 360.0).round();
    }
    m
}

/// The default amplitudes: [`default_amplitude`]; with Coulomb friction b0 on the slider
/// also `b0/(2·kt)`, `2·b0/kt` and `8·b0/kt` (below breakaway, near it, well above), where the
/// loop's amplitude dependence shows — sorted, the 5 % one dropped when below the friction
/// (the carriage would not move).
pub fn default_amplitudes(sc: &Scenario, op: &OperatingPoint) -> Vec<f64> {
    let base = default_amplitude(sc, op);
    let kt = sc.nominal.slider().kt_n_per_u().abs();
    if sc.coulomb_n > 0.0 && kt > 0.0 && sc.plants().contains(&PlantKind::Engine) {
        let b = sc.coulomb_n / kt;
        let mut v = vec![0.5 * b, 2.0 * b, 8.0 * b];
        if base > b {
            v.push(base);
        }
        v.sort_by(f64::total_cmp);
        v
    } else {
        vec![base]
    }
}

/// The time a measurement discards before its window: six time constants of the closed
/// loop's slowest pole (e⁻⁶ ≈ 0.25 % of the start-up transient left), within 0.2 to 30 s.
fn settle_s(poles: &[[f64; 2]]) -> f64 {
    let slowest = poles
        .iter()
        .map(|p| -p[0])
        .filter(|r| *r > 0.0)
        .fold(f64::INFINITY, f64::min);
    (6.0 / slowest).clamp(0.2, 30.0)
}

/// Measures each loop of `report` on `opts.plants` at its table's frequencies and each
/// amplitude, recorded by `rec` when given.
pub fn measure_loops(
    sc: &Scenario,
    report: &mut Report,
    opts: &Options<'_>,
    mut rec: Option<&mut measure::Recorder>,
) -> Result<(), StudyError> {
    if opts.plants.is_empty() {
        return Ok(());
    }
    if report.loop_mode == "continuous" {
        report.notes.push(
            "the measurement runs the sampled loop at T (an injection is held over each control period), the linearisation the continuous one: they part at high frequency; set model_loop = \"sampled\" to compare like with like".into(),
        );
    }
    let op = report.operating_point.clone();
    check_effort(sc, &op)?;
    let amplitudes = if opts.amplitudes.is_empty() {
        default_amplitudes(sc, &op)
    } else {
        opts.amplitudes.clone()
    };
    // Every controller's points and options first, so that the progress meter is planned for
    // the whole measurement before it starts.
    let work: Vec<(Vec<measure::Point>, measure::MeasureOptions<'_>)> = report
        .controllers
        .iter()
        .map(|lp| {
            let points: Vec<measure::Point> = amplitudes
                .iter()
                .flat_map(|&a| {
                    lp.linear.iter().map(move |f| measure::Point {
                        omega_rad_s: f.omega_rad_s,
                        amplitude: a,
                    })
                })
                .collect();
            let mopts = measure::MeasureOptions {
                settle_s: settle_s(&lp.closed_loop_poles),
                // More threads than points cannot help (and thousands would only cost memory).
                threads: opts.threads.min(points.len()),
                stop: opts.stop,
                ..Default::default()
            };
            (points, mopts)
        })
        .collect();
    ngpc_sim::progress::plan(
        work.iter()
            .map(|(p, o)| measure::planned_time_s(sc, p, o))
            .sum::<f64>()
            * opts.plants.len() as f64,
    );
    for (lp, (points, mopts)) in report.controllers.iter_mut().zip(work) {
        let spec = sc
            .controllers
            .iter()
            .find(|c| c.label == lp.controller)
            .expect("the report's controllers are the scenario's");
        for &plant in &opts.plants {
            let m = match rec.as_deref_mut() {
                Some(r) => r.measure(sc, spec, plant, &op, &points, &mopts)?,
                None => measure::measure(sc, spec, plant, &op, &points, &mopts)?,
            };
            lp.measured
                .extend(m.into_iter().map(|m| settle_point(m, &lp.linear)));
        }
    }
    Ok(())
}

/// `--frequencies LO:HI:N`: 0 < LO < HI, N ≥ 1, HI below the Nyquist frequency π/T of a
/// sampled loop.
pub fn check_frequencies(
    lo: f64,
    hi: f64,
    n: usize,
    period: Option<f64>,
) -> Result<(), StudyError> {
    let bad = |why: String| {
        StudyError::Refused(format!("--frequencies {}:{}:{n}: {why}", Num(lo), Num(hi)))
    };
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi >= lo) {
        return Err(bad(
            "LO and HI must be finite with 0 < LO <= HI (rad/s)".into()
        ));
    }
    if n == 0 || n > 10_000 {
        return Err(bad("N must be 1 to 10000".into()));
    }
    if let Some(t) = period {
        let nyq = std::f64::consts::PI / t;
        if hi >= nyq {
            return Err(bad(format!(
                "HI must be below the control rate's Nyquist frequency pi/T = {} rad/s (T = {} s)",
                Num(nyq),
                Num(t)
            )));
        }
    }
    Ok(())
}

impl Report {
    /// The table `ngpc analyze` prints.
    pub fn text(&self) -> String {
        let mut out = String::new();
        let op = &self.operating_point;
        let state: Vec<String> = op.state.iter().map(|v| Num(*v).to_string()).collect();
        let at = match self.at_time_s {
            None => "at rest".to_owned(),
            Some(t) => format!(
                "frozen at t = {} s (tick {}) of each run (the first's point)",
                Num(t),
                self.at_tick.unwrap_or(0)
            ),
        };
        out += &format!(
            "{}: {} loop, T = {} s, linearised {at}: output {}, state [{}], u = {}\n",
            self.scenario,
            self.loop_mode,
            Num(self.period_s),
            Num(op.output),
            state.join(", "),
            Num(op.u)
        );
        for n in &self.notes {
            out += &format!("note: {n}\n");
        }
        for l in &self.controllers {
            out += &l.text();
        }
        out
    }
}

/// Crossings shown in the table (the JSON lists them all).
const CROSSINGS_SHOWN: usize = 12;

/// A line listing crossings, the first [`CROSSINGS_SHOWN`] of them.
fn crossings_text(what: &str, items: impl ExactSizeIterator<Item = String>) -> String {
    let n = items.len();
    if n == 0 {
        return format!("  {what}: none\n");
    }
    let shown: Vec<String> = items.take(CROSSINGS_SHOWN).collect();
    let more = if n > CROSSINGS_SHOWN {
        format!(", and {} more (all in the JSON)", n - CROSSINGS_SHOWN)
    } else {
        String::new()
    };
    format!("  {what}: {n}: {}{more}\n", shown.join(", "))
}

fn opt(v: Option<f64>, unit: &str) -> String {
    v.map_or("inf".to_owned(), |v| format!("{} {unit}", Sig::new(v)))
}

/// What a gain crossing means: its phase margin, where L is on the unit circle, and which way
/// and how far its phase must turn to reach −1 (a crossing with L near +1 is far from −1
/// either way, not a loop about to go unstable).
fn gain_crossing_text(c: &margins::GainCrossing) -> String {
    let pm = c.phase_margin_deg;
    // ∠L = PM − 180°, wrapped to (−180°, 180°].
    let mut phase = pm - 180.0;
    if phase <= -180.0 {
        phase += 360.0;
    }
    let near_plus_one = if phase.abs() < 30.0 { ", near +1" } else { "" };
    let turn = if pm >= 0.0 { "lag" } else { "lead" };
    format!(
        "{} rad/s (PM {} deg: L at {} deg{near_plus_one}, {} deg more {turn} reaches -1)",
        Sig::new(c.omega_rad_s),
        Sig::new(pm),
        Sig::new(phase),
        Sig::new(pm.abs())
    )
}

/// `re ± im i` to the tables' digits.
fn complex_text(re: f64, im: f64) -> String {
    if im == 0.0 {
        return Sig::new(re).to_string();
    }
    let sign = if im < 0.0 { "-" } else { "+" };
    format!("{}{sign}{}i", Sig::new(re), Sig::new(im.abs()))
}

impl LoopReport {
    fn text(&self) -> String {
        let m = &self.margins;
        let mut out = format!("\n{}\n", self.controller);
        let op = &self.operating_point;
        let state: Vec<String> = op.state.iter().map(|v| Num(*v).to_string()).collect();
        out += &format!(
            "  at: output {}, state [{}], u = {}{}\n",
            Num(op.output),
            state.join(", "),
            Num(op.u),
            self.controller_state
                .map_or(String::new(), |x| format!(", controller state {}", Num(x)))
        );
        let st = &self.stability;
        if st.verdict == "unstable" {
            out += &format!("  UNSTABLE: {}\n", st.reason);
            out += "  gain, phase, delay and disk margins, Ms, Mt: none (an unstable loop has no margin)\n";
        } else {
            out += &format!("  stability: {}: {}\n", st.verdict, st.reason);
            out += &format!(
                "  gain margin   {} at {}\n  phase margin  {} at {}\n  delay margin  {}\n",
                opt(m.gain_margin_db, "dB"),
                opt(m.phase_crossover_rad_s, "rad/s"),
                opt(m.phase_margin_deg, "deg"),
                opt(m.gain_crossover_rad_s, "rad/s"),
                opt(m.delay_margin_s, "s"),
            );
            if let (Some(dm), Some(dp), Some(ms), Some(ms_w), Some(mt)) = (
                m.disk_margin,
                m.disk_phase_margin_deg,
                m.ms,
                m.ms_rad_s,
                m.mt,
            ) {
                out += &format!(
                    "  disk margin   {} (gain {}, phase +/-{} deg)\n  Ms {} at {} rad/s, Mt {}, bandwidth {}\n",
                    Sig::new(dm),
                    m.disk_gain_margin_db
                        .map_or("any".to_owned(), |g| format!("+/-{} dB", Sig::new(g))),
                    Sig::new(dp),
                    Sig::new(ms),
                    Sig::new(ms_w),
                    Sig::new(mt),
                    opt(m.bandwidth_rad_s, "rad/s"),
                );
            }
            out += &crossings_text(
                "gain crossings (|L| = 1)",
                m.gain_crossings.iter().map(gain_crossing_text),
            );
            out += &crossings_text(
                "phase crossings (-180 deg)",
                m.phase_crossings.iter().map(|c| {
                    format!(
                        "{} rad/s (GM {} dB)",
                        Sig::new(c.omega_rad_s),
                        Sig::new(c.gain_margin_db)
                    )
                }),
            );
        }
        let poles: Vec<String> = self
            .closed_loop_poles
            .iter()
            .map(|p| complex_text(p[0], p[1]))
            .collect();
        out += &format!("  closed-loop poles  {}\n", poles.join("  "));
        if let Some(d) = &self.design_poles {
            let d: Vec<String> = d.iter().map(|p| complex_text(p[0], p[1])).collect();
            out += &format!("  design poles       {}\n", d.join("  "));
        }
        for n in &m.notes {
            out += &format!("  note: {n}\n");
        }
        out += "  omega [rad/s]   |L| [dB]   phase [deg]\n";
        for p in &self.linear {
            out += &format!(
                "  {:>13}  {:>9}  {:>12}\n",
                Sig::new(p.omega_rad_s),
                Sig::new(p.gain_db),
                Sig::new(p.phase_deg)
            );
        }
        if !self.measured.is_empty() {
            out += &self.measured_text();
        }
        out
    }

    /// The measured points beside the linear prediction at their frequency (the measured
    /// phase on the turn nearest the linear one).
    fn measured_text(&self) -> String {
        let mut out = String::from(
            "  measured (stepped sine): plant  amplitude  omega [rad/s]  |L| [dB] (linear)  phase [deg] (linear)  distortion\n",
        );
        for m in &self.measured {
            let lin = self.linear.iter().find(|p| p.omega_rad_s == m.omega_rad_s);
            let (lg, lp) = lin.map_or((f64::NAN, f64::NAN), |p| (p.gain_db, p.phase_deg));
            let row = if let Some(why) = &m.unreliable {
                format!("    unreliable: {why} (linear {} dB)", Sig::new(lg))
            } else if m.saturated_fraction > 0.0 {
                format!(
                    "    saturated: the effort limit cut u_plant at {} % of the window's ticks (linear {} dB)",
                    Sig::digits(100.0 * m.saturated_fraction, 2).trim(),
                    Sig::new(lg)
                )
            } else if m.gain_db.is_finite() {
                let ph = m.phase_deg;
                format!(
                    "{:>9} ({:>8})  {:>10} ({:>9})  {:>9}",
                    Sig::new(m.gain_db),
                    Sig::new(lg),
                    Sig::new(ph),
                    Sig::new(lp),
                    Sig::new(m.distortion)
                )
            } else {
                format!(
                    "    stuck: the controller's u has no fundamental (linear {} dB)",
                    Sig::new(lg)
                )
            };
            out += &format!(
                "  {:>6} {:>10} {:>14}  {row}\n",
                m.plant.name(),
                Sig::new(m.amplitude),
                Sig::new(m.omega_rad_s)
            );
        }
        out
    }
}
