//! `ngpc analyze` on an arm scenario: each controller's loop linearised at rest, broken at one
//! joint's input at a time with the other joints' loops closed, and that loop's margins.
//!
//! **The loop.** The continuous-time loop of the paper's design, as the model plant's
//! continuous loop runs it: the plant is the true chain `M(q) q̈ + C(q, q̇) q̇ + g(q) + B q̇ = τ`
//! (B the URDF's damping where the scenario has it on; Coulomb friction and joint limits,
//! which have no linearisation, left out), the controller its law `τ_c = law(q, q̇, z)` with
//! its state's rate `ż = rate(q, q̇, z, τ)`. The sampled loop at the control period adds about
//! ωT/2 of phase lag at a crossover ω (0.9° at 30 rad/s and 1 ms), not included.
//!
//! **The rest point.** References held at the start pose; the rest point `(q*, z*)` is where
//! the plant is at rest under the controller (`τ_c = g(q*)`, `ż = 0`): where the continuous loop
//! on the model plant comes to rest from the start pose (run 30 s), made exact by Newton's
//! method (damped); from the start pose itself when that loop does not come to rest. NGPC on a model that differs from
//! the plant rests away from the start pose (its offset); the integral forms at it.
//!
//! **Broken at joint i** (the convention of a loop broken at one plant input with the others
//! closed, as a multi-loop margin is read): the plant's input i is a free signal w, its other
//! inputs are the controller's outputs; `L_i(s) = −τ_c,i(s)/w(s)` in negative feedback, so the
//! loop closes at `w = τ_c,i` and `L_i = −1` is the edge of stability. Its margins are the
//! SISO ones of [`crate::analyze::margins`] (python-control's conventions). The Jacobians are
//! central differences of the controller's and the plant's own functions (steps 1e-6 of each
//! quantity's scale: errors near 1e-10 relative).

use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{Complex, DMatrix};

use crate::StudyError;
use crate::analyze::linear::StateSpace;
use crate::analyze::margins::{self, Margins};
use crate::analyze::stability;
use ngpc_core::arm::{ArmController, ArmRef};
use ngpc_core::rigid::{Chain, MAX_DOF};
use ngpc_scenario::arm::{ArmScenario, joint_unit};

/// One loop broken at a joint's input.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ArmLoop {
    /// The joint.
    pub joint: String,
    /// Its effort unit (N·m or N): the unit of w and τ_c,i.
    pub effort_unit: &'static str,
    /// The margins of L_i.
    #[serde(flatten)]
    pub margins: Margins,
}

/// One controller's loop.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ArmLoopReport {
    /// The controller's label.
    pub controller: String,
    /// Its law.
    pub kind: String,
    /// The rest point's joint positions (rad or m).
    pub rest: Vec<f64>,
    /// The efforts there.
    pub rest_effort: Vec<f64>,
    /// The controller's state there (empty for a law without one).
    pub rest_state: Vec<f64>,
    /// `stable`, `marginal` or `unstable` (the loop with every joint closed).
    pub stability: String,
    /// Which poles decide it.
    pub stability_reason: String,
    /// The closed loop's poles, `[re, im]` in 1/s.
    pub poles: Vec<[f64; 2]>,
    /// Each joint's loop.
    pub loops: Vec<ArmLoop>,
}

/// The analysis of an arm scenario.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ArmAnalysis {
    /// The scenario.
    pub scenario: String,
    /// The loop and the convention, in words.
    pub convention: &'static str,
    /// Each controller's.
    pub controllers: Vec<ArmLoopReport>,
}

/// The convention, as the report states it.
pub const CONVENTION: &str = "continuous-time loop at rest at the start pose (the references \
    held there), the true chain with its damping, no Coulomb friction; each loop broken at one \
    joint's input with the others closed, L_i = -tau_c,i / w in negative feedback";

/// What the linearisation needs: the controller (its state set as asked), the true chain, the
/// damping and the reference.
struct Loop<'a> {
    ctrl: ArmController,
    truth: &'a Chain,
    damping: [f64; MAX_DOF],
    r: ArmRef,
    n: usize,
    states: usize,
}

