//! `ngpc plot` and `--plot`: pictures of runs (the paper's Figures 5/6) and of sweeps, in PNG
//! and SVG, of the expected size, with every run's colour and the axes' units on them; bad
//! input is exit 2 naming what is wrong.

use std::path::{Path, PathBuf};

use crate::common::{ngpc_in as ngpc, scenario_file as scenario, short_scenario};

/// Width, height and RGB pixels of a PNG.
fn decode(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let px = buf[..info.buffer_size()]
        .chunks(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    (info.width, info.height, px)
}

fn count(px: &[[u8; 3]], c: [u8; 3]) -> usize {
    px.iter().filter(|p| **p == c).count()
}

/// The first four colours a figure gives its runs (Tableau 10).
const RUN_COLOURS: [[u8; 3]; 4] = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40]];

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

#[test]
fn a_comparison_picture_from_the_run_and_from_its_csv_is_the_same_figure() {
    let dir = tmp();
    // The CSV carries the scenario's name, so its figure has the same title.
    let (code, _, err) = ngpc(
        dir.path(),
        &[
            "compare",
            &scenario("coulomb-friction"),
            "--no-save",
            "--duration",
            "3",
            "--csv",
            "coulomb-friction.csv",
            "--plot",
            "direct.png",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = ngpc(
        dir.path(),
        &["plot", "coulomb-friction.csv", "-o", "from-csv.png"],
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("from-csv.png"), "{out}");
    let direct = std::fs::read(dir.path().join("direct.png")).unwrap();
    let from_csv = std::fs::read(dir.path().join("from-csv.png")).unwrap();
    assert!(direct == from_csv, "the CSV round trip changed the picture");

    let (w, h, px) = decode(&dir.path().join("direct.png"));
    assert_eq!((w, h), (1200, 900));
    let white = count(&px, [255, 255, 255]);
    let inked = px.len() - white;
    assert!(
        inked > px.len() / 50 && inked < px.len() / 2,
        "{inked} of {} pixels inked",
        px.len()
    );
    // Two controllers, two colours on the picture (curves and legend swatches), each on both
    // plants.
    for c in &RUN_COLOURS[..2] {
        assert!(
            count(&px, *c) > 300,
            "colour {c:?}: {} pixels",
            count(&px, *c)
        );
    }
    assert!(count(&px, [0, 0, 0]) > 500, "no black (reference, text)");
}

#[test]
fn an_svg_carries_the_legend_and_the_units() {
    let dir = tmp();
    let (code, _, err) = ngpc(
        dir.path(),
        &[
            "compare",
            &scenario("model-error"),
            "--no-save",
            "--duration",
            "2",
            "--plot",
            "fig6.svg",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let svg = std::fs::read_to_string(dir.path().join("fig6.svg")).unwrap();
    assert!(svg.starts_with("<svg"), "{}", &svg[..80.min(svg.len())]);
    for text in [
        "ngpc",
        "pid-predictive",
        "engine plant (line style)",
        "model plant (line style)",
        "reference y_d",
        "position [m]",
        "b [N]",
        "time [s]",
        "u (actuator command, no unit)",
    ] {
        assert!(svg.contains(text), "no `{text}` in the SVG");
    }
}

/// A sweep of (a 2 s copy of) the Figure 5 scenario on the model plant, as CSV `dir/name`.
fn sweep_csv(dir: &Path, name: &str, sets: &[&str]) -> PathBuf {
    let mut args = vec![
        "sweep".to_owned(),
        short_scenario(dir, "coulomb-friction", 2.0),
        "--plant".into(),
        "model".into(),
        "--csv".into(),
        name.into(),
    ];
    for s in sets {
        args.push("--set".into());
        args.push(s.to_string());
    }
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, _, err) = ngpc(dir, &a);
    assert_eq!(code, 0, "{err}");
    dir.join(name)
}

#[test]
fn a_sweep_picture_a_curve_per_controller_or_a_heat_map() {
    let dir = tmp();
    sweep_csv(dir.path(), "b0.csv", &["plant.coulomb_n=0:0.5:6"]);
    let (code, _, err) = ngpc(dir.path(), &["plot", "b0.csv"]);
    assert_eq!(code, 0, "{err}");
    let (w, h, px) = decode(&dir.path().join("b0.png"));
    assert_eq!((w, h), (1100, 650));
    for c in &RUN_COLOURS[..2] {
        assert!(
            count(&px, *c) > 200,
            "colour {c:?}: {} pixels",
            count(&px, *c)
        );
    }
    let (code, _, err) = ngpc(
        dir.path(),
        &["plot", "b0.csv", "-o", "b0.svg", "--metric", "iae"],
    );
    assert_eq!(code, 0, "{err}");
    let svg = std::fs::read_to_string(dir.path().join("b0.svg")).unwrap();
    assert!(svg.contains("plant.coulomb_n [N]"), "the swept key's unit");
    assert!(svg.contains("iae of position [m·s]"), "the metric's unit");

    sweep_csv(
        dir.path(),
        "grid.csv",
        &["plant.coulomb_n=0,0.25,0.5", "controller.horizon_s=0.5,1"],
    );
    let (code, _, err) = ngpc(dir.path(), &["plot", "grid.csv", "-o", "grid.png"]);
    assert_eq!(code, 0, "{err}");
    let (w, h, px) = decode(&dir.path().join("grid.png"));
    assert_eq!((w, h), (1100, 650));
    // A heat map is mostly colour: far more inked pixels than a line plot.
    let inked = px.iter().filter(|p| **p != [255, 255, 255]).count();
    assert!(inked > px.len() / 4, "{inked} of {} inked", px.len());
}

#[test]
fn bad_plot_input_is_exit_2_naming_what_is_wrong() {
    let dir = tmp();
    sweep_csv(dir.path(), "s.csv", &["plant.coulomb_n=0,0.5"]);
    std::fs::write(dir.path().join("junk.csv"), "a,b\n1,2\n").unwrap();
    std::fs::copy(dir.path().join("s.csv"), dir.path().join("s.png")).unwrap();
    std::fs::write(
        dir.path().join("short.csv"),
        "plant,controller,time[s]\nengine,x\n",
    )
    .unwrap();
    for (args, needle) in [
        (vec!["plot", "s.csv", "--metric", "nope"], "--metric nope"),
        (
            vec!["plot", "s.csv", "--x", "plant.mass_kg"],
            "--x plant.mass_kg",
        ),
        (
            vec!["plot", "s.csv", "-o", "s.jpg"],
            "s.jpg: a picture is .png or .svg",
        ),
        (vec!["plot", "s.png"], "is the input"),
        (vec!["plot", "junk.csv"], "junk.csv: line 1"),
        (vec!["plot", "short.csv"], "short.csv"),
        (vec!["plot", "missing.csv"], "missing.csv: cannot read"),
    ] {
        let (code, _, err) = ngpc(dir.path(), &args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    // `--plot` with a wrong extension is refused before anything runs.
    let (code, _, err) = ngpc(
        dir.path(),
        &["run", &scenario("default"), "--no-save", "--plot", "x.gif"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("x.gif"), "{err}");
}

/// A run's label and its cells `(time, reference, error, estimate, truth, u)`.
type RunCells<'a> = (&'a str, [&'a str; 6]);

/// A run CSV with the columns a figure draws: each run's rows `(time, reference, error,
/// estimate, truth, u)` as cells.
fn run_csv(dir: &Path, name: &str, runs: &[RunCells<'_>]) -> PathBuf {
    let mut text = "plant,controller,time[s],reference[m],error[m],disturbance_estimate[N],\
                    true_lumped_disturbance[N],u_applied[u]\n"
        .to_owned();
    for (label, cells) in runs {
        for k in 0..3 {
            // Three ticks; a cell `x` stands for a finite value of its own.
            let row: Vec<String> = cells
                .iter()
                .map(|c| match *c {
                    "x" => format!("{}", 0.001 * k as f64 + 0.5),
                    c => c.to_owned(),
                })
                .collect();
            text.push_str(&format!("engine,{label},{}\n", row.join(",")));
        }
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_run_csv_curve_with_nothing_finite_is_exit_2_naming_the_file_and_column() {
    let dir = tmp();
    let d = dir.path();
    let good = ["x"; 6];
    // The control: finite everywhere draws.
    run_csv(d, "good.csv", &[("a", good)]);
    let (code, _, err) = ngpc(d, &["plot", "good.csv", "-o", "good.png"]);
    assert_eq!(code, 0, "{err}");
    // 9 cases: (the runs, the column named, the run named).
    let cases: [(&[RunCells<'_>], &str, &str); 9] = [
        (&[("a", ["x", "x", "x", "x", "x", "NaN"])], "u_applied", "a"),
        (&[("a", ["x", "inf", "x", "x", "x", "x"])], "reference", "a"),
        (
            &[("a", ["x", "x", "x", "x", "", "x"])],
            "true_lumped_disturbance",
            "a",
        ),
        (&[("a", ["NaN", "x", "x", "x", "x", "x"])], "time", "a"),
        (
            &[("a", ["x", "x", "x", "NaN", "x", "x"])],
            "disturbance_estimate",
            "a",
        ),
        (&[("a", ["x", "x", "-inf", "x", "x", "x"])], "error", "a"),
        (
            &[("a", good), ("b", ["x", "x", "x", "x", "x", "NaN"])],
            "u_applied",
            "b",
        ),
        (&[("a", ["", "", "", "", "", ""])], "time", "a"),
        (
            &[("a", ["x", "x", "x", "", "x", "1e999"])],
            "u_applied",
            "a",
        ),
    ];
    for (i, (runs, column, run)) in cases.iter().enumerate() {
        let name = format!("bad{i}.csv");
        run_csv(d, &name, runs);
        let png = format!("bad{i}.png");
        let (code, out, err) = ngpc(d, &["plot", &name, "-o", &png]);
        assert_eq!(code, 2, "{name} {runs:?}: {out}{err}");
        assert!(
            err.contains(&name) && err.contains(&format!("column `{column}")),
            "{runs:?}: {err}"
        );
        assert!(err.contains(&format!("engine / {run}")), "{runs:?}: {err}");
        assert!(err.contains("nothing finite to draw"), "{err}");
        assert!(!d.join(&png).exists(), "no picture");
    }
}

#[test]
fn the_picture_never_overwrites_its_input_and_sweep_flags_need_a_sweep() {
    let dir = tmp();
    let d = dir.path();
    let csv = run_csv(d, "r.csv", &[("a", ["x"; 6])]);
    let before = std::fs::read(&csv).unwrap();
    std::os::unix::fs::symlink(&csv, d.join("link.png")).unwrap();
    std::fs::copy(&csv, d.join("r.png")).unwrap();
    // 4 cases: the same name, ./, an absolute path, a link to the input.
    let abs = d.join("r.png").display().to_string();
    for (input, out) in [
        ("r.png", None),
        ("r.png", Some("./r.png")),
        ("r.png", Some(abs.as_str())),
        ("r.csv", Some("link.png")),
    ] {
        let mut args = vec!["plot", input];
        if let Some(o) = out {
            args.extend(["-o", o]);
        }
        let (code, _, err) = ngpc(d, &args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains("is the input") && err.contains("-o"), "{err}");
    }
    assert_eq!(
        std::fs::read(&csv).unwrap(),
        before,
        "the input is untouched"
    );
    assert_eq!(std::fs::read(d.join("r.png")).unwrap(), before);
    // 5 cases: a flag only a sweep picture reads, given with a run CSV, is refused by name.
    for flags in [
        &["--metric", "iae"][..],
        &["--x", "plant.coulomb_n"],
        &["--y", "plant.coulomb_n"],
        &["--log"],
        &["--linear"],
    ] {
        let mut args = vec!["plot", "r.csv", "-o", "p.png"];
        args.extend_from_slice(flags);
        let (code, _, err) = ngpc(d, &args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains(&format!("{}: only for a sweep CSV", flags[0])) && err.contains("r.csv"),
            "{err}"
        );
        assert!(!d.join("p.png").exists());
    }
}

#[test]
fn a_heat_map_of_more_cells_than_pixels_is_refused() {
    let dir = tmp();
    let d = dir.path();
    // 1001 rows on the diagonal: 1001 × 1001 cells asked for by --x and --y.
    let metrics = ngpc_testbed::output::Summary::METRICS;
    let mut text = format!(
        "variant,plant.coulomb_n,controller.horizon_s,plant,controller,kind,status,{}\n",
        metrics.join(",")
    );
    for v in 0..1001 {
        let m = vec!["1"; metrics.len()].join(",");
        text.push_str(&format!("{v},{v},{v},model,ngpc,ngpc,ok,{m}\n"));
    }
    std::fs::write(d.join("diag.csv"), text).unwrap();
    let (code, _, err) = ngpc(
        d,
        &[
            "plot",
            "diag.csv",
            "--x",
            "plant.coulomb_n",
            "--y",
            "controller.horizon_s",
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("1001 × 1001 cells") && err.contains("--x plant.coulomb_n"),
        "{err}"
    );
    // One key against the metric draws.
    let (code, _, err) = ngpc(d, &["plot", "diag.csv", "--x", "plant.coulomb_n"]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn run_names_the_picture_and_the_tables_it_wrote_as_it_names_the_recording() {
    let dir = tempfile::tempdir().unwrap();
    let sc = crate::common::scenario_file("default");
    let out = crate::common::ngpc_ok(
        dir.path(),
        &[
            "run",
            &sc,
            "--no-save",
            "--duration",
            "0.2",
            "--plot",
            "p.svg",
            "--csv",
            "c.csv",
            "--summary",
            "s.json",
        ],
    );
    for line in ["picture: p.svg", "csv: c.csv", "summary: s.json"] {
        assert!(out.lines().any(|l| l == line), "no `{line}` in\n{out}");
    }
    assert!(dir.path().join("p.svg").is_file());
}

/// The SVG of the IAE heat map over friction and horizon (a 2 s copy of Figure 5's scenario on
/// the model plant), its colour scale `--log` or `--linear`.
fn iae_heat_map(scale: &str) -> String {
    let dir = tmp();
    sweep_csv(
        dir.path(),
        "grid.csv",
        &["plant.coulomb_n=0,0.25,0.5", "controller.horizon_s=0.5,1"],
    );
    let (code, _, err) = ngpc(
        dir.path(),
        &[
            "plot", "grid.csv", "-o", "grid.svg", "--metric", "iae", scale,
        ],
    );
    assert_eq!(code, 0, "{err}");
    std::fs::read_to_string(dir.path().join("grid.svg")).unwrap()
}

#[test]
fn a_log_heat_maps_colour_bar_reads_whole_decades_or_1_2_5_steps() {
    let svg = iae_heat_map("--log");
    // Every label of the form <digits>e<exponent> has a whole exponent (no "1e-1.4").
    let texts: Vec<&str> = svg
        .split("<text")
        .skip(1)
        .filter_map(|t| t.split('>').nth(1)?.split('<').next())
        .map(str::trim)
        .collect();
    // The colour bar's: 8.8e-4 to 1.1e-2 spans the decades 1e-3 and 1e-2, written as the
    // tables write them.
    assert!(
        texts.contains(&"0.001") && texts.contains(&"0.01"),
        "{texts:?}"
    );
    let ticks: Vec<&&str> = texts
        .iter()
        .filter(|t| {
            t.split_once('e').is_some_and(|(m, e)| {
                m.parse::<f64>().is_ok()
                    && e.trim_start_matches('-')
                        .chars()
                        .all(|c| c.is_ascii_digit() || c == '.')
            })
        })
        .collect();
    assert!(!ticks.is_empty(), "no tick labels in {texts:?}");
    for t in ticks {
        let (m, e) = t.split_once('e').unwrap();
        assert!(e.parse::<i32>().is_ok() || m.contains('.'), "tick {t}");
        assert!(!e.contains('.'), "a fractional exponent: {t}");
    }
}

// ---- Read back from the SVG: what a picture says, where its labels lie, how its lines are
// drawn (plotters' SVG: `<text x y dy text-anchor font-size [transform=rotate]>`, one
// `<polyline stroke stroke-width points>` per solid line or per dash).

/// A text of an SVG picture: its anchor, its box estimated from the font size, its text.
#[derive(Debug, Clone)]
struct SvgText {
    x: f64,
    y: f64,
    /// Left, top, right, bottom, in pixels.
    bbox: (f64, f64, f64, f64),
    text: String,
}

fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let at = tag.find(&format!(" {name}=\""))? + name.len() + 3;
    tag[at..].split('"').next()
}

/// The width of `text` at `px` pixels in DejaVu Sans, estimated per character (digits and
/// capitals 0.64 em, narrow marks 0.32 em, the rest 0.6 em): independent of the font metrics
/// the picture is laid out with.
fn estimated_width(text: &str, px: f64) -> f64 {
    text.chars()
        .map(|c| match c {
            '.' | ',' | ':' | ';' | 'i' | 'l' | 'j' | ' ' | '|' | '\'' | '(' | ')' | '[' | ']'
            | 't' | 'f' | 'r' => 0.4,
            c if c.is_ascii_digit() || c.is_ascii_uppercase() => 0.64,
            _ => 0.6,
        })
        .sum::<f64>()
        * px
}

fn svg_texts(svg: &str) -> Vec<SvgText> {
    svg.split("<text")
        .skip(1)
        .filter_map(|chunk| {
            let (tag, rest) = chunk.split_once('>')?;
            let text = rest.split("</text>").next()?.trim().replace("&amp;", "&");
            let num = |n: &str| attr(tag, n).and_then(|v| v.parse::<f64>().ok());
            let (x, y) = (num("x")?, num("y")?);
            // The size in the SVG's user units: pixels (plotters writes a size asked for in
            // points as px = pt / 1.24).
            let px = num("font-size")?;
            let w = estimated_width(&text, px);
            let (h0, h1) = match attr(tag, "text-anchor") {
                Some("middle") => (-w / 2.0, w / 2.0),
                Some("end") => (-w, 0.0),
                _ => (0.0, w),
            };
            let (v0, v1) = match attr(tag, "dy") {
                Some("0.76em") => (0.0, px),
                Some("0.5ex") => (-px / 2.0, px / 2.0),
                Some("-0.5ex") => (-px, 0.0),
                _ => (-0.8 * px, 0.2 * px),
            };
            let bbox = if attr(tag, "transform").is_some_and(|t| t.starts_with("rotate(270")) {
                (x + v0, y - h1, x + v1, y - h0)
            } else {
                (x + h0, y + v0, x + h1, y + v1)
            };
            Some(SvgText { x, y, bbox, text })
        })
        .collect()
}

/// A polyline of an SVG picture: its stroke colour, width, opacity and points.
#[derive(Debug)]
struct SvgLine {
    stroke: String,
    width: u32,
    opacity: f64,
    points: Vec<(f64, f64)>,
}

fn svg_lines(svg: &str) -> Vec<SvgLine> {
    svg.split("<polyline")
        .skip(1)
        .filter_map(|chunk| {
            let tag = chunk.split("/>").next()?;
            let points = attr(tag, "points")?
                .split_whitespace()
                .filter_map(|p| {
                    let (a, b) = p.split_once(',')?;
                    Some((a.parse().ok()?, b.parse().ok()?))
                })
                .collect();
            Some(SvgLine {
                stroke: attr(tag, "stroke")?.to_owned(),
                width: attr(tag, "stroke-width")?.parse().ok()?,
                opacity: attr(tag, "opacity")
                    .and_then(|o| o.parse().ok())
                    .unwrap_or(1.0),
                points,
            })
        })
        .collect()
}

fn hex([r, g, b]: [u8; 3]) -> String {
    format!("#{r:02X}{g:02X}{b:02X}")
}

/// The first five colours a figure gives its controllers (Tableau 10).
const CONTROLLER_COLOURS: [[u8; 3]; 5] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
];

/// A sweep CSV as `ngpc sweep --csv` writes it, over `plant.coulomb_n` (x) and
/// `controller.horizon_s` (y), for each (plant, controller) of `series`: the steady-state
/// error and the settling time of each cell by `cell(i, j, series)` (`""`: no value), every
/// other metric 1.
fn grid_csv(
    dir: &Path,
    name: &str,
    xs: &[&str],
    ys: &[&str],
    series: &[(&str, &str)],
    cell: impl Fn(usize, usize, usize) -> (String, String),
) -> PathBuf {
    let metrics = ngpc_testbed::output::Summary::METRICS;
    let mut text = format!(
        "variant,plant.coulomb_n,controller.horizon_s,plant,controller,kind,status,{},scenario,\
         output,output_unit,input_unit,disturbance_unit\n",
        metrics.join(",")
    );
    let mut v = 0;
    for (i, x) in xs.iter().enumerate() {
        for (j, y) in ys.iter().enumerate() {
            for (s, (plant, controller)) in series.iter().enumerate() {
                let (sse, settle) = cell(i, j, s);
                let m: Vec<String> = metrics
                    .iter()
                    .map(|m| match *m {
                        "steady_state_error" => sse.clone(),
                        "settling_time_s" => settle.clone(),
                        _ => "1".into(),
                    })
                    .collect();
                text.push_str(&format!(
                    "{v},{x},{y},{plant},\"{controller}\",ngpc,ok,{},grid-study,position,m,u,N\n",
                    m.join(",")
                ));
            }
            v += 1;
        }
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn plot_svg(dir: &Path, args: &[&str]) -> String {
    let out = args
        .iter()
        .position(|a| *a == "-o")
        .map(|i| args[i + 1])
        .expect("-o");
    let (code, _, err) = ngpc(dir, args);
    assert_eq!(code, 0, "{args:?}: {err}");
    std::fs::read_to_string(dir.join(out)).unwrap()
}

#[test]
fn a_log_heat_map_writes_a_zero_cell_as_0_and_hatches_it() {
    let dir = tmp();
    let d = dir.path();
    // 3 × 2 cells; the cell (0, 0) is exactly 0, the others 10^-(1 + i + 3j) · 1.5 (each
    // value once).
    let value = |i: usize, j: usize| -> f64 {
        if (i, j) == (0, 0) {
            0.0
        } else {
            1.5 * 10f64.powi(-(1 + i as i32 + 3 * j as i32))
        }
    };
    grid_csv(
        d,
        "g.csv",
        &["0.05", "0.1", "0.2"],
        &["0.5", "1"],
        &[("model", "ngpc")],
        |i, j, _| (format!("{}", value(i, j)), "0.5".into()),
    );
    let svg = plot_svg(d, &["plot", "g.csv", "-o", "g.svg", "--log"]);
    let texts: Vec<String> = svg_texts(&svg).into_iter().map(|t| t.text).collect();
    // Each cell says its own value: 0 as 0, the others to 2 digits; none says the floor
    // twice (the value the log scale puts 0 at, 1.5e-6, is the smallest positive one's).
    for i in 0..3 {
        for j in 0..2 {
            let want = match value(i, j) {
                0.0 => "0".to_owned(),
                v => format!("{v:.1e}"),
            };
            assert_eq!(
                texts.iter().filter(|t| **t == want).count(),
                1,
                "cell ({i}, {j}) = {want}: {texts:?}"
            );
        }
    }
    // The zero cell is hatched, and only it: every hatch line lies inside the one pale cell.
    let rects: Vec<(f64, f64, f64, f64)> = svg
        .split("<rect")
        .skip(1)
        .filter_map(|c| {
            let tag = c.split("/>").next()?;
            (attr(tag, "fill")? == "#F5F5F5").then(|| {
                let n = |k| attr(tag, k).unwrap().parse::<f64>().unwrap();
                (n("x"), n("y"), n("x") + n("width"), n("y") + n("height"))
            })
        })
        .collect();
    assert_eq!(rects.len(), 1, "one cell off the log scale: {rects:?}");
    let (x0, y0, x1, y1) = rects[0];
    let hatch: Vec<SvgLine> = svg_lines(&svg)
        .into_iter()
        .filter(|l| l.stroke == "#969696")
        .collect();
    assert!(hatch.len() >= 5, "{} hatch lines", hatch.len());
    for l in &hatch {
        for &(x, y) in &l.points {
            assert!(
                x >= x0 - 1.0 && x <= x1 + 1.0 && y >= y0 - 1.0 && y <= y1 + 1.0,
                "a hatch point ({x}, {y}) outside the zero cell {:?}",
                rects[0]
            );
        }
    }
    // The "0" is written inside that cell, and the legend says what the hatch means.
    let zero = svg_texts(&svg).into_iter().find(|t| t.text == "0").unwrap();
    assert!(
        zero.x > x0 && zero.x < x1 && zero.y > y0 && zero.y < y1,
        "{zero:?}"
    );
    assert!(
        texts.iter().any(|t| t.contains("hatched")),
        "no note on the hatch: {texts:?}"
    );
}

/// Whether box `a` lies inside box `b`, to `tol` pixels.
fn inside(a: (f64, f64, f64, f64), b: (f64, f64, f64, f64), tol: f64) -> bool {
    a.0 >= b.0 - tol && a.1 >= b.1 - tol && a.2 <= b.2 + tol && a.3 <= b.3 + tol
}

/// How far boxes `a` and `b` overlap: the lesser of the overlaps along x and y (≤ 0: apart).
fn overlap(a: (f64, f64, f64, f64), b: (f64, f64, f64, f64)) -> f64 {
    let dx = a.2.min(b.2) - a.0.max(b.0);
    let dy = a.3.min(b.3) - a.1.max(b.1);
    dx.min(dy)
}

#[test]
fn heat_map_labels_stay_inside_their_panels_and_clear_of_each_other() {
    let dir = tmp();
    let d = dir.path();
    // Long grid values, many of them, and long controller labels, in 2 × 2 panels.
    let xs: Vec<String> = (0..14)
        .map(|k| format!("{}", 0.123456789 + k as f64 * 1.0000001))
        .collect();
    let ys: Vec<String> = (0..9)
        .map(|k| format!("{}", 1e-7 * (k + 1) as f64 / 3.0))
        .collect();
    let xr: Vec<&str> = xs.iter().map(String::as_str).collect();
    let yr: Vec<&str> = ys.iter().map(String::as_str).collect();
    let series = [
        (
            "engine",
            "ngpc-integral, back-calculation with a long label",
        ),
        ("engine", "pid-predictive"),
        ("model", "ngpc-integral, back-calculation with a long label"),
        ("model", "pid-predictive"),
    ];
    grid_csv(d, "long.csv", &xr, &yr, &series, |i, j, s| {
        (format!("{}", 1e-3 * (1 + i + j + s) as f64), "0.5".into())
    });
    let svg = plot_svg(d, &["plot", "long.csv", "-o", "long.svg"]);
    let texts = svg_texts(&svg);
    assert!(texts.len() > 40, "{} texts", texts.len());
    // The picture: 1100 × 650, its title across the top, under it the colour bar the last
    // 170 px and the panels 2 × 2 beside it.
    let title = texts
        .iter()
        .find(|t| {
            t.text
                .starts_with("steady_state_error over plant.coulomb_n and")
        })
        .unwrap_or_else(|| {
            panic!(
                "a title in {:?}",
                texts.iter().map(|t| &t.text).collect::<Vec<_>>()
            )
        });
    let top = title.bbox.3;
    let (pw, ph) = (930.0 / 2.0, (650.0 - top) / 2.0);
    for t in &texts {
        let panel = if std::ptr::eq(t, title) {
            (0.0, 0.0, 1100.0, top)
        } else if t.x >= 930.0 {
            (930.0, top, 1100.0, 650.0)
        } else {
            let (c, r) = ((t.x / pw).floor(), ((t.y - top) / ph).floor());
            (c * pw, top + r * ph, (c + 1.0) * pw, top + (r + 1.0) * ph)
        };
        assert!(
            inside(t.bbox, panel, 1.0),
            "`{}` at {:?} leaves its panel {panel:?}",
            t.text,
            t.bbox
        );
    }
    for (k, a) in texts.iter().enumerate() {
        for b in &texts[k + 1..] {
            assert!(
                overlap(a.bbox, b.bbox) <= 1.0,
                "`{}` {:?} runs into `{}` {:?}",
                a.text,
                a.bbox,
                b.text,
                b.bbox
            );
        }
    }
    // The grid values that are written read back as the values (their shortest form).
    for t in texts.iter().filter(|t| t.text.starts_with("0.123")) {
        assert_eq!(t.text, xs[0], "a grid value shortened or rounded");
    }
}

#[test]
fn a_runs_picture_gives_each_controller_a_colour_and_each_plant_a_line_style() {
    let dir = tmp();
    let d = dir.path();
    // Figure 5 with five controllers.
    let extra = "[[controller]]\nkind = \"ngpc-observer\"\norder = 3\nhorizon_s = 1.0\np0 = 20.0\n\n\
                 [[controller]]\nkind = \"ngpc-integral\"\norder = 3\nhorizon_s = 1.0\n\n\
                 [[controller]]\nkind = \"pid\"\norder = 3\nhorizon_s = 1.0\n\n[reference]";
    let sc = crate::common::scenario_copy(
        d,
        "coulomb-friction",
        &[
            ("[reference]", extra),
            ("duration_s = 10.0", "duration_s = 1.0"),
        ],
    );
    let (code, _, err) = ngpc(
        d,
        &[
            "compare",
            &sc,
            "--no-save",
            "--plot",
            "five.svg",
            "--csv",
            "five.csv",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let svg = std::fs::read_to_string(d.join("five.svg")).unwrap();
    let texts: Vec<String> = svg_texts(&svg).into_iter().map(|t| t.text).collect();
    let names = [
        "ngpc",
        "pid-predictive",
        "ngpc-observer",
        "ngpc-integral",
        "pid",
    ];
    for n in names {
        assert_eq!(
            texts.iter().filter(|t| *t == n).count(),
            1,
            "one legend entry for {n}: {texts:?}"
        );
    }
    for t in [
        "engine plant (line style)",
        "model plant (line style)",
        "true b, engine",
        "true b, model",
    ] {
        assert!(texts.iter().any(|x| x == t), "no `{t}` in {texts:?}");
    }
    let lines = svg_lines(&svg);
    for (i, c) in CONTROLLER_COLOURS.iter().enumerate() {
        let mine: Vec<&SvgLine> = lines
            .iter()
            .filter(|l| l.stroke == hex(*c) && l.width == 2 && l.opacity == 1.0)
            .collect();
        // The engine's curves solid: each one polyline of hundreds of points (the output,
        // the effort, and the estimate where there is one).
        let solid = mine.iter().filter(|l| l.points.len() > 100).count();
        assert!(
            (2..=3).contains(&solid),
            "{}: {solid} solid curves",
            names[i]
        );
        // The model's dashed: many short pieces (and the true b's dots).
        let dashes = mine.iter().filter(|l| l.points.len() <= 12).count();
        assert!(dashes > 100, "{}: {dashes} dashes", names[i]);
        // The engine's true b as a pale band of the controller's colour, wider than a curve.
        assert!(
            lines
                .iter()
                .any(|l| l.stroke == hex(*c) && l.width == 6 && l.opacity < 0.5),
            "{}: no band",
            names[i]
        );
    }
    // `ngpc plot` of the CSV draws the same picture.
    let (code, _, err) = ngpc(d, &["plot", "five.csv", "-o", "again.svg"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_to_string(d.join("again.svg")).unwrap(), svg);
}

#[test]
fn runs_that_never_settle_are_marked_never_on_a_settling_time_plot() {
    let dir = tmp();
    let d = dir.path();
    // One key, two controllers: `b` never settles at the two larger values.
    let never = |i: usize, s: usize| s == 1 && i >= 1;
    grid_csv(
        d,
        "s.csv",
        &["0", "0.1", "0.2"],
        &["1"],
        &[("model", "a"), ("model", "b")],
        |i, _, s| {
            let settle = if never(i, s) {
                String::new()
            } else {
                format!("{}", 0.3 + 0.1 * i as f64)
            };
            ("1e-3".into(), settle)
        },
    );
    let svg = plot_svg(
        d,
        &[
            "plot",
            "s.csv",
            "-o",
            "s.svg",
            "--metric",
            "settling_time_s",
        ],
    );
    let texts = svg_texts(&svg);
    let mark = texts
        .iter()
        .find(|t| t.text == "never")
        .expect("a `never` mark");
    // At the top of the axis: above every numeric tick label.
    let ticks: Vec<&SvgText> = texts
        .iter()
        .filter(|t| t.text.parse::<f64>().is_ok() && (t.x - mark.x).abs() < 15.0)
        .collect();
    assert!(!ticks.is_empty());
    assert!(ticks.iter().all(|t| t.y > mark.y), "{mark:?} {ticks:?}");
    // One triangle per run that never settled, at the mark's height, in b's colour.
    let triangles: Vec<&str> = svg
        .split("<polygon")
        .skip(1)
        .filter_map(|c| c.split("/>").next())
        .filter(|t| attr(t, "fill") == Some(hex(CONTROLLER_COLOURS[1]).as_str()))
        .collect();
    assert_eq!(triangles.len(), 2, "{triangles:?}");
    assert!(
        texts.iter().any(|t| t.text.contains("never settle")),
        "no note"
    );
    // On a heat map: the cell says `never`.
    grid_csv(
        d,
        "h.csv",
        &["0", "0.1"],
        &["0.5", "1"],
        &[("model", "b")],
        |i, j, _| {
            let s = if (i, j) == (1, 1) { "" } else { "0.4" };
            ("1e-3".into(), s.into())
        },
    );
    let svg = plot_svg(
        d,
        &[
            "plot",
            "h.csv",
            "-o",
            "h.svg",
            "--metric",
            "settling_time_s",
        ],
    );
    // In the panel (left of the colour bar, whose one tick is the flat metric's 0.400).
    let texts: Vec<String> = svg_texts(&svg)
        .into_iter()
        .filter(|t| t.x < 930.0)
        .map(|t| t.text)
        .collect();
    assert_eq!(
        texts.iter().filter(|t| *t == "never").count(),
        1,
        "{texts:?}"
    );
    assert_eq!(
        texts.iter().filter(|t| *t == "0.400").count(),
        3,
        "{texts:?}"
    );
}

#[test]
fn a_second_swept_key_is_one_curve_per_value_or_refused_by_name() {
    let dir = tmp();
    let d = dir.path();
    grid_csv(
        d,
        "two.csv",
        &["0", "0.1", "0.2"],
        &["0.5", "1"],
        &[("engine", "ngpc"), ("model", "ngpc")],
        |i, j, _| (format!("{}", 1e-3 * (1 + i + 3 * j) as f64), "0.5".into()),
    );
    let svg = plot_svg(
        d,
        &["plot", "two.csv", "-o", "c.svg", "--x", "plant.coulomb_n"],
    );
    let texts: Vec<String> = svg_texts(&svg).into_iter().map(|t| t.text).collect();
    for t in ["ngpc, horizon_s = 0.5", "ngpc, horizon_s = 1"] {
        assert!(texts.iter().any(|x| x == t), "no `{t}` in {texts:?}");
    }
    // Two colours, one per value, each drawn on both plants (engine solid, model dashed).
    let lines = svg_lines(&svg);
    for c in &CONTROLLER_COLOURS[..2] {
        let mine: Vec<&SvgLine> = lines
            .iter()
            .filter(|l| l.stroke == hex(*c) && l.width == 2)
            .collect();
        assert!(mine.iter().any(|l| l.points.len() == 3), "a solid curve");
        assert!(
            mine.iter().filter(|l| l.points.len() == 2).count() > 10,
            "dashes"
        );
    }
    // No Monte Carlo note: nothing was pooled.
    assert!(
        !texts.iter().any(|t| t.contains("Monte Carlo")),
        "{texts:?}"
    );
    // More values than curves can be told apart: refused, naming the key and --y.
    let nine: Vec<String> = (0..9)
        .map(|k| format!("{}", 0.5 + 0.1 * k as f64))
        .collect();
    let nr: Vec<&str> = nine.iter().map(String::as_str).collect();
    grid_csv(
        d,
        "nine.csv",
        &["0", "0.1"],
        &nr,
        &[("model", "ngpc")],
        |_, _, _| ("1e-3".into(), "0.5".into()),
    );
    let (code, _, err) = ngpc(d, &["plot", "nine.csv", "--x", "plant.coulomb_n"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("controller.horizon_s (9 values)") && err.contains("--y controller.horizon_s"),
        "{err}"
    );
    assert!(!d.join("nine.png").exists());
}

#[test]
fn axes_carry_the_model_s_names_and_units_and_whole_ticks() {
    let dir = tmp();
    let d = dir.path();
    let (code, _, err) = ngpc(
        d,
        &[
            "compare",
            &scenario("coulomb-friction"),
            "--no-save",
            "--duration",
            "2",
            "--csv",
            "not-the-scenario-name.csv",
            "--plot",
            "direct.svg",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let svg = std::fs::read_to_string(d.join("direct.svg")).unwrap();
    let texts: Vec<String> = svg_texts(&svg).into_iter().map(|t| t.text).collect();
    for t in [
        "coulomb-friction",
        "position [m]",
        "b [N]",
        "time [s]",
        "u (actuator command, no unit)",
    ] {
        assert!(texts.iter().any(|x| x == t), "no `{t}` in {texts:?}");
    }
    for bad in ["u [u]", "y [m]", "-0.0", "-0", "m or m/s"] {
        assert!(!texts.iter().any(|x| x == bad), "`{bad}` in {texts:?}");
    }
    // The time axis ends on its last tick: 2 s is labelled.
    assert!(
        texts.iter().any(|x| x == "2.0"),
        "no tick at 2 s: {texts:?}"
    );
    // `ngpc plot` takes the scenario's name from the CSV, not the file's: the same picture.
    let (code, _, err) = ngpc(d, &["plot", "not-the-scenario-name.csv", "-o", "csv.svg"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_to_string(d.join("csv.svg")).unwrap(), svg);
    // A sweep names the output its metric is of, in its unit.
    sweep_csv(d, "b0.csv", &["plant.coulomb_n=0,0.5"]);
    let svg = plot_svg(d, &["plot", "b0.csv", "-o", "b0.svg", "--linear"]);
    let texts: Vec<String> = svg_texts(&svg).into_iter().map(|t| t.text).collect();
    assert!(
        texts
            .iter()
            .any(|t| t == "steady_state_error of position [m]"),
        "{texts:?}"
    );
    assert!(
        texts.iter().any(|t| t.starts_with("coulomb-friction:")),
        "the scenario's name: {texts:?}"
    );
    assert!(!texts.iter().any(|t| t.contains("m or m/s")), "{texts:?}");
}

/// A run's picture draws the reference on top (black, dashed, a colour no controller has),
/// lists only the truths it draws, and cuts an estimate that leaves the disturbance panel's
/// range where it leaves, marking the stretch off scale with its furthest value (the
/// estimate's minimum in the run's CSV) instead of a flat line along the edge.
#[test]
fn the_reference_is_on_top_and_what_is_off_scale_is_marked_not_flattened() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (code, _, err) = ngpc(
        d,
        &[
            "run",
            "--no-save",
            "--duration",
            "2",
            "--plot",
            "a.svg",
            "--csv",
            "a.csv",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let svg = std::fs::read_to_string(d.join("a.svg")).unwrap();
    let texts: Vec<String> = svg_texts(&svg).into_iter().map(|t| t.text).collect();
    assert!(texts.iter().any(|t| t == "true b, engine"), "{texts:?}");
    assert!(
        !texts.iter().any(|t| t == "true b, model"),
        "no model run: {texts:?}"
    );
    let csv = std::fs::read_to_string(d.join("a.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = head
        .iter()
        .position(|h| *h == "disturbance_estimate[N]")
        .unwrap();
    let min = lines
        .filter_map(|l| l.split(',').nth(k)?.parse::<f64>().ok())
        .fold(f64::INFINITY, f64::min);
    let want = format!("▼ {} off scale", ngpc_testbed::numbers::sig_text(min, 3));
    assert!(texts.contains(&want), "{want} in {texts:?}");
    // The reference: black and dashed (many short pieces), drawn after every run's curve.
    let lines = svg_lines(&svg);
    let black: Vec<usize> = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| l.stroke == "#000000" && l.width == 2)
        .map(|(i, _)| i)
        .collect();
    assert!(black.len() > 20, "dashed: {} pieces", black.len());
    let blue = hex(CONTROLLER_COLOURS[0]);
    let first_output = lines.iter().position(|l| l.stroke == blue).unwrap();
    assert!(black[0] > first_output, "the reference after the output");
}

/// `ngpc plot a.csv b.csv` overlays run CSVs: each run labelled by its scenario and
/// controller (by its file where two share a scenario), each source's reference drawn; a
/// sweep CSV among them is refused by name.
#[test]
fn several_run_csvs_overlay_in_one_figure_labelled_by_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = |name: &str| crate::common::root().join(format!("models/scenarios/{name}.toml"));
    for (name, csv) in [("coulomb-friction", "a.csv"), ("model-error", "b.csv")] {
        let (code, _, err) = ngpc(
            d,
            &[
                "run",
                sc(name).to_str().unwrap(),
                "--no-save",
                "--duration",
                "1",
                "--csv",
                csv,
            ],
        );
        assert_eq!(code, 0, "{err}");
    }
    let (code, out, err) = ngpc(d, &["plot", "a.csv", "b.csv", "-o", "ab.svg"]);
    assert_eq!(code, 0, "{out}{err}");
    let svg = std::fs::read_to_string(d.join("ab.svg")).unwrap();
    let texts: Vec<String> = svg_texts(&svg).into_iter().map(|t| t.text).collect();
    for want in [
        "coulomb-friction vs model-error",
        "coulomb-friction: ngpc",
        "coulomb-friction: pid-predictive",
        "model-error: ngpc",
        "model-error: pid-predictive",
    ] {
        assert!(texts.iter().any(|t| t == want), "{want} in {texts:?}");
    }
    // The same scenario twice: told apart by file.
    std::fs::copy(d.join("a.csv"), d.join("c.csv")).unwrap();
    let (code, _, err) = ngpc(d, &["plot", "a.csv", "c.csv", "-o", "ac.svg"]);
    assert_eq!(code, 0, "{err}");
    let svg = std::fs::read_to_string(d.join("ac.svg")).unwrap();
    assert!(svg.contains("a.csv: ngpc") && svg.contains("c.csv: ngpc"));
    // A sweep CSV among them.
    let (code, _, err) = ngpc(
        d,
        &[
            "sweep",
            sc("default").to_str().unwrap(),
            "--set",
            "plant.coulomb_n=0.1,0.2",
            "--set",
            "timing.duration_s=0.5",
            "--csv",
            "s.csv",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = ngpc(d, &["plot", "a.csv", "s.csv", "-o", "as.svg"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("s.csv: a sweep CSV"), "{err}");
    assert!(!d.join("as.svg").exists());
}

/// `ngpc sweep` of the shipped friction scenario in `d` with `sets` (each a `--set`) and `extra`
/// flags, its CSV `s.csv`.
fn friction_sweep(d: &Path, sets: &[&str], extra: &[&str]) {
    let sc = crate::common::root().join("models/scenarios/coulomb-friction.toml");
    let mut args = vec!["sweep", sc.to_str().unwrap(), "--csv", "s.csv"];
    for s in sets {
        args.extend(["--set", s]);
    }
    args.extend(extra);
    let (code, _, err) = ngpc(d, &args);
    assert_eq!(code, 0, "{err}");
}

/// `ngpc plot SWEEP.csv --variant K --record DIR` draws the time responses a sweep's `--record`
/// folder kept, one figure, each run labelled by its variant's swept values; the curves are the
/// variants' own (the two frictions end at different outputs, each the value the sweep's row
/// has), and a variant the sweep does not have, or a folder without its CSV, is refused.
#[test]
fn a_sweep_s_variants_time_responses_overlay_labelled_by_their_swept_values() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    friction_sweep(
        d,
        &["plant.coulomb_n=0,0.4", "timing.duration_s=2"],
        &["--record", "rec"],
    );
    let (code, out, err) = ngpc(
        d,
        &[
            "plot",
            "s.csv",
            "--variant",
            "0",
            "--variant",
            "1",
            "--record",
            "rec",
            "-o",
            "v.svg",
        ],
    );
    assert_eq!(code, 0, "{out}{err}");
    let svg = std::fs::read_to_string(d.join("v.svg")).unwrap();
    let texts: Vec<String> = svg_texts(&svg).into_iter().map(|t| t.text).collect();
    for want in [
        "coulomb-friction: sweep variants 0, 1",
        "plant.coulomb_n=0: ngpc",
        "plant.coulomb_n=0.4: ngpc",
    ] {
        assert!(texts.iter().any(|t| t == want), "{want} in {texts:?}");
    }
    // Two runs leave the disturbance panel at its start: their off-scale marks are stacked, not
    // printed over each other.
    let marks: Vec<SvgText> = svg_texts(&svg)
        .into_iter()
        .filter(|t| t.text.contains("off scale"))
        .collect();
    assert!(marks.len() >= 2, "{marks:?}");
    for (i, a) in marks.iter().enumerate() {
        for b in &marks[i + 1..] {
            let apart = a.bbox.2 <= b.bbox.0
                || b.bbox.2 <= a.bbox.0
                || a.bbox.3 <= b.bbox.1
                || b.bbox.3 <= a.bbox.1;
            assert!(apart, "{a:?} overlaps {b:?}");
        }
    }
    // The variants' CSVs are their runs: each ends (its last tick, 1 ms before the end) where
    // the sweep's row says the run ended, and the two frictions end apart.
    let mut ends = Vec::new();
    let sweep = std::fs::read_to_string(d.join("s.csv")).unwrap();
    let header: Vec<&str> = sweep.lines().next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    for line in sweep.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let (variant, controller) = (cells[0], cells[col("controller")]);
        let run = std::fs::read_to_string(d.join(format!("rec/coulomb-friction-v{variant}.csv")))
            .unwrap();
        let rh: Vec<&str> = run.lines().next().unwrap().split(',').collect();
        let (c_col, y_col) = (
            rh.iter().position(|h| *h == "controller").unwrap(),
            rh.iter().position(|h| h.starts_with("position[")).unwrap(),
        );
        let last = run
            .lines()
            .rfind(|l| l.split(',').nth(c_col) == Some(controller))
            .unwrap();
        let y: f64 = last.split(',').nth(y_col).unwrap().parse().unwrap();
        let want: f64 = cells[col("final_output")].parse().unwrap();
        assert!(
            (y - want).abs() < 1e-7,
            "variant {variant} {controller}: {y} vs {want}"
        );
        if controller == "ngpc" {
            ends.push(want);
        }
    }
    assert!((ends[0] - ends[1]).abs() > 1e-5, "{ends:?}");
    let (code, _, err) = ngpc(
        d,
        &[
            "plot",
            "s.csv",
            "--variant",
            "7",
            "--record",
            "rec",
            "-o",
            "x.svg",
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--variant 7: s.csv has no such variant (it has 0 to 1)"),
        "{err}"
    );
    let (code, _, err) = ngpc(
        d,
        &[
            "plot",
            "s.csv",
            "--variant",
            "0",
            "--record",
            ".",
            "-o",
            "x.svg",
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--variant 0: no ./coulomb-friction-v0.csv"),
        "{err}"
    );
    assert!(!d.join("x.svg").exists());
}

/// On a log metric axis the values ≤ 0 are drawn at the floor, and the picture says so inside
/// the plot with their count and the floor (read back from the SVG); the axis reads 1 and 10,
/// not 1e0 and 1e1. A sweep without zeros has no such note.
#[test]
fn a_log_sweep_axis_says_where_its_zeros_are_drawn() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    friction_sweep(d, &["plant.coulomb_n=0:0.5:3", "timing.duration_s=3"], &[]);
    // ngpc does not overshoot (0 %), pid-predictive does: zeros beside values over a decade.
    let sweep = std::fs::read_to_string(d.join("s.csv")).unwrap();
    let header: Vec<&str> = sweep.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "overshoot_pct").unwrap();
    let values: Vec<f64> = sweep
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect();
    let zeros = values.iter().filter(|v| **v <= 0.0).count();
    let floor = values
        .iter()
        .copied()
        .filter(|v| *v > 0.0)
        .fold(f64::INFINITY, f64::min);
    assert!(zeros > 0, "{values:?}");
    let (code, _, err) = ngpc(
        d,
        &[
            "plot",
            "s.csv",
            "--metric",
            "overshoot_pct",
            "--log",
            "-o",
            "o.svg",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let svg = std::fs::read_to_string(d.join("o.svg")).unwrap();
    let texts: Vec<String> = svg_texts(&svg).into_iter().map(|t| t.text).collect();
    let want = format!(
        "{zeros} value{} ≤ 0 drawn as rings at the floor {} (log axis)",
        if zeros == 1 { "" } else { "s" },
        ngpc_testbed::input::Sig::digits(floor, 3).trim()
    );
    assert!(texts.contains(&want), "{want} in {texts:?}");
    // Each point at the floor is a ring (an unfilled circle), each other point a dot.
    let rings = svg
        .split("<circle")
        .skip(1)
        .map(|c| c.split('>').next().unwrap_or(""))
        .filter(|c| c.contains("fill=\"none\"") && c.contains("r=\"5\""))
        .count();
    assert_eq!(rings, zeros, "{svg}");
    assert!(texts.iter().any(|t| t == "10"), "{texts:?}");
    assert!(!texts.iter().any(|t| t.starts_with("1e")), "{texts:?}");
    let (code, _, err) = ngpc(
        d,
        &["plot", "s.csv", "--metric", "iae", "--log", "-o", "i.svg"],
    );
    assert_eq!(code, 0, "{err}");
    let svg = std::fs::read_to_string(d.join("i.svg")).unwrap();
    assert!(!svg.contains("drawn at the floor"));
}

/// A heat map's cells are written in one form: where any value needs the exponent form (an IAE
/// of 8.8e-4 beside 1.1e-2), every cell has it, so that neighbours read alike.
#[test]
fn a_heat_map_writes_every_cell_in_one_form() {
    let svg = iae_heat_map("--linear");
    // The cells: the numbers written to three significant digits (the axes' and the colour
    // bar's ticks are round: 0.5, 1, 0.005).
    let cells: Vec<String> = svg_texts(&svg)
        .into_iter()
        .map(|t| t.text)
        .filter(|t| {
            let m = t.split('e').next().unwrap_or("");
            let digits: String = m.chars().filter(char::is_ascii_digit).collect();
            t.parse::<f64>().is_ok() && digits.trim_start_matches('0').len() == 3
        })
        .collect();
    assert!(cells.len() >= 6, "{cells:?}");
    let exp = cells.iter().filter(|c| c.contains('e')).count();
    assert!(exp == 0 || exp == cells.len(), "mixed forms: {cells:?}");
}
