//! Stability margins of a loop transfer `L(jω)` broken at the plant input (negative feedback):
//! gain and phase margins with their crossovers, the delay margin, the symmetric disk margin,
//! the peaks of `S = 1/(1 + L)` and `T = L/(1 + L)`, and the closed-loop bandwidth.
//!
//! Every crossing is looked for, not only those a fixed grid happens to straddle: the grid is
//! a dense logarithmic one, with points added around each lightly damped pole of L (a
//! resonance ζ = 1e-4 wide lies between two points of any fixed grid) and at each gain
//! crossing the state-space model itself gives ([`hints`]: the imaginary eigenvalues of the
//! Hamiltonian matrix of `|L(jω)| = 1`, via the bilinear map for a sampled loop), then each
//! interval split in two until the phase turns less than [`MAX_TURN_DEG`] and the gain moves
//! less than [`MAX_STEP_DB`] across it. Crossings are then the sign changes over that grid,
//! refined by bisection in log ω to 1e-13 relative; peaks are refined by golden-section search
//! around the grid's largest value. Conventions follow python-control's `stability_margins`:
//! the phase margin is `180° + ∠L` at a gain crossover, wrapped to (−180°, 180°], the smallest
//! in magnitude when there are several; the gain margin is `1/|L|` at a phase crossover
//! (∠L = −180°), in dB, the one nearest 0 dB; the delay margin is the smallest over the gain
//! crossovers of the lag that takes L there to −1, over ω. Every crossing is listed
//! ([`Margins::gain_crossings`], [`Margins::phase_crossings`]).

use nalgebra::{Complex, DMatrix};

use super::linear::StateSpace;

/// Points of the search grid (log-spaced) before it is refined.
pub const GRID_POINTS: usize = 4000;

/// The grid is refined until the phase of L turns less than this across each interval, deg.
pub const MAX_TURN_DEG: f64 = 10.0;

/// ... and its gain moves less than this, dB.
pub const MAX_STEP_DB: f64 = 3.0;

/// The refined grid holds at most this many points (a bound on the work whatever L is).
pub const MAX_GRID_POINTS: usize = 400_000;

/// A gain crossing: |L| = 1.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct GainCrossing {
    /// ω in rad/s.
    pub omega_rad_s: f64,
    /// 180° + ∠L there, wrapped to (−180°, 180°].
    pub phase_margin_deg: f64,
    /// The continuous delay that takes L there to −1, s.
    pub delay_margin_s: f64,
}

/// A phase crossing: L real and negative (∠L = −180°).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PhaseCrossing {
    /// ω in rad/s.
    pub omega_rad_s: f64,
    /// −20·log10|L| there, dB.
    pub gain_margin_db: f64,
}

/// The margins of one loop.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Margins {
    /// Gain margin in dB (`None`: the phase never crosses −180°, or the loop is unstable).
    pub gain_margin_db: Option<f64>,
    /// Its phase-crossover frequency in rad/s.
    pub phase_crossover_rad_s: Option<f64>,
    /// Phase margin in degrees (`None`: |L| never crosses 1, or the loop is unstable).
    pub phase_margin_deg: Option<f64>,
    /// Its gain-crossover frequency in rad/s.
    pub gain_crossover_rad_s: Option<f64>,
    /// Delay margin in s (`None` with the phase margin).
    pub delay_margin_s: Option<f64>,
    /// Symmetric disk margin α = 1/max|S − 1/2| (skew σ = 0); `None` for an unstable loop.
    pub disk_margin: Option<f64>,
    /// The gain variation the disk margin allows, in dB: `±20·log10((2 + α)/(2 − α))`
    /// (`None` for α ≥ 2: any gain; or for an unstable loop).
    pub disk_gain_margin_db: Option<f64>,
    /// The phase variation it allows in degrees: `±2·atan(α/2)`.
    pub disk_phase_margin_deg: Option<f64>,
    /// Ms = max|S|.
    pub ms: Option<f64>,
    /// Where |S| peaks, rad/s.
    pub ms_rad_s: Option<f64>,
    /// Mt = max|T|.
    pub mt: Option<f64>,
    /// The closed-loop bandwidth: the first ω where |T| falls 3 dB below |T| at the grid's
    /// lowest frequency (`None` if it never does within the grid).
    pub bandwidth_rad_s: Option<f64>,
    /// Every gain crossing found, by frequency.
    pub gain_crossings: Vec<GainCrossing>,
    /// Every phase crossing found, by frequency.
    pub phase_crossings: Vec<PhaseCrossing>,
    /// Why a value is missing, and other remarks.
    pub notes: Vec<String>,
}