impl Loop<'_> {
    fn tau(&mut self, q: &[f64], qd: &[f64], z: &[f64]) -> Vec<f64> {
        let mut s = [0.0; MAX_DOF];
        s[..self.states].copy_from_slice(z);
        self.ctrl.set_state(&s);
        self.ctrl.law(q, qd, &self.r).tau[..self.n].to_vec()
    }

    fn zdot(
        &mut self,
        q: &[f64],
        qd: &[f64],
        z: &[f64],
        tau: &[f64],
    ) -> Result<Vec<f64>, StudyError> {
        let mut s = [0.0; MAX_DOF];
        s[..self.states].copy_from_slice(z);
        self.ctrl.set_state(&s);
        let r = self
            .ctrl
            .rate(q, qd, &self.r, tau)
            .map_err(|e| StudyError::Refused(e.to_string()))?;
        Ok(r[..self.states].to_vec())
    }

    /// q̈ of the true chain under τ (its damping on).
    fn qdd(&self, q: &[f64], qd: &[f64], tau: &[f64]) -> Result<Vec<f64>, StudyError> {
        let n = self.n;
        let m = self.truth.mass_matrix(q);
        let b = self.truth.bias(q, qd);
        let mm = DMatrix::from_fn(n, n, |i, j| m[i][j]);
        let rhs = nalgebra::DVector::from_fn(n, |i, _| tau[i] - b[i] - self.damping[i] * qd[i]);
        let x = mm
            .cholesky()
            .ok_or_else(|| {
                StudyError::Refused("the true M(q) does not factor at the rest point".into())
            })?
            .solve(&rhs);
        Ok(x.iter().copied().collect())
    }
}

/// A function of a point, as [`jacobian`] differentiates it.
type Map<'f> = dyn FnMut(&[f64]) -> Result<Vec<f64>, StudyError> + 'f;

/// Entries of a Jacobian below this fraction of its largest are rounding, set to 0: central
/// differences with steps 1e-6 leave about 1e-10 of |f| where a derivative is 0 (a joint
/// whose axis is vertical has no gravity stiffness), and such a residue would turn a double
/// integrator's L(0) = ∞ into ±1e12 with a phase crossing there.
const JACOBIAN_FLOOR: f64 = 1e-8;

/// The columns of the Jacobian of `f` at `x`, by central differences with steps `h`, entries
/// under [`JACOBIAN_FLOOR`] of the largest set to 0.
fn jacobian(x: &[f64], h: &[f64], f: &mut Map<'_>) -> Result<DMatrix<f64>, StudyError> {
    let f0 = f(x)?;
    let mut j = DMatrix::zeros(f0.len(), x.len());
    let mut xp = x.to_vec();
    for k in 0..x.len() {
        xp[k] = x[k] + h[k];
        let up = f(&xp)?;
        xp[k] = x[k] - h[k];
        let down = f(&xp)?;
        xp[k] = x[k];
        for i in 0..f0.len() {
            j[(i, k)] = (up[i] - down[i]) / (2.0 * h[k]);
        }
    }
    let floor = JACOBIAN_FLOOR * j.amax();
    j.iter_mut()
        .filter(|v| v.abs() < floor)
        .for_each(|v| *v = 0.0);
    Ok(j)
}

fn steps(x: &[f64]) -> Vec<f64> {
    x.iter().map(|v| 1e-6 * v.abs().max(1.0)).collect()
}

/// How long the loop is run to find where it rests, s.
const SETTLE_S: f64 = 30.0;

/// Where the loop of controller `c` comes to rest with the references held at the start pose:
/// the continuous loop on the model plant (the true chain) run for [`SETTLE_S`] from the start
/// pose; `None` when it has not come to rest by then (|q̇| above 1e-6) or did not run.
fn settle(
    sc: &ArmScenario,
    c: &ngpc_scenario::arm::ArmControllerSpec,
    states: usize,
) -> Option<(Vec<f64>, Vec<f64>)> {
    use ngpc_sim::arm::{ArmJob, JointReference, run_arm_continuous};
    let n = sc.spec.dof();
    let refs: Vec<JointReference> = (0..n)
        .map(|i| {
            JointReference::Path(ngpc_core::reference::Reference::Step {
                amplitude: 0.0,
                time_s: 0.0,
                initial: sc.start[i],
            })
        })
        .collect();
    let mut ctrl = ArmController::new(sc.nominal, c.form, c.design).ok()?;
    let mut plant = crate::arm::model_plant(sc);
    let mut job = ArmJob {
        references: &refs,
        loads: &[],
        nominal: &sc.nominal,
        period_steps: 1,
        duration_s: SETTLE_S,
        mode: ngpc_sim::LoopMode::Continuous,
        keep_trace: false,
        poses_every: 0,
        stop: None,
        sink: None,
        sensors: &[],
        seed: 0,
    };
    ngpc_sim::progress::plan(SETTLE_S);
    let trace = run_arm_continuous(&mut plant, &mut ctrl, &mut job).ok()?;
    let last = trace.last?;
    if !(0..n).all(|i| last.qd[i].abs() < 1e-6) {
        return None;
    }
    Some((last.q[..n].to_vec(), ctrl.state()[..states].to_vec()))
}

