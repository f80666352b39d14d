//! The loop's Bode and Nyquist picture (`frequency_pictures`), drawn for loops whose response
//! and margins are known in closed form (an integrator ω_c/s, k/(s(s + a)), k/(s + 1)³) and
//! read back from the SVG: the axes and the legend are named, each marked crossover lies on
//! its curve, the unit circle is round and passes through the critical point, the
//! integrator's Nyquist curve is the imaginary axis, the disk-margin exclusion disk spans the
//! real-axis interval of its definition; PNG works, the same input gives the same bytes, bad
//! paths are one clear error.

use std::collections::HashMap;
use std::path::Path;

use ngpc_testbed::app::Failure;
use ngpc_testbed::output::plot::{
    Complex64, FREQUENCY_SIZE, Format, LoopCurve, Margins, MeasuredPoint, frequency_picture,
    frequency_pictures,
};

type Response = Vec<(f64, Complex64)>;

/// `n` log-spaced frequencies from `lo` to `hi`, rad/s.
fn omegas(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| lo * (hi / lo).powf(k as f64 / (n - 1) as f64))
        .collect()
}

fn response(l: impl Fn(Complex64) -> Complex64) -> Response {
    omegas(0.01, 100.0, 241)
        .into_iter()
        .map(|w| (w, l(Complex64::new(0.0, w))))
        .collect()
}

/// The symmetric disk margin on the grid: 1 / max |S − 1/2|, S = 1/(1 + L).
fn disk_margin(r: &Response) -> f64 {
    let one = Complex64::new(1.0, 0.0);
    1.0 / r
        .iter()
        .map(|(_, l)| (one / (one + l) - 0.5).norm())
        .fold(0.0, f64::max)
}

/// The loops drawn, with their closed-form margins.
struct Loops {
    integrator: Response,
    second: Response,
    third: Response,
    measured: Vec<MeasuredPoint<'static>>,
    /// 4/(s + 1)³: the gain crossover, where (1 + ω²)^{3/2} = 4.
    third_gc: f64,
    alpha_third: f64,
}

impl Loops {
    fn new() -> Self {
        let integrator = response(|s| 2.0 / s);
        let second = response(|s| 4.0 / (s * (s + 1.0)));
        let third = response(|s| 4.0 / ((s + 1.0) * (s + 1.0) * (s + 1.0)));
        // Measured on the third-order loop: exact on the model, 10 % more gain and 5° more
        // lag on the engine, at two amplitudes.
        let mut measured = Vec::new();
        for w in omegas(0.3, 3.0, 5) {
            let l = 4.0 / (Complex64::new(1.0, w).powi(3));
            for (plant, f) in [
                ("model", Complex64::new(1.0, 0.0)),
                ("engine", Complex64::from_polar(1.1, -5f64.to_radians())),
            ] {
                for amplitude in [0.1, 0.5] {
                    measured.push(MeasuredPoint {
                        plant,
                        amplitude,
                        omega_rad_s: w,
                        l: l * f,
                    });
                }
            }
        }
        let alpha_third = disk_margin(&third);
        Loops {
            integrator,
            second,
            third,
            measured,
            third_gc: (4f64.powf(2.0 / 3.0) - 1.0).sqrt(),
            alpha_third,
        }
    }

