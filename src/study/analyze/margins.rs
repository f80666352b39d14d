//! Stability margins of a loop transfer `L(jω)` broken at the plant input (negative feedback):
//! gain and phase margins with their crossovers, the delay margin, the symmetric disk margin,
//! the peaks of `S = 1/(1 + L)` and `T = L/(1 + L)`, and the closed-loop bandwidth.
//!
//! Crossings are found on a dense logarithmic grid and refined by bisection in log ω to
//! 1e-12 relative; peaks are refined by golden-section search around the grid's largest
//! value. Conventions follow python-control's `stability_margins`: the phase margin is
//! `180° + ∠L` at a gain crossover, wrapped to (−180°, 180°], the smallest in magnitude when
//! there are several; the gain margin is `1/|L|` at a phase crossover (∠L = −180°), in dB, the
//! one nearest 0 dB; the delay margin is `PM/ω_gc` (the smallest over crossovers).

use nalgebra::Complex;

/// Points of the search grid (log-spaced).
pub const GRID_POINTS: usize = 4000;

/// The margins of one loop.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Margins {
    /// Gain margin in dB (`None`: the phase never crosses −180°).
    pub gain_margin_db: Option<f64>,
    /// Its phase-crossover frequency in rad/s.
    pub phase_crossover_rad_s: Option<f64>,
    /// Phase margin in degrees (`None`: |L| never crosses 1).
    pub phase_margin_deg: Option<f64>,
    /// Its gain-crossover frequency in rad/s.
    pub gain_crossover_rad_s: Option<f64>,
    /// Delay margin in s (`None` with the phase margin).
    pub delay_margin_s: Option<f64>,
    /// Symmetric disk margin α = 1/max|S − 1/2| (skew σ = 0).
    pub disk_margin: f64,
    /// The gain variation the disk margin allows, in dB: `±20·log10((2 + α)/(2 − α))`
    /// (`None` for α ≥ 2: any gain).
    pub disk_gain_margin_db: Option<f64>,
    /// The phase variation it allows in degrees: `±2·atan(α/2)`.
    pub disk_phase_margin_deg: f64,
    /// Ms = max|S|.
    pub ms: f64,
    /// Where |S| peaks, rad/s.
    pub ms_rad_s: f64,
    /// Mt = max|T|.
    pub mt: f64,
    /// The closed-loop bandwidth: the first ω where |T| falls 3 dB below |T| at the grid's
    /// lowest frequency (`None` if it never does within the grid).
    pub bandwidth_rad_s: Option<f64>,
    /// Why a value is missing, and other remarks.
    pub notes: Vec<String>,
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

/// The margins of `l` over `[lo, hi]` rad/s.
pub fn margins(l: &dyn Fn(f64) -> Complex<f64>, lo: f64, hi: f64) -> Margins {
    let grid: Vec<f64> = (0..GRID_POINTS)
        .map(|i| lo * (hi / lo).powf(i as f64 / (GRID_POINTS - 1) as f64))
        .collect();
    let vals: Vec<Complex<f64>> = grid.iter().map(|&w| l(w)).collect();
    let mut m = Margins::default();
    gain_crossings(l, &grid, &vals, &mut m);
    phase_crossings(l, &grid, &vals, &mut m);
    let s = |w: f64| 1.0 / (1.0 + l(w)).norm();
    let t = |w: f64| (l(w) / (1.0 + l(w))).norm();
    let half = |w: f64| (1.0 / (1.0 + l(w)) - 0.5).norm();
    let argmax = |f: &dyn Fn(f64) -> f64| {
        (0..grid.len())
            .max_by(|&a, &b| f(grid[a]).total_cmp(&f(grid[b])))
            .unwrap_or(0)
    };
    let (ms_w, ms) = peak(&s, &grid, argmax(&s));
    m.ms = ms;
    m.ms_rad_s = ms_w;
    m.mt = peak(&t, &grid, argmax(&t)).1;
    let alpha = 1.0 / peak(&half, &grid, argmax(&half)).1;
    m.disk_margin = alpha;
    m.disk_gain_margin_db = (alpha < 2.0).then(|| 20.0 * ((2.0 + alpha) / (2.0 - alpha)).log10());
    m.disk_phase_margin_deg = 2.0 * (alpha / 2.0).atan().to_degrees();
    let t0 = t(lo);
    let below = |w: f64| t(w) - t0 / 2f64.sqrt();
    m.bandwidth_rad_s = grid
        .windows(2)
        .find(|p| below(p[1]) < 0.0 && below(p[0]) >= 0.0)
        .map(|p| bisect(&below, p[0], p[1]));
    if m.bandwidth_rad_s.is_none() {
        m.notes.push(format!(
            "bandwidth: |T| does not fall 3 dB below its value at {lo:.3e} rad/s up to {hi:.3e} rad/s"
        ));
    }
    m
}