/// The rest point `(q*, z*)` by Newton's method (damped) from `guess`, or from the start pose
/// and the bumpless start without one.
fn rest_point(
    l: &mut Loop<'_>,
    q0: &[f64],
    guess: Option<(Vec<f64>, Vec<f64>)>,
) -> Result<(Vec<f64>, Vec<f64>), StudyError> {
    let (n, ns) = (l.n, l.states);
    let zero = vec![0.0; n];
    let mut x: Vec<f64> = match guess {
        Some((q, z)) => q.into_iter().chain(z).collect(),
        None => {
            l.ctrl.start(q0, &zero, &l.r);
            q0.iter()
                .copied()
                .chain(l.ctrl.state()[..ns].iter().copied())
                .collect()
        }
    };
    let residual = |l: &mut Loop<'_>, x: &[f64]| -> Result<Vec<f64>, StudyError> {
        let (q, z) = x.split_at(n);
        let tau = l.tau(q, &zero, z);
        let mut r = l.qdd(q, &zero, &tau)?;
        r.extend(l.zdot(q, &zero, z, &tau)?);
        Ok(r)
    };
    let norm = |r: &[f64]| r.iter().map(|v| v.abs()).fold(0.0, f64::max);
    for _ in 0..100 {
        let r = residual(l, &x)?;
        let size = norm(&r);
        if size < 1e-12 {
            return Ok((x[..n].to_vec(), x[n..].to_vec()));
        }
        let j = jacobian(&x, &steps(&x), &mut |y| residual(l, y))?;
        let dx = j
            .lu()
            .solve(&nalgebra::DVector::from_vec(r))
            .ok_or_else(|| {
                StudyError::Refused(
                    "no isolated rest point near the start pose (the Jacobian at it is singular)"
                        .into(),
                )
            })?;
        // Damped: the step halved until the residual shrinks (from far away a full Newton
        // step on the chain's trigonometry can overshoot).
        let mut t = 1.0;
        loop {
            let y: Vec<f64> = x.iter().zip(dx.iter()).map(|(xi, d)| xi - t * d).collect();
            if norm(&residual(l, &y)?) < size || t < 1e-6 {
                x = y;
                break;
            }
            t *= 0.5;
        }
    }
    Err(StudyError::Refused(
        "no rest point near the start pose: Newton's method did not converge in 100 steps".into(),
    ))
}

/// The loop broken at joint `i`: A, B, C of `L_i = −τ_c,i / w`, from the Jacobians.
struct Jacobians {
    /// ∂τ_c/∂[q, q̇, z].
    k: DMatrix<f64>,
    /// ∂q̈/∂[q, q̇], ∂q̈/∂τ.
    f: DMatrix<f64>,
    ft: DMatrix<f64>,
    /// ∂ż/∂[q, q̇, z], ∂ż/∂τ.
    r: DMatrix<f64>,
    rt: DMatrix<f64>,
}

fn jacobians(l: &mut Loop<'_>, q: &[f64], z: &[f64]) -> Result<Jacobians, StudyError> {
    let (n, ns) = (l.n, l.states);
    let zero = vec![0.0; n];
    let tau0 = l.tau(q, &zero, z);
    let mut x: Vec<f64> = q.to_vec();
    x.extend_from_slice(&zero);
    x.extend_from_slice(z);
    let k = jacobian(&x, &steps(&x), &mut |y| {
        Ok(l.tau(&y[..n], &y[n..2 * n], &y[2 * n..]))
    })?;
    let mut xs = q.to_vec();
    xs.extend_from_slice(&zero);
    let f = jacobian(&xs, &steps(&xs), &mut |y| l.qdd(&y[..n], &y[n..], &tau0))?;
    let ft = jacobian(&tau0, &steps(&tau0), &mut |t| l.qdd(q, &zero, t))?;
    let (r, rt) = if ns > 0 {
        (
            jacobian(&x, &steps(&x), &mut |y| {
                l.zdot(&y[..n], &y[n..2 * n], &y[2 * n..], &tau0)
            })?,
            jacobian(&tau0, &steps(&tau0), &mut |t| l.zdot(q, &zero, z, t))?,
        )
    } else {
        (DMatrix::zeros(0, 2 * n), DMatrix::zeros(0, n))
    };
    Ok(Jacobians { k, f, ft, r, rt })
}