    fn curves(&self) -> Vec<LoopCurve<'_>> {
        // k/(s(s + a)), k = 4, a = 1: |L| = 1 where ω² = (√(a⁴ + 4k²) − a²)/2.
        let gc2 = ((1.0f64 + 64.0).sqrt() - 1.0) / 2.0;
        let gc2 = gc2.sqrt();
        vec![
            LoopCurve {
                controller: "integrator",
                linear: &self.integrator,
                measured: &[],
                margins: Margins {
                    phase_margin_deg: Some(90.0),
                    gain_crossover_rad_s: Some(2.0),
                    disk_margin: Some(2.0),
                    ..Margins::default()
                },
            },
            LoopCurve {
                controller: "third-order",
                linear: &self.third,
                measured: &self.measured,
                margins: Margins {
                    gain_margin_db: Some(20.0 * 2f64.log10()),
                    phase_crossover_rad_s: Some(3f64.sqrt()),
                    phase_margin_deg: Some(180.0 - 3.0 * self.third_gc.atan().to_degrees()),
                    gain_crossover_rad_s: Some(self.third_gc),
                    disk_margin: Some(self.alpha_third),
                },
            },
            LoopCurve {
                controller: "second-order",
                linear: &self.second,
                measured: &[],
                margins: Margins {
                    phase_margin_deg: Some(90.0 - gc2.atan().to_degrees()),
                    gain_crossover_rad_s: Some(gc2),
                    disk_margin: Some(disk_margin(&self.second)),
                    ..Margins::default()
                },
            },
            LoopCurve {
                controller: "pid-predictive",
                linear: &self.second[..120],
                measured: &[],
                margins: Margins::default(),
            },
            LoopCurve {
                controller: "a-controller-whose-name-is-far-too-long-for-the-legend-column",
                linear: &self.integrator[200..],
                measured: &[],
                margins: Margins::default(),
            },
        ]
    }
}

/// An SVG element: its tag, its attributes, its text (for `<text>`).
#[derive(Debug)]
struct El {
    tag: String,
    attr: HashMap<String, String>,
    text: String,
}

impl El {
    fn get(&self, k: &str) -> &str {
        self.attr.get(k).map_or("", String::as_str)
    }
    fn num(&self, k: &str) -> f64 {
        self.get(k).parse().unwrap_or(f64::NAN)
    }
    fn points(&self) -> Vec<(f64, f64)> {
        self.get("points")
            .split_whitespace()
            .map(|p| {
                let (x, y) = p.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect()
    }
}

/// The SVG's elements in drawing order (plotters writes one element per tag, attributes in
/// double quotes).
fn elements(svg: &str) -> Vec<El> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(start) = rest.find('<') {
        rest = &rest[start + 1..];
        let end = rest.find('>').unwrap();
        let (head, after) = (&rest[..end], &rest[end + 1..]);
        rest = after;
        if head.starts_with('/') || head.starts_with('?') {
            continue;
        }
        let tag: String = head.chars().take_while(|c| c.is_alphanumeric()).collect();
        let mut attr = HashMap::new();
        let mut a = &head[tag.len()..];
        while let Some(eq) = a.find("=\"") {
            let name = a[..eq].trim().to_owned();
            let v = &a[eq + 2..];
            let close = v.find('"').unwrap();
            attr.insert(name, v[..close].to_owned());
            a = &v[close + 1..];
        }
        let text = if tag == "text" {
            rest[..rest.find("</text>").unwrap()].trim().to_owned()
        } else {
            String::new()
        };
        out.push(El { tag, attr, text });
    }
    out
}

/// The polyline's y at pixel x (linear between its points), None outside it.
fn y_at(pts: &[(f64, f64)], x: f64) -> Option<f64> {
    pts.windows(2).find_map(|w| {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        (x >= x0.min(x1) && x <= x0.max(x1)).then(|| {
            if x1 == x0 {
                y0
            } else {
                y0 + (y1 - y0) * (x - x0) / (x1 - x0)
            }
        })
    })
}

const BLUE: &str = "#1F77B4";
const ORANGE: &str = "#FF7F0E";

fn svg_of(loops: &Loops) -> String {
    let bytes = frequency_picture(
        "L(jω) of three closed forms",
        "N",
        &loops.curves(),
        Format::Svg,
    )
    .unwrap();
    String::from_utf8(bytes).unwrap()
}

#[test]
fn the_svg_names_its_axes_legend_margins_and_the_critical_point() {
    let loops = Loops::new();
    let svg = svg_of(&loops);
    assert!(svg.starts_with("<svg"), "{}", &svg[..80.min(svg.len())]);
    let texts: Vec<String> = elements(&svg)
        .into_iter()
        .filter(|e| e.tag == "text")
        .map(|e| e.text)
        .collect();
    let has = |t: &str| texts.iter().any(|x| x.contains(t));
    for t in [
        "L(jω) of three closed forms",
        "gain [dB]",
        "phase [deg]",
        "frequency ω [rad/s] (log scale)",
        "Re L",
        "Im L",
        "integrator",
        "third-order",
        "second-order",
        "pid-predictive",
        "|L| = 1",
        "−1",
        "critical point −1",
        "plant: model",
        "plant: engine",
        "amplitude 0.1 N",
        "amplitude 0.5 N",
        // GM 20·log10 2 = 6.02 dB at √3 rad/s; the integrator's PM 90° at ω_c = 2.
        "GM 6.02 dB at 1.73 rad/s",
        "PM 90° at 2 rad/s",
        "GM ∞ (no crossing)",
        "disk margin α 2",
    ] {
        assert!(has(t), "no `{t}` in the SVG's texts");
    }
    // The long name is cut to the legend's column, not run off the picture.
    let long = texts
        .iter()
        .find(|t| t.starts_with("a-controller-whose"))
        .unwrap();
    assert!(long.ends_with('…') && long.chars().count() < 40, "{long}");
}

/// The elements of `colour` with `tag` and stroke width `w` (polylines and circles).
fn stroked<'a>(els: &'a [El], tag: &str, colour: &str, w: &str) -> Vec<&'a El> {
    els.iter()
        .filter(|e| e.tag == tag && e.get("stroke") == colour && e.get("stroke-width") == w)
        .collect()
}

