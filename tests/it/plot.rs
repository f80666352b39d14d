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
    // The CSV named as the scenario, so the CSV's figure carries the same title.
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
    // Four runs, four colours on the picture (curves and legend swatches).
    for c in RUN_COLOURS {
        assert!(
            count(&px, c) > 300,
            "colour {c:?}: {} pixels",
            count(&px, c)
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
        "engine / ngpc",
        "model / pid-predictive",
        "reference y_d",
        "y [m]",
        "b [N]",
        "time [s]",
        "u [u]",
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
    assert!(svg.contains("iae [m·s]"), "the metric's unit");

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

#[test]
fn a_log_heat_maps_colour_bar_reads_whole_decades_or_1_2_5_steps() {
    let dir = tmp();
    sweep_csv(
        dir.path(),
        "grid.csv",
        &["plant.coulomb_n=0,0.25,0.5", "controller.horizon_s=0.5,1"],
    );
    let (code, _, err) = ngpc(
        dir.path(),
        &[
            "plot", "grid.csv", "-o", "grid.svg", "--metric", "iae", "--log",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let svg = std::fs::read_to_string(dir.path().join("grid.svg")).unwrap();
    // Every label of the form <digits>e<exponent> has a whole exponent (no "1e-1.4").
    let texts: Vec<&str> = svg
        .split("<text")
        .skip(1)
        .filter_map(|t| t.split('>').nth(1)?.split('<').next())
        .map(str::trim)
        .collect();
    // The colour bar's: 8.8e-4 to 1.1e-2 spans the decades 1e-3 and 1e-2.
    assert!(
        texts.contains(&"1e-3") && texts.contains(&"1e-2"),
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