/// The state space of the loop broken at joint `i` (`None`: every joint closed, as `A` alone
/// with B and C of joint 0, for the poles).
fn broken(j: &Jacobians, n: usize, ns: usize, i: Option<usize>) -> StateSpace {
    let size = 2 * n + ns;
    // τ_p = P τ_c + e_i w, P = I − e_i e_iᵀ (I when none is broken).
    let mut p = DMatrix::<f64>::identity(n, n);
    if let Some(i) = i {
        p[(i, i)] = 0.0;
    }
    let pk = &p * &j.k;
    let mut a = DMatrix::zeros(size, size);
    for r in 0..n {
        a[(r, n + r)] = 1.0;
    }
    let mut fx = DMatrix::zeros(n, size);
    fx.view_mut((0, 0), (n, 2 * n)).copy_from(&j.f);
    let fx = fx + &j.ft * &pk;
    a.view_mut((n, 0), (n, size)).copy_from(&fx);
    if ns > 0 {
        let rx = &j.r + &j.rt * &pk;
        a.view_mut((2 * n, 0), (ns, size)).copy_from(&rx);
    }
    let col = i.unwrap_or(0);
    let mut b = DMatrix::zeros(size, 1);
    b.view_mut((n, 0), (n, 1)).copy_from(&j.ft.column(col));
    if ns > 0 {
        b.view_mut((2 * n, 0), (ns, 1)).copy_from(&j.rt.column(col));
    }
    let c = DMatrix::from_fn(1, size, |_, k| -j.k[(col, k)]);
    StateSpace {
        a,
        b,
        c,
        d: DMatrix::zeros(1, 1),
        sample_time_s: None,
        delay_ticks: 0,
    }
}

/// The loop transfer `L_i(jω)` of controller `label` broken at joint `i`, for tests and
/// pictures: the state space [`analyze`] reads its margins from.
pub fn loop_at(
    sc: &ArmScenario,
    label: &str,
    i: usize,
) -> Result<(StateSpace, Vec<f64>), StudyError> {
    let c = sc
        .controllers
        .iter()
        .find(|c| c.label == label)
        .ok_or_else(|| StudyError::Refused(format!("no controller labelled {label}")))?;
    let (mut l, q0) = loop_of(sc, c)?;
    let guess = settle(sc, c, l.states);
    let (q, z) = rest_point(&mut l, &q0, guess)?;
    let j = jacobians(&mut l, &q, &z)?;
    Ok((broken(&j, l.n, l.states, Some(i)), q))
}

fn loop_of<'a>(
    sc: &'a ArmScenario,
    c: &ngpc_scenario::arm::ArmControllerSpec,
) -> Result<(Loop<'a>, Vec<f64>), StudyError> {
    let n = sc.spec.dof();
    let ctrl = ArmController::new(sc.nominal, c.form, c.design)
        .map_err(|e| StudyError::Refused(format!("{}: {e}", c.label)))?;
    let mut damping = [0.0; MAX_DOF];
    if sc.damping {
        for (d, j) in damping.iter_mut().zip(&sc.spec.joints) {
            *d = j.damping;
        }
    }
    let r = ArmRef {
        q: sc.start,
        ..Default::default()
    };
    let states = if c.form.has_state() { n } else { 0 };
    Ok((
        Loop {
            ctrl,
            truth: &sc.plant_chain,
            damping,
            r,
            n,
            states,
        },
        sc.start[..n].to_vec(),
    ))
}

/// The margins' search range: three decades below the slowest closed-loop pole to three above
/// the fastest. (The open loop's poles are not used: a joint that gravity does not load is a
/// double integrator, whose poles at 0 come out of the central differences as ±1e-5 or so,
/// and a search down there would find a phase crossing of rounding.)
fn range(poles: &[[f64; 2]]) -> (f64, f64) {
    let mags: Vec<f64> = poles
        .iter()
        .map(|p| p[0].hypot(p[1]))
        .filter(|r| *r > 1e-9 && r.is_finite())
        .collect();
    let lo = mags.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = mags.iter().copied().fold(0.0, f64::max);
    if lo.is_finite() && hi > 0.0 {
        (lo * 1e-3, hi * 1e3)
    } else {
        (1e-3, 1e4)
    }
}