/// The curves of `colour` in drawing order: its polylines of width 2 with more than two points
/// (the two-point ones are the margin bars' end ticks).
fn curves_of(els: &[El], colour: &str) -> Vec<Vec<(f64, f64)>> {
    stroked(els, "polyline", colour, "2")
        .into_iter()
        .map(El::points)
        .filter(|p| p.len() > 2)
        .collect()
}

/// A vertical bar (a margin): its x and its two ends' y.
fn bar(e: &El) -> (f64, (f64, f64)) {
    let p = e.points();
    assert_eq!(p.len(), 2);
    assert_eq!(p[0].0, p[1].0, "a margin bar is vertical");
    (p[0].0, (p[0].1, p[1].1))
}

#[test]
fn each_marked_crossover_and_margin_lies_on_its_curve() {
    let loops = Loops::new();
    let els = elements(&svg_of(&loops));
    // The integrator: gain, then phase; the crossover's ring on the gain line at 0 dB.
    let blue = curves_of(&els, BLUE);
    let (gain, phase) = (&blue[0], &blue[1]);
    let ring = stroked(&els, "circle", BLUE, "2")[0];
    let (cx, cy) = (ring.num("cx"), ring.num("cy"));
    let at = y_at(gain, cx).unwrap();
    assert!(
        (at - cy).abs() <= 1.0,
        "gain at the crossover {at}, ring at {cy}"
    );
    // −20 dB a decade is a straight line; the phase is flat at −90°.
    let (a, b) = (gain[0], *gain.last().unwrap());
    for p in gain {
        let on = a.1 + (b.1 - a.1) * (p.0 - a.0) / (b.0 - a.0);
        assert!(
            (p.1 - on).abs() <= 1.0,
            "integrator gain not straight at {p:?}"
        );
    }
    assert!(phase.iter().all(|p| p.1 == phase[0].1), "phase not flat");
    // PM 90°: the bar at the crossover's x from the −180° line up to the phase line.
    let (bx, (from, to)) = bar(stroked(&els, "polyline", BLUE, "3")[0]);
    assert!((bx - cx).abs() <= 1.0, "bar at {bx}, crossover at {cx}");
    assert!(
        (to - phase[0].1).abs() <= 1.0,
        "bar ends at {to}, phase at {}",
        phase[0].1
    );
    let guide_ys: Vec<f64> = els
        .iter()
        .filter(|e| e.get("stroke") == "#000000" && e.get("opacity") == "0.7")
        .flat_map(|e| e.points().into_iter().map(|p| p.1))
        .collect();
    assert!(
        guide_ys.iter().any(|y| (y - from).abs() <= 1.0),
        "bar foot off −180°"
    );
    assert!(
        guide_ys.iter().any(|y| (y - cy).abs() <= 1.0),
        "ring off 0 dB"
    );

    // 4/(s + 1)³: the GM bar at √3 ends on the gain line (−6.02 dB); the phase crossover's
    // ring lies on the phase line; the PM bar at the gain crossover ends on the phase line.
    let orange = curves_of(&els, ORANGE);
    let (gain, phase) = (&orange[0], &orange[1]);
    let bars = stroked(&els, "polyline", ORANGE, "3");
    let (gx, (g0, g1)) = bar(bars[0]);
    let on = y_at(gain, gx).unwrap();
    assert!((g1 - on).abs() <= 1.0, "GM bar ends at {g1}, gain {on}");
    assert!(
        guide_ys.iter().any(|y| (y - g0).abs() <= 1.0),
        "GM bar foot off 0 dB"
    );
    let (px, (_, p1)) = bar(bars[1]);
    let on = y_at(phase, px).unwrap();
    assert!((p1 - on).abs() <= 1.0, "PM bar ends at {p1}, phase {on}");
    let rings = stroked(&els, "circle", ORANGE, "2");
    let pc = rings[1];
    let on = y_at(phase, pc.num("cx")).unwrap();
    assert!(
        (pc.num("cy") - on).abs() <= 1.0,
        "phase crossover off the phase line"
    );
    // The crossovers' order on the ω axis: ω_gc = 1.23 < ω_pc = √3.
    assert!(rings[0].num("cx") < pc.num("cx"));
    assert!((rings[0].num("cx") - px).abs() <= 1.0);

    // Measured points: filled markers of two sizes (the amplitudes) on both panels.
    for r in ["3", "8"] {
        let n = els
            .iter()
            .filter(|e| e.tag == "circle" && e.get("fill") == ORANGE && e.get("r") == r)
            .count();
        assert!(n >= 10, "{n} circles of radius {r}");
    }
    assert!(
        els.iter()
            .any(|e| e.tag == "polygon" && e.get("fill") == ORANGE)
    );
}