impl Margins {
    /// Takes out every margin, peak, crossing and the bandwidth (they describe a stable loop,
    /// and would read as health for one that is not), saying why.
    pub fn withhold(&mut self, why: &str) {
        *self = Margins::default();
        self.notes.push(format!(
            "no margin is given (gain, phase, delay, disk, Ms, Mt, bandwidth: null): {why}"
        ));
    }
}

/// Where to look harder: frequencies the state-space model says matter.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Hints {
    /// Candidate gain crossings, rad/s.
    pub gain_crossings: Vec<f64>,
    /// Lightly damped poles of L: (ω, half-width), rad/s.
    pub resonances: Vec<(f64, f64)>,
}

fn phase_deg(l: Complex<f64>) -> f64 {
    l.im.atan2(l.re).to_degrees()
}

/// Bisection in log ω for a sign change of `f` between `lo` and `hi`.
fn bisect(f: &dyn Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let flo = f(lo);
    for _ in 0..200 {
        let mid = (lo * hi).sqrt();
        if (hi - lo) <= 1e-13 * hi {
            break;
        }
        if (f(mid) > 0.0) == (flo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo * hi).sqrt()
}

/// The maximum of `f` near grid point `i` (golden section in log ω between its neighbours).
fn peak(f: &dyn Fn(f64) -> f64, grid: &[f64], i: usize) -> (f64, f64) {
    let (mut a, mut b) = (
        grid[i.saturating_sub(1)].ln(),
        grid[(i + 1).min(grid.len() - 1)].ln(),
    );
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let fl = |x: f64| f(x.exp());
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    for _ in 0..100 {
        if fl(c) > fl(d) {
            b = d;
        } else {
            a = c;
        }
        c = b - g * (b - a);
        d = a + g * (b - a);
    }
    let w = ((a + b) / 2.0).exp();
    let best = f(w).max(f(grid[i]));
    (if f(w) >= f(grid[i]) { w } else { grid[i] }, best)
}

/// The frequencies the state-space model of `sys` says to look at: its gain crossings from
/// the Hamiltonian matrix, and its lightly damped poles. The delay (gain 1) does not move a
/// gain crossing; its phase is followed by the grid's refinement.
pub fn hints(sys: &StateSpace) -> Hints {
    let mut h = Hints::default();
    let n = sys.a.nrows();
    if n == 0 {
        return h;
    }
    for p in StateSpace::eigenvalues(&sys.a) {
        let s = match sys.sample_time_s {
            None => p,
            Some(t) if p.norm() > 0.0 => p.ln() / t,
            Some(_) => continue,
        };
        if s.im > 0.0 && s.re.abs() < 0.5 * s.im {
            h.resonances.push((s.im, s.re.abs().max(1e-12 * s.im)));
        }
    }
    // The continuous system whose |G(jν)| is |L| at the frequency ω(ν).
    let (a, b, c, d, to_omega): (_, _, _, f64, Box<dyn Fn(f64) -> f64>) = match sys.sample_time_s {
        None => (
            sys.a.clone(),
            sys.b.clone(),
            sys.c.clone(),
            sys.d[(0, 0)],
            Box::new(|nu| nu),
        ),
        Some(t) => {
            // z = (1 + s)/(1 − s): e^{jθ} ↦ s = j·tan(θ/2), exact.
            let m = &sys.a + DMatrix::identity(n, n);
            let Some(mi) = m.try_inverse() else {
                return h;
            };
            let r2 = std::f64::consts::SQRT_2;
            let ac = &mi * (&sys.a - DMatrix::identity(n, n));
            let bc = &mi * &sys.b * r2;
            let cc = &sys.c * &mi * r2;
            let dc = sys.d[(0, 0)] - (&sys.c * &mi * &sys.b)[(0, 0)];
            (ac, bc, cc, dc, Box::new(move |nu: f64| 2.0 * nu.atan() / t))
        }
    };
    // |G(jν)| = 1 ⟺ jν is an eigenvalue of H (Boyd, Balakrishnan and Kabamba 1989), with
    // r = d² − 1: H = [[A − (d/r)·B·C, −B·Bᵀ/r], [Cᵀ·C/r, −Aᵀ + (d/r)·Cᵀ·Bᵀ]].
    let r = d * d - 1.0;
    if r.abs() < 1e-12 {
        return h;
    }
    let mut hm = DMatrix::zeros(2 * n, 2 * n);
    hm.view_mut((0, 0), (n, n))
        .copy_from(&(&a - &b * &c * (d / r)));
    hm.view_mut((0, n), (n, n))
        .copy_from(&(&b * b.transpose() * (-1.0 / r)));
    hm.view_mut((n, 0), (n, n))
        .copy_from(&(c.transpose() * &c * (1.0 / r)));
    hm.view_mut((n, n), (n, n))
        .copy_from(&(-a.transpose() + c.transpose() * b.transpose() * (d / r)));
    if !hm.iter().all(|v| v.is_finite()) {
        return h;
    }
    let scale = hm.norm();
    for lam in StateSpace::eigenvalues(&hm) {
        if lam.im > 0.0 && lam.re.abs() <= 1e-3 * lam.im + 1e-9 * scale {
            let w = to_omega(lam.im);
            if w.is_finite() && w > 0.0 {
                h.gain_crossings.push(w);
            }
        }
    }
    h
}

/// The margins of `l` over `[lo, hi]` rad/s (no hints, not interruptible).
pub fn margins(l: &dyn Fn(f64) -> Complex<f64>, lo: f64, hi: f64) -> Margins {
    margins_with(l, lo, hi, &Hints::default(), &|| false).expect("never stopped")
}

/// Work between two looks at `stop`.
const EVALS_PER_LOOK: usize = 256;

/// The grid of [`margins_with`]: log-spaced, the hints' points added, then refined; with L at
/// each point. `None` when `stop` says so.
fn grid(
    l: &dyn Fn(f64) -> Complex<f64>,
    lo: f64,
    hi: f64,
    hints: &Hints,
    stop: &dyn Fn() -> bool,
) -> Option<(Vec<f64>, Vec<Complex<f64>>)> {
    let mut w: Vec<f64> = (0..GRID_POINTS)
        .map(|i| lo * (hi / lo).powf(i as f64 / (GRID_POINTS - 1) as f64))
        .collect();
    for &(wr, half) in &hints.resonances {
        w.push(wr);
        let mut off = 0.05 * half;
        while off < 0.5 * wr {
            w.push(wr - off);
            w.push(wr + off);
            off *= 1.3;
        }
    }
    for &wc in &hints.gain_crossings {
        w.push(wc);
        for e in [1e-9, 1e-7, 1e-5, 1e-3] {
            w.push(wc * (1.0 - e));
            w.push(wc * (1.0 + e));
        }
    }
    w.retain(|x| *x >= lo && *x <= hi && x.is_finite());
    // The ends themselves: lo·(hi/lo)^1 can round an ulp past hi and be dropped above, and a
    // sampled loop's last point (a hair below its Nyquist frequency, where L is real) is where
    // a phase crossover at the Nyquist frequency is read.
    w.extend([lo, hi]);
    w.sort_by(f64::total_cmp);
    w.dedup();
    let mut evals = 0usize;
    let mut at = |x: f64| -> Option<Complex<f64>> {
        evals += 1;
        if evals.is_multiple_of(EVALS_PER_LOOK) && stop() {
            return None;
        }
        Some(l(x))
    };
    let mut vals = Vec::with_capacity(w.len());
    for &x in &w {
        vals.push(at(x)?);
    }
    // Split each interval until L moves little across it.
    let coarse = |a: Complex<f64>, b: Complex<f64>| {
        let (na, nb) = (a.norm(), b.norm());
        if !(na.is_finite() && nb.is_finite()) || na == 0.0 || nb == 0.0 {
            return false;
        }
        (b / a).arg().to_degrees().abs() > MAX_TURN_DEG
            || 20.0 * (nb / na).log10().abs() > MAX_STEP_DB
    };
    let (mut gw, mut gv) = (vec![w[0]], vec![vals[0]]);
    let mut budget = MAX_GRID_POINTS.saturating_sub(w.len());
    for i in 1..w.len() {
        // Depth-first on this interval: the stack holds the right ends still to reach.
        let mut stack = vec![(w[i], vals[i])];
        while let Some(&(b, lb)) = stack.last() {
            let (a, la) = (*gw.last().expect("grid"), *gv.last().expect("grid"));
            if budget > 0 && b > a * (1.0 + 1e-12) && coarse(la, lb) {
                let mid = (a * b).sqrt();
                stack.push((mid, at(mid)?));
                budget -= 1;
            } else {
                gw.push(b);
                gv.push(lb);
                stack.pop();
            }
        }
    }
    Some((gw, gv))
}

/// The margins of `l` over `[lo, hi]` rad/s, looking harder where `hints` say; `None` once
/// `stop` returns true (it is asked every [`EVALS_PER_LOOK`] evaluations of L).
pub fn margins_with(
    l: &dyn Fn(f64) -> Complex<f64>,
    lo: f64,
    hi: f64,
    hints: &Hints,
    stop: &dyn Fn() -> bool,
) -> Option<Margins> {
    let (grid, vals) = grid(l, lo, hi, hints, stop)?;
    let mut m = Margins::default();
    gain_crossings(l, &grid, &vals, &mut m);
    if stop() {
        return None;
    }
    phase_crossings(l, &grid, &vals, &mut m);
    if stop() {
        return None;
    }
    let s = |w: f64| 1.0 / (1.0 + l(w)).norm();
    let t = |w: f64| (l(w) / (1.0 + l(w))).norm();
    let half = |w: f64| (1.0 / (1.0 + l(w)) - 0.5).norm();
    let argmax = |f: &dyn Fn(Complex<f64>) -> f64| {
        (0..grid.len())
            .max_by(|&a, &b| f(vals[a]).total_cmp(&f(vals[b])))
            .unwrap_or(0)
    };
    let (ms_w, ms) = peak(&s, &grid, argmax(&|l| 1.0 / (1.0 + l).norm()));
    m.ms = Some(ms);
    m.ms_rad_s = Some(ms_w);
    m.mt = Some(peak(&t, &grid, argmax(&|l| (l / (1.0 + l)).norm())).1);
    let alpha = 1.0 / peak(&half, &grid, argmax(&|l| (1.0 / (1.0 + l) - 0.5).norm())).1;
    m.disk_margin = Some(alpha);
    m.disk_gain_margin_db = (alpha < 2.0).then(|| 20.0 * ((2.0 + alpha) / (2.0 - alpha)).log10());
    m.disk_phase_margin_deg = Some(2.0 * (alpha / 2.0).atan().to_degrees());
    let t0 = t(lo);
    let below = |w: f64| t(w) - t0 / 2f64.sqrt();
    m.bandwidth_rad_s = grid
        .windows(2)
        .zip(vals.windows(2))
        .find(|(_, v)| {
            let tt = |l: Complex<f64>| (l / (1.0 + l)).norm() - t0 / 2f64.sqrt();
            tt(v[1]) < 0.0 && tt(v[0]) >= 0.0
        })
        .map(|(p, _)| bisect(&below, p[0], p[1]));
    if m.bandwidth_rad_s.is_none() {
        m.notes.push(format!(
            "bandwidth: |T| does not fall 3 dB below its value at {lo:.3e} rad/s up to {hi:.3e} rad/s"
        ));
    }
    Some(m)
}

/// L at the grid's last point (a hair below a sampled loop's Nyquist frequency) counts as real
/// when |Im L| is at most this share of |L|.
const END_REAL_SHARE: f64 = 1e-6;

/// Crossings closer than this (relative) are one.
const SAME_CROSSING: f64 = 1e-9;

fn gain_crossings(
    l: &dyn Fn(f64) -> Complex<f64>,
    grid: &[f64],
    vals: &[Complex<f64>],
    m: &mut Margins,
) {
    let f = |w: f64| l(w).norm().ln();
    let mut all: Vec<GainCrossing> = Vec::new();
    for i in 1..grid.len() {
        let (a, b) = (vals[i - 1].norm().ln(), vals[i].norm().ln());
        if !(a.is_finite() && b.is_finite()) || (a > 0.0) == (b > 0.0) {
            continue;
        }
        let w = bisect(&f, grid[i - 1], grid[i]);
        if all
            .last()
            .is_some_and(|c| (w - c.omega_rad_s).abs() <= SAME_CROSSING * w)
        {
            continue;
        }
        let phase = phase_deg(l(w));
        let mut pm = 180.0 + phase;
        if pm > 180.0 {
            pm -= 360.0;
        }
        // A delay τ adds the lag ω·τ: the lag that takes L(jω) to −1 is (180° + ∠L) mod 360°.
        let lag = (180.0 + phase).rem_euclid(360.0).to_radians();
        all.push(GainCrossing {
            omega_rad_s: w,
            phase_margin_deg: pm,
            delay_margin_s: lag / w,
        });
    }
    let best = all.iter().min_by(|a, b| {
        a.phase_margin_deg
            .abs()
            .total_cmp(&b.phase_margin_deg.abs())
    });
    if all.len() > 1 {
        m.notes.push(format!(
            "|L| crosses 0 dB {} times (every crossing is in gain_crossings): the phase margin is the smallest in magnitude, the delay margin the smallest over them",
            all.len(),
        ));
    }
    match best {
        Some(c) => {
            m.phase_margin_deg = Some(c.phase_margin_deg);
            m.gain_crossover_rad_s = Some(c.omega_rad_s);
            m.delay_margin_s = all.iter().map(|c| c.delay_margin_s).min_by(f64::total_cmp);
        }
        None => m.notes.push(
            "phase margin and delay margin: infinite, |L| does not cross 1 (0 dB) in the range"
                .into(),
        ),
    }
    m.gain_crossings = all;
}

fn phase_crossings(
    l: &dyn Fn(f64) -> Complex<f64>,
    grid: &[f64],
    vals: &[Complex<f64>],
    m: &mut Margins,
) {
    let f = |w: f64| l(w).im;
    let mut all: Vec<PhaseCrossing> = Vec::new();
    let add = |w: f64, lw: Complex<f64>, all: &mut Vec<PhaseCrossing>| {
        if all
            .iter()
            .any(|c| (w - c.omega_rad_s).abs() <= SAME_CROSSING * w.max(f64::MIN_POSITIVE))
        {
            return;
        }
        all.push(PhaseCrossing {
            omega_rad_s: w,
            gain_margin_db: -20.0 * lw.norm().log10(),
        });
    };
    // L is real at ω = 0 (and at the Nyquist frequency of a sampled loop, the grid's end):
    // a negative real value there is a phase crossover that no sign change shows.
    let ends = [0.0, grid[grid.len() - 1]];
    let lw0 = l(ends[0]);
    if lw0.re < 0.0 && lw0.re.is_finite() && lw0.im.abs() <= 1e-9 * lw0.norm() {
        add(0.0, lw0, &mut all);
    }
    for i in 1..grid.len() {
        let (a, b) = (vals[i - 1], vals[i]);
        if (a.im > 0.0) == (b.im > 0.0) || !(a.im.is_finite() && b.im.is_finite()) {
            continue;
        }
        let w = bisect(&f, grid[i - 1], grid[i]);
        let lw = l(w);
        if lw.re >= 0.0 {
            continue;
        }
        add(w, lw, &mut all);
    }
    // The grid ends a hair below the Nyquist frequency (π/T·(1 − 1e-9)), where ∠L is off
    // −180° by about that share of π times the phase's slope: 1e-6 of |L| allows for a slope of
    // hundreds and is still −180° to 1e-4 degrees.
    let lw1 = l(ends[1]);
    if lw1.re < 0.0 && lw1.re.is_finite() && lw1.im.abs() <= END_REAL_SHARE * lw1.norm() {
        add(ends[1], lw1, &mut all);
    }
    let best = all
        .iter()
        .min_by(|a, b| a.gain_margin_db.abs().total_cmp(&b.gain_margin_db.abs()));
    match best {
        Some(c) => {
            m.gain_margin_db = Some(c.gain_margin_db);
            m.phase_crossover_rad_s = Some(c.omega_rad_s);
        }
        None => m.notes.push(
            "gain margin: infinite, the phase of L does not cross -180 deg in the range".into(),
        ),
    }
    if all.len() > 1 {
        m.notes.push(format!(
            "the phase of L crosses -180 deg {} times (every crossing is in phase_crossings): the gain margin is the one nearest 0 dB",
            all.len()
        ));
    }
    m.phase_crossings = all;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_integrator_crosses_at_its_gain_with_90_degrees() {
        // L = 10/s: |L| = 1 at 10 rad/s, phase −90°, PM 90°, no phase crossover.
        let l = |w: f64| Complex::new(10.0, 0.0) / Complex::new(0.0, w);
        let m = margins(&l, 1e-2, 1e4);
        assert!((m.gain_crossover_rad_s.unwrap() - 10.0).abs() < 1e-9);
        assert!((m.phase_margin_deg.unwrap() - 90.0).abs() < 1e-9);
        assert!((m.delay_margin_s.unwrap() - std::f64::consts::FRAC_PI_2 / 10.0).abs() < 1e-10);
        assert!(m.gain_margin_db.is_none() && m.notes.iter().any(|n| n.contains("gain margin")));
        // S = s/(s + 10): Ms → 1 from below; T = 10/(s + 10): bandwidth 10 rad/s.
        assert!((m.ms.unwrap() - 1.0).abs() < 1e-6, "{:?}", m.ms);
        // |T|² = 100/(100 + ω²) = |T(lo)|²/2.
        let t0 = 10.0 / (100.0 + 1e-4_f64).sqrt();
        let bw = (200.0 / (t0 * t0) - 100.0).sqrt();
        assert!((m.bandwidth_rad_s.unwrap() - bw).abs() < 1e-9);
        // |S − 1/2| = |s − 10|/(2|s + 10|) = 1/2 on the imaginary axis: α = 2.
        assert!((m.disk_margin.unwrap() - 2.0).abs() < 1e-9);
    }

    #[test]
    fn a_third_order_loop_has_the_textbook_gain_margin() {
        // L = K/(s + 1)³: phase −180° at ω = √3, |L| there K/8: GM = 20 log10(8/K).
        let k = 4.0;
        let l = |w: f64| Complex::new(k, 0.0) / (Complex::new(1.0, w).powu(3));
        let m = margins(&l, 1e-3, 1e3);
        assert!((m.phase_crossover_rad_s.unwrap() - 3f64.sqrt()).abs() < 1e-9);
        assert!((m.gain_margin_db.unwrap() - 20.0 * (8.0 / k).log10()).abs() < 1e-9);
        // |L| = 1 at ω = √(K^(2/3) − 1); PM = 180 − 3·atan(ω).
        let wc = (k.powf(2.0 / 3.0) - 1.0).sqrt();
        assert!((m.gain_crossover_rad_s.unwrap() - wc).abs() < 1e-9);
        let pm = 180.0 - 3.0 * wc.atan().to_degrees();
        assert!((m.phase_margin_deg.unwrap() - pm).abs() < 1e-8);
    }

    /// L of the light resonance: `(kp + ki/s)/(m s² + c s + k)`.
    fn resonance(kp: f64, ki: f64, c: f64) -> impl Fn(f64) -> Complex<f64> {
        move |w: f64| {
            let s = Complex::new(0.0, w);
            (s * kp + ki) / (s * (s * s + s * c + 1e4))
        }
    }

    /// Every root of `|l| = 1` on a grid of `n` points in `[lo, hi]`, linear in ω, each refined
    /// by bisection: a second method, blind to where the poles are.
    fn crossings_by_scan(l: &dyn Fn(f64) -> Complex<f64>, lo: f64, hi: f64, n: usize) -> Vec<f64> {
        let f = |w: f64| l(w).norm() - 1.0;
        let mut out = Vec::new();
        let mut a = lo;
        for i in 1..=n {
            let b = lo + (hi - lo) * i as f64 / n as f64;
            if (f(a) > 0.0) != (f(b) > 0.0) {
                let (mut x, mut y) = (a, b);
                for _ in 0..200 {
                    let mid = 0.5 * (x + y);
                    if (f(mid) > 0.0) == (f(x) > 0.0) {
                        x = mid;
                    } else {
                        y = mid;
                    }
                }
                out.push(0.5 * (x + y));
            }
            a = b;
        }
        out
    }

    #[test]
    fn a_light_resonance_gives_every_gain_crossing_with_the_hints() {
        // m = 1, c = 0.02, k = 1e4 (ζ = 1e-4) under kp = 10, ki = 1e-3: |L| peaks at
        // kp/(c·ω) = 5 at 100 rad/s, ~0.01 rad/s wide, and crosses 1 on each side of it.
        for (kp, c) in [(10.0, 0.02), (1.0, 1e-4)] {
            let l = resonance(kp, 1e-3, c);
            let sys = StateSpace {
                a: DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, -1e4, -c, 0.0, 1.0, 0.0, 0.0]),
                b: DMatrix::from_row_slice(3, 1, &[0.0, 1.0, 0.0]),
                // u_c = −(kp·x + ki·∫x): L = −C·(sI − A)⁻¹·B with C = [kp, 0, ki].
                c: DMatrix::from_row_slice(1, 3, &[kp, 0.0, 1e-3]),
                d: DMatrix::zeros(1, 1),
                sample_time_s: None,
                delay_ticks: 0,
            };
            for w in [1e-3, 99.9, 100.0, 100.05, 300.0] {
                assert!((sys.response(w) - l(w)).norm() < 1e-9 * l(w).norm(), "{w}");
            }
            let h = hints(&sys);
            let m = margins_with(&l, 1e-9, 1e6, &h, &|| false).unwrap();
            let scan = crossings_by_scan(&l, 90.0, 110.0, 2_000_000);
            assert_eq!(scan.len(), 2, "{scan:?}");
            let found: Vec<f64> = m.gain_crossings.iter().map(|c| c.omega_rad_s).collect();
            for w in &scan {
                assert!(
                    found.iter().any(|f| (f - w).abs() < 1e-9 * w),
                    "{w} not in {found:?}"
                );
            }
            // The low crossing near ki/(k·ω) = 1: ω = 1e-7.
            assert!(found.iter().any(|f| (f - 1e-7).abs() < 1e-9), "{found:?}");
            assert_eq!(found.len(), 3, "{found:?}");
            // The binding one is the smallest phase margin, at the resonance.
            let wc = m.gain_crossover_rad_s.unwrap();
            assert!(wc > 99.0 && wc < 101.0, "{wc}");
            let pm = 180.0 + phase_deg(l(wc));
            assert!((m.phase_margin_deg.unwrap() - pm).abs() < 1e-9);
            assert!(pm < 20.0, "{pm}");
            // The Hamiltonian's candidates are the crossings.
            for w in &scan {
                assert!(
                    h.gain_crossings.iter().any(|f| (f - w).abs() < 1e-6 * w),
                    "{w} not in {:?}",
                    h.gain_crossings
                );
            }
        }
    }

    #[test]
    fn the_bilinear_hamiltonian_finds_a_sampled_loops_crossing() {
        // x⁺ = a·x + u, L = g/(z − a): |L(e^{jθ})| = 1 where |e^{jθ} − a| = g.
        let (a, g, t) = (0.5, 0.8, 0.01);
        let sys = StateSpace {
            a: DMatrix::from_element(1, 1, a),
            b: DMatrix::from_element(1, 1, 1.0),
            c: DMatrix::from_element(1, 1, g),
            d: DMatrix::zeros(1, 1),
            sample_time_s: Some(t),
            delay_ticks: 0,
        };
        // 1 − 2a·cos θ + a² = g².
        let theta = ((1.0 + a * a - g * g) / (2.0 * a)).acos();
        let h = hints(&sys);
        assert_eq!(h.gain_crossings.len(), 1, "{h:?}");
        assert!(
            (h.gain_crossings[0] - theta / t).abs() < 1e-9 * theta / t,
            "{h:?}"
        );
        // A delay of d ticks keeps the crossing and adds its lag ωTd to the phase.
        let delayed = StateSpace {
            delay_ticks: 7,
            ..sys.clone()
        };
        let m0 = margins_with(&|w| sys.response(w), 0.1, 314.0, &h, &|| false).unwrap();
        let m7 = margins_with(&|w| delayed.response(w), 0.1, 314.0, &h, &|| false).unwrap();
        let (w0, w7) = (
            m0.gain_crossover_rad_s.unwrap(),
            m7.gain_crossover_rad_s.unwrap(),
        );
        assert!((w0 - w7).abs() < 1e-9 * w0);
        let lag = (m0.phase_margin_deg.unwrap() - m7.phase_margin_deg.unwrap()).rem_euclid(360.0);
        let off = (lag - (7.0 * w0 * t).to_degrees()).rem_euclid(360.0);
        assert!(off.min(360.0 - off) < 1e-6, "{lag}");
        // The realised delay (7 states) has the same transfer.
        let r = delayed.realised();
        assert_eq!(r.a.nrows(), 8);
        for w in [1.0, 50.0, 300.0] {
            assert!((r.response(w) - delayed.response(w)).norm() < 1e-12);
        }
    }

    #[test]
    fn a_stop_ends_the_search() {
        let l = |w: f64| Complex::new(10.0, 0.0) / Complex::new(0.0, w);
        assert!(margins_with(&l, 1e-2, 1e4, &Hints::default(), &|| true).is_none());
    }
}