/// The report of a controller whose loop has no rest point near the start pose.
fn no_rest_point(
    sc: &ArmScenario,
    c: &ngpc_scenario::arm::ArmControllerSpec,
    e: &StudyError,
) -> ArmLoopReport {
    ArmLoopReport {
        controller: c.label.clone(),
        kind: c.form.name().to_owned(),
        rest: Vec::new(),
        rest_effort: Vec::new(),
        rest_state: Vec::new(),
        stability: "no rest point".to_owned(),
        stability_reason: format!(
            "{e}: the loop has no equilibrium near the start pose to linearise at (a model far \
             from the plant, or a law that does not hold it); `ngpc run {} --plant model \
             --controller {}` shows where it goes",
            sc.source.display(),
            c.label
        ),
        poles: Vec::new(),
        loops: Vec::new(),
    }
}

/// Analyses each controller (or those labelled in `only`): its rest point, its closed-loop
/// poles and stability, and each joint's loop's margins. A signal set in `stop` stops it.
pub fn analyze(
    sc: &ArmScenario,
    only: &[String],
    stop: Option<&AtomicUsize>,
) -> Result<ArmAnalysis, StudyError> {
    crate::arm::check_labels(sc, only)?;
    let stopped = || stop.is_some_and(|s| s.load(Ordering::Relaxed) != 0);
    let mut out = Vec::new();
    for c in sc
        .controllers
        .iter()
        .filter(|c| only.is_empty() || only.contains(&c.label))
    {
        let (mut l, q0) = loop_of(sc, c)?;
        let guess = settle(sc, c, l.states);
        let settled = guess.is_some();
        let (q, z) = match rest_point(&mut l, &q0, guess) {
            Ok(p) => p,
            Err(e) => {
                // This controller's loop has no rest point to linearise at; the others are
                // still analysed.
                out.push(no_rest_point(sc, c, &e));
                continue;
            }
        };
        let zero = vec![0.0; l.n];
        let tau = l.tau(&q, &zero, &z);
        let j = jacobians(&mut l, &q, &z)?;
        let whole = broken(&j, l.n, l.states, None);
        let poles: Vec<[f64; 2]> = StateSpace::eigenvalues(&whole.a)
            .iter()
            .map(|p: &Complex<f64>| [p.re, p.im])
            .collect();
        // The loop with every joint closed is `whole.a`; as a broken system's closed loop it
        // is A − B·C of any joint's.
        let st = stability(&broken(&j, l.n, l.states, Some(0)));
        let mut loops = Vec::new();
        for (i, joint) in sc.spec.joints.iter().enumerate() {
            let sys = broken(&j, l.n, l.states, Some(i));
            let (lo, hi) = range(&poles);
            let hints = margins::hints(&sys);
            // A joint that gravity does not load is a double integrator with its loop open:
            // A is singular and L(0) infinite (no phase there), which an LU solve gives as
            // ±1e12 of rounding.
            let sv = sys.a.clone().svd(false, false).singular_values;
            let singular = sv.min() <= 1e-10 * sv.max();
            let l = |w: f64| {
                if w == 0.0 && singular {
                    Complex::new(f64::INFINITY, 0.0)
                } else {
                    sys.response(w)
                }
            };
            let mut m = margins::margins_with(&l, lo, hi, &hints, &stopped).ok_or(
                StudyError::Interrupted(stop.map_or(2, |s| s.load(Ordering::Relaxed) as i32)),
            )?;
            if st.verdict == "unstable" {
                m.withhold(&format!("the closed loop is unstable ({})", st.reason));
            }
            loops.push(ArmLoop {
                joint: joint.name.clone(),
                effort_unit: joint_unit(joint.kind).1,
                margins: m,
            });
        }
        out.push(ArmLoopReport {
            controller: c.label.clone(),
            kind: c.form.name().to_owned(),
            rest: q,
            rest_effort: tau,
            rest_state: z,
            stability: st.verdict.to_owned(),
            stability_reason: if settled {
                st.reason
            } else {
                format!(
                    "{}; the loop did not come to rest on the model plant in {SETTLE_S} s: this \
                     is the rest point Newton's method found from the start pose, which the loop \
                     may never reach",
                    st.reason
                )
            },
            poles,
            loops,
        });
    }
    Ok(ArmAnalysis {
        scenario: sc.name.clone(),
        convention: CONVENTION,
        controllers: out,
    })
}