/// Centre and radius of a closed polyline that should be a circle; panics if it is not round.
fn round(pts: &[(f64, f64)]) -> ((f64, f64), f64) {
    let (x0, x1) = pts
        .iter()
        .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.0), a.1.max(p.0)));
    let (y0, y1) = pts
        .iter()
        .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.1), a.1.max(p.1)));
    let c = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let r = 0.25 * (x1 - x0 + y1 - y0);
    for p in pts {
        let d = (p.0 - c.0).hypot(p.1 - c.1);
        assert!((d - r).abs() <= 1.0, "not round: {d} against {r} at {p:?}");
    }
    (c, r)
}

#[test]
fn the_nyquist_planes_are_round_and_hold_the_critical_point_and_the_exclusion_disk() {
    let loops = Loops::new();
    let els = elements(&svg_of(&loops));
    // The unit circle, once per plane (the whole plane and the zoom), round in pixels.
    let circles: Vec<((f64, f64), f64)> = els
        .iter()
        .filter(|e| e.tag == "polyline" && e.get("stroke") == "#5A5A5A")
        .map(El::points)
        .filter(|p| p.len() > 100)
        .map(|p| round(&p))
        .collect();
    assert_eq!(circles.len(), 2, "{circles:?}");
    let (zoom, whole) = (circles[1], circles[0]);
    assert!(
        zoom.1 > 1.5 * whole.1,
        "the zoom is not closer: {zoom:?} {whole:?}"
    );
    // The critical point's cross (two red lines) on each circle's left end, −1.
    let red: Vec<&El> = els
        .iter()
        .filter(|e| e.tag == "line" && e.get("stroke") == "#FF0000")
        .collect();
    for ((cx, cy), r) in &circles {
        let hit = red.iter().any(|l| {
            let mx = 0.5 * (l.num("x1") + l.num("x2"));
            let my = 0.5 * (l.num("y1") + l.num("y2"));
            (mx - (cx - r)).abs() <= 1.5 && (my - cy).abs() <= 1.5
        });
        assert!(hit, "no critical point at −1 of the circle at ({cx}, {cy})");
    }
    // The integrator's Nyquist curve: Re L = 0, the vertical through the circle's centre.
    let nyquist: Vec<(f64, f64)> = curves_of(&els, BLUE)[2..].concat();
    assert!(!nyquist.is_empty());
    let (xs, xz) = (whole.0.0, zoom.0.0);
    for p in &nyquist {
        assert!(
            (p.0 - xs).abs() <= 1.0 || (p.0 - xz).abs() <= 1.0,
            "integrator's Nyquist point {p:?} off Re L = 0"
        );
    }
    // The third-order loop's exclusion disk in the zoom: its shade spans the real-axis
    // interval [−(2 + α)/(2 − α), −(2 − α)/(2 + α)] (pixels from the unit circle: its centre
    // is 0, its radius 1).
    let a = loops.alpha_third;
    assert!(a > 0.2 && a < 1.5, "α {a}");
    let shade = els
        .iter()
        .rfind(|e| e.tag == "polygon" && e.get("fill") == ORANGE && e.num("opacity") < 0.5)
        .expect("a shaded exclusion disk");
    let xs: Vec<f64> = shade
        .points()
        .iter()
        .map(|p| (p.0 - zoom.0.0) / zoom.1)
        .collect();
    let lo = xs.iter().copied().fold(f64::MAX, f64::min);
    let hi = xs.iter().copied().fold(f64::MIN, f64::max);
    let px = 1.5 / zoom.1;
    assert!(
        (lo + (2.0 + a) / (2.0 - a)).abs() <= px,
        "left end {lo}, α {a}"
    );
    assert!(
        (hi + (2.0 - a) / (2.0 + a)).abs() <= px,
        "right end {hi}, α {a}"
    );
}