fn gain_crossings(
    l: &dyn Fn(f64) -> Complex<f64>,
    grid: &[f64],
    vals: &[Complex<f64>],
    m: &mut Margins,
) {
    let f = |w: f64| l(w).norm().ln();
    let mut best: Option<(f64, f64)> = None;
    let mut delay: Option<f64> = None;
    let mut all = Vec::new();
    for i in 1..grid.len() {
        let (a, b) = (vals[i - 1].norm().ln(), vals[i].norm().ln());
        if !(a.is_finite() && b.is_finite()) || (a > 0.0) == (b > 0.0) {
            continue;
        }
        let w = bisect(&f, grid[i - 1], grid[i]);
        let phase = phase_deg(l(w));
        let mut pm = 180.0 + phase;
        if pm > 180.0 {
            pm -= 360.0;
        }
        if best.is_none_or(|(p, _)| pm.abs() < p.abs()) {
            best = Some((pm, w));
        }
        // A delay τ adds the lag ω·τ: the lag that takes L(jω) to −1 is (180° + ∠L) mod 360°.
        let lag = (180.0 + phase).rem_euclid(360.0).to_radians();
        let dm = lag / w;
        delay = Some(delay.map_or(dm, |d: f64| d.min(dm)));
        all.push((w, pm));
    }
    if all.len() > 1 {
        let list: Vec<String> = all
            .iter()
            .map(|(w, pm)| format!("{w:.4} rad/s (PM {pm:.2} deg)"))
            .collect();
        m.notes.push(format!(
            "|L| crosses 0 dB {} times: at {}; the phase margin is the smallest in magnitude, the delay margin the smallest over them",
            all.len(),
            list.join(", ")
        ));
    }
    match best {
        Some((pm, w)) => {
            m.phase_margin_deg = Some(pm);
            m.gain_crossover_rad_s = Some(w);
            m.delay_margin_s = delay;
        }
        None => m.notes.push(
            "phase margin and delay margin: infinite, |L| does not cross 1 (0 dB) in the range"
                .into(),
        ),
    }
}

fn phase_crossings(
    l: &dyn Fn(f64) -> Complex<f64>,
    grid: &[f64],
    vals: &[Complex<f64>],
    m: &mut Margins,
) {
    let f = |w: f64| l(w).im;
    let mut best: Option<(f64, f64)> = None;
    // L is real at ω = 0 (and at the Nyquist frequency of a sampled loop, the grid's end):
    // a negative real value there is a phase crossover that no sign change shows.
    for w in [0.0, grid[grid.len() - 1]] {
        let lw = l(w);
        if lw.re < 0.0 && lw.re.is_finite() && lw.im.abs() <= 1e-9 * lw.norm() {
            let gm = -20.0 * lw.norm().log10();
            if best.is_none_or(|(g, _)| gm.abs() < g.abs()) {
                best = Some((gm, w));
            }
        }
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
        let gm = -20.0 * lw.norm().log10();
        if best.is_none_or(|(g, _)| gm.abs() < g.abs()) {
            best = Some((gm, w));
        }
    }
    match best {
        Some((gm, w)) => {
            m.gain_margin_db = Some(gm);
            m.phase_crossover_rad_s = Some(w);
        }
        None => m.notes.push(
            "gain margin: infinite, the phase of L does not cross -180 deg in the range".into(),
        ),
    }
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
        assert!((m.ms - 1.0).abs() < 1e-6, "{}", m.ms);
        // |T|² = 100/(100 + ω²) = |T(lo)|²/2.
        let t0 = 10.0 / (100.0 + 1e-4_f64).sqrt();
        let bw = (200.0 / (t0 * t0) - 100.0).sqrt();
        assert!((m.bandwidth_rad_s.unwrap() - bw).abs() < 1e-9);
        // |S − 1/2| = |s − 10|/(2|s + 10|) = 1/2 on the imaginary axis: α = 2.
        assert!((m.disk_margin - 2.0).abs() < 1e-9);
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
}