/// Width, height and RGB pixels of a PNG.
fn decode(bytes: &[u8]) -> (u32, u32, Vec<[u8; 3]>) {
    let dec = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let px = buf[..info.buffer_size()]
        .chunks(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    (info.width, info.height, px)
}

#[test]
fn a_png_is_written_whole_with_every_controller_s_colour_and_the_same_each_time() {
    let loops = Loops::new();
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (
        dir.path().join("bode.png"),
        dir.path().join("sub/again.PNG"),
    );
    for p in [&a, &b] {
        frequency_pictures(p, "L(jω)", "N", &loops.curves()).unwrap();
    }
    let (pa, pb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(pa == pb, "the same input drew two pictures");
    let (w, h, px) = decode(&pa);
    assert_eq!((w, h), FREQUENCY_SIZE);
    let count = |c: [u8; 3]| px.iter().filter(|p| **p == c).count();
    for c in [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
    ] {
        assert!(count(c) > 100, "colour {c:?}: {} pixels", count(c));
    }
    assert!(count([255, 0, 0]) > 20, "no critical point");
    // No partial file is left beside it.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.contains("partial")), "{names:?}");
}

fn refused(path: &Path, curves: &[LoopCurve]) -> Failure {
    Failure::from(frequency_pictures(path, "t", "N", curves).unwrap_err())
}

#[test]
fn a_bad_path_or_no_curves_is_one_clear_error() {
    let loops = Loops::new();
    let curves = loops.curves();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A picture is .png or .svg: exit 2, naming the file.
    let e = refused(&d.join("bode.jpg"), &curves);
    assert_eq!(e.code, 2);
    assert!(
        e.to_string()
            .contains("bode.jpg: a picture is .png or .svg"),
        "{e}"
    );
    let e = refused(&d.join("bode"), &curves);
    assert_eq!(e.code, 2, "{e}");
    // A folder of that name: exit 2.
    std::fs::create_dir(d.join("dir.svg")).unwrap();
    let e = refused(&d.join("dir.svg"), &curves);
    assert_eq!(e.code, 2);
    assert!(e.to_string().contains("is a folder"), "{e}");
    // Under a regular file: cannot be written (exit 1), naming what is in the way.
    std::fs::write(d.join("file"), "x").unwrap();
    let e = refused(&d.join("file/bode.png"), &curves);
    assert_eq!(e.code, 1);
    assert!(
        e.to_string().contains("file: cannot create the folder"),
        "{e}"
    );
    // Nothing to draw.
    let e = refused(&d.join("empty.png"), &[]);
    assert_eq!(e.code, 2);
    assert!(e.to_string().contains("no loop curves"), "{e}");
    assert!(!d.join("empty.png").exists() && !d.join("bode.jpg").exists());
}

/// The numeric tick labels of one axis: `(value, pixel)` of the texts at `fixed` on the other
/// coordinate (`x` for a gain or phase axis's labels, `y` for the frequency axis's) between
/// `lo` and `hi` on their own. A label is drawn at its tick: its anchor is the gridline's pixel.
fn ticks(els: &[El], along_y: bool, fixed: f64, (lo, hi): (f64, f64)) -> Vec<(f64, f64)> {
    let (own, other) = if along_y { ("y", "x") } else { ("x", "y") };
    els.iter()
        .filter(|e| e.tag == "text" && e.num(other) == fixed)
        .filter_map(|e| Some((e.text.parse::<f64>().ok()?, e.num(own))))
        .filter(|&(_, p)| p >= lo && p <= hi)
        .collect()
}

/// The value at pixel `p` on an axis of ticks `(value, pixel)`, linear in `f(value)`.
fn read_axis(ticks: &[(f64, f64)], p: f64, f: fn(f64) -> f64, inv: fn(f64) -> f64) -> f64 {
    let (a, b) = (ticks[0], ticks[ticks.len() - 1]);
    inv(f(a.0) + (f(b.0) - f(a.0)) * (p - a.1) / (b.1 - a.1))
}

/// `ngpc analyze --plot` as a user runs it: the picture's gain and phase curves, read back
/// through the picture's own axis labels, are the JSON's linear response at every frequency of
/// its table, and its margin legend is the JSON's phase margin and crossover.
#[test]
fn ngpc_analyze_plot_draws_the_loop_its_json_reports() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = crate::common::scenario_path("default");
    let args = ["analyze", sc.to_str().unwrap(), "--linear-only"];
    let out = crate::common::ngpc_ok(
        d,
        &[&args[..], &["--json", "a.json", "--plot", "a.svg"]].concat(),
    );
    assert!(out.contains("picture: a.svg"), "{out}");
    let json = crate::common::read_json(&d.join("a.json"));
    let c = &json["controllers"][0];
    let els = elements(&std::fs::read_to_string(d.join("a.svg")).unwrap());
    // The Bode panels: gain above phase, both over the frequency axis; labels at x = 60.
    let y_label = els
        .iter()
        .find(|e| e.tag == "text" && e.text.starts_with("phase ∠L"))
        .unwrap()
        .num("y");
    let label_x = els
        .iter()
        .find(|e| e.tag == "text" && e.text == "0")
        .unwrap()
        .num("x");
    let gain_axis = ticks(&els, true, label_x, (0.0, y_label));
    let phase_axis = ticks(&els, true, label_x, (y_label, 940.0));
    let freq_row = els
        .iter()
        .find(|e| e.tag == "text" && e.text == "100")
        .unwrap()
        .num("y");
    let freq_axis = ticks(&els, false, freq_row, (0.0, 700.0));
    assert!(gain_axis.len() >= 3 && phase_axis.len() >= 3 && freq_axis.len() >= 2);
    let curves = curves_of(&els, BLUE);
    let (gain, phase) = (&curves[0], &curves[1]);
    let x_of = |w: f64| {
        let (a, b) = (freq_axis[0], freq_axis[freq_axis.len() - 1]);
        a.1 + (b.1 - a.1) * (w.log10() - a.0.log10()) / (b.0.log10() - a.0.log10())
    };
    let id = |v: f64| v;
    let mut compared = 0;
    for p in c["linear"].as_array().unwrap() {
        let w = p["omega_rad_s"].as_f64().unwrap();
        let (Some(yg), Some(yp)) = (y_at(gain, x_of(w)), y_at(phase, x_of(w))) else {
            continue;
        };
        let (db, deg) = (
            p["gain_db"].as_f64().unwrap(),
            p["phase_deg"].as_f64().unwrap(),
        );
        // One pixel is 0.12 dB and 0.6°: the curve is drawn on whole pixels.
        let drawn_db = read_axis(&gain_axis, yg, id, id);
        let drawn_deg = read_axis(&phase_axis, yp, id, id);
        assert!(
            (drawn_db - db).abs() < 0.5,
            "at {w} rad/s: drawn {drawn_db} dB, JSON {db} dB"
        );
        assert!(
            (drawn_deg - deg).abs() < 2.5,
            "at {w} rad/s: drawn {drawn_deg}°, JSON {deg}°"
        );
        compared += 1;
    }
    assert!(
        compared >= 20,
        "only {compared} of the table's frequencies are on the picture"
    );
    // The legend's phase margin and crossover, read back, are the JSON's to its 3 digits.
    let pm = c["phase_margin_deg"].as_f64().unwrap();
    let wc = c["gain_crossover_rad_s"].as_f64().unwrap();
    let legend = els
        .iter()
        .find_map(|e| e.text.strip_prefix("PM "))
        .expect("a phase margin in the legend");
    let (deg, at) = legend.split_once("° at ").unwrap();
    let (deg, at): (f64, f64) = (
        deg.parse().unwrap(),
        at.trim_end_matches(" rad/s").parse().unwrap(),
    );
    assert!(
        (deg / pm - 1.0).abs() < 5e-3 && (at / wc - 1.0).abs() < 5e-3,
        "legend `PM {legend}`, JSON {pm}° at {wc}"
    );
    // The crossover's ring sits on the gain curve at 0 dB, at the JSON's crossover frequency.
    let ring = stroked(&els, "circle", BLUE, "2")[0];
    let ring_w = read_axis(&freq_axis, ring.num("cx"), f64::log10, |v| 10f64.powf(v));
    let ring_db = read_axis(&gain_axis, ring.num("cy"), id, id);
    assert!(
        (ring_w / wc - 1.0).abs() < 0.02,
        "ring at {ring_w} rad/s, JSON {wc}"
    );
    assert!(ring_db.abs() < 0.3, "ring at {ring_db} dB");
}

/// `ngpc analyze --plot` of a formula model says its units: the measured points' amplitudes
/// in u's unit (`units.u = "A^2"` on the maglev), the operating point with the output's.
#[test]
fn the_loop_picture_says_the_models_units() {
    let dir = tempfile::tempdir().unwrap();
    let sc = crate::common::root().join("models/scenarios/maglev.toml");
    let (code, out, err) = crate::common::ngpc_in(
        dir.path(),
        &["analyze", sc.to_str().unwrap(), "--plot", "l.svg"],
    );
    assert_eq!(code, 0, "{out}{err}");
    let svg = std::fs::read_to_string(dir.path().join("l.svg")).unwrap();
    let amplitudes: Vec<&str> = svg
        .split("amplitude ")
        .skip(1)
        .map(|rest| rest.split('<').next().unwrap_or("").trim())
        .collect();
    assert!(!amplitudes.is_empty(), "a legend of amplitudes");
    for a in &amplitudes {
        assert!(a.ends_with(" A^2"), "`amplitude {a}` in u's unit, A^2");
    }
    assert!(
        svg.contains("at rest at -0.002 m ("),
        "the operating point with its unit"
    );
}

/// `ngpc analyze --plot` of a scenario whose controllers' default grids barely overlap (ngpc's
/// loop crosses near 9 rad/s, the observer's near 36 rad/s): every loop's gain curve spans
/// the same frequencies, so the controllers compare on one picture; and each linear curve is
/// drawn after every marker, so no measured point hides it.
#[test]
fn analyze_draws_every_loop_over_one_span_and_its_lines_over_the_markers() {
    let dir = tempfile::tempdir().unwrap();
    let sc = crate::common::root().join("models/scenarios/load-step.toml");
    let out = crate::common::ngpc_ok(
        dir.path(),
        &[
            "analyze",
            sc.to_str().unwrap(),
            "--controller",
            "ngpc",
            "--controller",
            "ngpc-observer",
            "--plant",
            "model",
            "--plot",
            "a.svg",
        ],
    );
    assert!(out.contains("picture: a.svg"), "{out}");
    let svg = std::fs::read_to_string(dir.path().join("a.svg")).unwrap();
    let els = elements(&svg);
    let (blue, orange) = (curves_of(&els, BLUE), curves_of(&els, ORANGE));
    // The first curve of each colour is its gain in panel (a).
    let span = |c: &[(f64, f64)]| {
        c.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.0), hi.max(p.0))
            })
    };
    let (b, o) = (span(&blue[0]), span(&orange[0]));
    assert!(
        (b.0 - o.0).abs() < 1.0 && (b.1 - o.1).abs() < 1.0,
        "{b:?} vs {o:?}"
    );
    let is_marker = |e: &El| {
        (e.tag == "circle" || e.tag == "polygon")
            && e.attr.get("fill").is_some_and(|f| f == BLUE || f == ORANGE)
    };
    let last_marker = els.iter().rposition(is_marker);
    let first_line = els.iter().position(|e| {
        e.tag == "polyline"
            && e.attr.get("stroke").is_some_and(|s| s == BLUE)
            && e.attr.get("stroke-width").is_some_and(|w| w == "2")
    });
    // Panel (a)'s markers precede its first line (drawn line-then-markers, none would).
    let l = first_line.expect("a gain line");
    assert!(last_marker.is_some(), "no measured markers");
    assert!(
        els[..l].iter().any(is_marker),
        "markers under the gain lines"
    );
}

/// Each gain crossing says what it means: where L is on the unit circle and how far its phase
/// must turn, which way, to reach −1; a crossing with L near +1 says so (the default loop has
/// one at 8.931 rad/s, phase margin −172.3°, L at 7.718°).
#[test]
fn each_gain_crossing_says_where_l_is_and_how_far_it_is_from_minus_one() {
    let dir = tempfile::tempdir().unwrap();
    let sc = crate::common::root().join("models/scenarios/default.toml");
    let out = crate::common::ngpc_ok(
        dir.path(),
        &["analyze", sc.to_str().unwrap(), "--json", "l.json"],
    );
    let line = out
        .lines()
        .find(|l| l.contains("gain crossings (|L| = 1)"))
        .unwrap_or_else(|| panic!("{out}"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("l.json")).unwrap()).unwrap();
    let crossings = json["controllers"][0]["gain_crossings"].as_array().unwrap();
    assert!(crossings.len() >= 2, "{crossings:?}");
    for c in crossings {
        let pm = c["phase_margin_deg"].as_f64().unwrap();
        let mut phase = pm - 180.0;
        if phase <= -180.0 {
            phase += 360.0;
        }
        let sig = |v: f64| ngpc_testbed::input::Sig::new(v).to_string();
        let want = format!(
            "{} rad/s (PM {} deg: L at {} deg{}, {} deg more {} reaches -1)",
            sig(c["omega_rad_s"].as_f64().unwrap()),
            sig(pm),
            sig(phase),
            if phase.abs() < 30.0 { ", near +1" } else { "" },
            sig(pm.abs()),
            if pm >= 0.0 { "lag" } else { "lead" }
        );
        assert!(line.contains(&want), "{want} in {line}");
    }
    assert!(line.contains("near +1"), "{line}");
}

/// Two controllers with one loop (on load-step, pid-predictive's L is ngpc-integral's, as the
/// paper's equivalence of the integral and PID predictive forms says): the later curve lies
/// under the earlier, and its legend says whose L it is; a loop that differs is named plainly.
#[test]
fn a_loop_equal_to_another_says_so_in_the_legend() {
    let dir = tempfile::tempdir().unwrap();
    let sc = crate::common::root().join("models/scenarios/load-step.toml");
    crate::common::ngpc_ok(
        dir.path(),
        &[
            "analyze",
            sc.to_str().unwrap(),
            "--linear-only",
            "--plot",
            "a.svg",
            "--json",
            "a.json",
        ],
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("a.json")).unwrap()).unwrap();
    let gain = |label: &str| -> Vec<f64> {
        json["controllers"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["controller"] == label)
            .unwrap()["linear"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["gain_db"].as_f64().unwrap())
            .collect()
    };
    assert_eq!(gain("pid-predictive"), gain("ngpc-integral"));
    let svg = std::fs::read_to_string(dir.path().join("a.svg")).unwrap();
    let texts: Vec<String> = elements(&svg)
        .into_iter()
        .filter(|e| e.tag == "text")
        .map(|e| e.text.replace("&apos;", "'"))
        .collect();
    assert!(
        texts
            .iter()
            .any(|t| t == "pid-predictive (L = ngpc-integral's)"),
        "{texts:?}"
    );
    assert!(texts.iter().any(|t| t == "ngpc"), "{texts:?}");
}
