//! Bad scenario files: one clear error each, naming the file, the key and (where it has one)
//! the line, and what is allowed.

use std::path::PathBuf;

use ngpc_testbed::scenario::{Scenario, ScenarioError};

use crate::common::{ngpc_in, root, scenario_copy, scenario_path};

fn urdf() -> String {
    root()
        .join("models/slider.urdf")
        .display()
        .to_string()
        .replace('\\', "/")
}

fn good() -> String {
    format!(
        r#"name = "t"
seed = 1

[plant]
urdf = "{}"
coulomb_n = 0.2

[[controller]]
kind = "pid-predictive"
order = 3
horizon_s = 1.0
p0 = 20.0

[reference]
kind = "step"
amplitude_m = 0.01

[timing]
step_s = 0.001
control_period_s = 0.001
duration_s = 1.0
"#,
        urdf()
    )
}

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::parse(text, &PathBuf::from("bad.toml"))
}

fn err(text: &str) -> String {
    let e = parse(text).unwrap_err().to_string();
    assert!(e.starts_with("bad.toml"), "names the file: {e}");
    e
}

fn with(from: &str, to: &str) -> String {
    let g = good();
    assert!(g.contains(from), "fixture has {from}");
    g.replacen(from, to, 1)
}

#[test]
fn the_good_fixture_and_the_shipped_scenarios_load() {
    let s = parse(&good()).unwrap();
    assert_eq!(s.period_steps, 1);
    for f in ["default", "coulomb-friction", "model-error"] {
        let s = Scenario::load(&scenario_path(f)).unwrap();
        assert_eq!(s.name, f);
        assert_eq!((s.step_s, s.period_steps, s.duration_s), (0.001, 1, 10.0));
        assert!(
            s.controllers
                .iter()
                .all(|c| c.order == 3 && c.horizon_s == 1.0)
        );
    }
}

#[test]
fn unknown_key() {
    let m = err(&with("seed = 1", "seed = 1\ncolour = \"red\""));
    assert!(m.contains("unknown field `colour`"), "{m}");
    assert!(m.contains("line 3"), "names the line: {m}");
}

#[test]
fn unknown_key_in_a_table() {
    let m = err(&with("coulomb_n = 0.2", "coulomb_n = 0.2\nfriction = 0.3"));
    assert!(m.contains("unknown field `friction`"), "{m}");
    assert!(m.contains("coulomb_n"), "lists the allowed keys: {m}");
}

#[test]
fn wrong_type() {
    let m = err(&with("step_s = 0.001", "step_s = \"fast\""));
    assert!(m.contains("step_s") && m.contains("line 19"), "{m}");
}

#[test]
fn negative_step() {
    let m = err(&with("step_s = 0.001", "step_s = -0.001"));
    assert!(
        m.contains("bad.toml:19: `timing.step_s` = -0.001: the physics step must be > 0"),
        "{m}"
    );
}

#[test]
fn period_not_a_multiple_of_the_step() {
    let m = err(&with(
        "control_period_s = 0.001",
        "control_period_s = 0.0025",
    ));
    assert!(
        m.contains("`timing.control_period_s` = 0.0025: must be an integer multiple"),
        "{m}"
    );
}

#[test]
fn missing_urdf() {
    let m = err(&with(&urdf(), "no/such.urdf"));
    assert!(
        m.contains("plant.urdf") && m.contains("no/such.urdf") && m.contains("cannot read"),
        "{m}"
    );
}

#[test]
fn malformed_urdf_is_reported_through_the_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.urdf");
    std::fs::write(
        &bad,
        std::fs::read_to_string(urdf())
            .unwrap()
            .replace("<mass value=\"1.0\"/>", "<mass value=\"0\"/>"),
    )
    .unwrap();
    let m = err(&with(
        &urdf(),
        &bad.display().to_string().replace('\\', "/"),
    ));
    assert!(
        m.contains("plant.urdf") && m.contains("<mass>: value = 0 kg"),
        "{m}"
    );
}

#[test]
fn unknown_controller_name() {
    let m = err(&with(
        "kind = \"pid-predictive\"",
        "kind = \"pid-predictor\"",
    ));
    assert!(m.contains("unknown variant `pid-predictor`"), "{m}");
    assert!(m.contains("ngpc-integral"), "lists what is allowed: {m}");
}

#[test]
fn control_order_too_large() {
    let m = err(&with("order = 3", "order = 40"));
    assert!(
        m.contains(
            "`controller[0].order` = 40: the control order r must be an integer from 0 to 16"
        ),
        "{m}"
    );
}

#[test]
fn non_finite_number() {
    let m = err(&with("horizon_s = 1.0", "horizon_s = inf"));
    assert!(
        m.contains("`controller[0].horizon_s` = inf: must be a finite number"),
        "{m}"
    );
    let m = err(&with("amplitude_m = 0.01", "amplitude_m = nan"));
    assert!(
        m.contains("`reference.amplitude_m` = NaN: must be a finite number"),
        "{m}"
    );
}

#[test]
fn p0_of_the_wrong_sign() {
    let m = err(&with("p0 = 20.0", "p0 = -20.0"));
    assert!(
        m.contains("`controller[0].p0` = -20: p0 must be non-zero with the sign of G2"),
        "{m}"
    );
}

#[test]
fn duration_not_positive() {
    for d in ["0.0", "-5.0"] {
        let m = err(&with("duration_s = 1.0", &format!("duration_s = {d}")));
        assert!(
            m.contains("`timing.duration_s`") && m.contains("must be > 0"),
            "{m}"
        );
    }
}

#[test]
fn pi_predictive_on_the_slider() {
    let m = err(&with(
        "kind = \"pid-predictive\"",
        "kind = \"pi-predictive\"",
    ));
    assert!(m.contains("relative degree 1"), "{m}");
}

#[test]
fn two_controllers_with_one_label() {
    let text = with(
        "[reference]",
        "[[controller]]\nkind = \"pid-predictive\"\n\n[reference]",
    );
    // The second table's kind is the label they share.
    let line = text
        .lines()
        .enumerate()
        .filter(|(_, l)| *l == "kind = \"pid-predictive\"")
        .map(|(i, _)| i + 1)
        .nth(1)
        .unwrap();
    let m = err(&text);
    assert!(
        m.contains(&format!(
            "bad.toml:{line}: `controller[1].label` = \"pid-predictive\": each controller needs a distinct label"
        )),
        "{m}"
    );
}

#[test]
fn no_controller() {
    let g = good();
    let start = g.find("[[controller]]").unwrap();
    let end = g.find("[reference]").unwrap();
    let text = format!("{}{}", &g[..start], &g[end..]);
    assert!(
        !text.contains("controller"),
        "the input names no controller"
    );
    let m = err(&text);
    assert!(m.contains("missing field `controller`"), "{m}");
    // An empty array of them says how many to give.
    let m = err(&text.replacen("seed = 1", "seed = 1\ncontroller = []", 1));
    assert!(
        m.contains("`controller` = 0 entries: give 1 to") && m.contains("[[controller]] tables"),
        "{m}"
    );
}

#[test]
fn pid_gains_on_another_kind_or_partly_given() {
    let m = err(&with(
        "p0 = 20.0",
        "p0 = 20.0\nkp = 1.0\nki = 1.0\nkd = 1.0",
    ));
    assert!(m.contains("kp, ki, kd are for kind = \"pid\""), "{m}");
    let m = err(&with(
        "kind = \"pid-predictive\"",
        "kind = \"pid\"\nkp = 3.0",
    ));
    assert!(m.contains("give all three"), "{m}");
}

#[test]
fn noise_with_the_continuous_loop() {
    let text = format!(
        "{}model_loop = \"continuous\"\n\n[noise]\nposition_std_m = 1e-5\n",
        good()
    );
    let m = err(&text);
    let line = line_of(&text, "[noise]");
    assert!(
        m.contains(&format!("bad.toml:{line}: `noise` = given"))
            && m.contains("needs timing.model_loop = \"sampled\""),
        "{m}"
    );
}

#[test]
fn initial_position_outside_the_joint_limits() {
    let m = err(&with(
        "coulomb_n = 0.2",
        "coulomb_n = 0.2\ninitial_position_m = 0.7",
    ));
    assert!(
        m.contains("`plant.initial_position_m` = 0.7: must lie within the URDF joint limits"),
        "{m}"
    );
}

#[test]
fn not_toml() {
    let m = err("this is = = not toml");
    assert!(m.contains("line 1"), "{m}");
}

fn lag_model() -> &'static str {
    "[model]\nkind = \"duffing-lag\"\nmass_kg = 1.0\ndamping_ns_m = 5.0\nf1_n_m = 100.0\nf3_n_m3 = 500000.0\nkt_n_per_u = 1.0\ntau_s = 0.02\n"
}

fn with_model(model: &str) -> String {
    with("[[controller]]", &format!("{model}\n[[controller]]"))
}

#[test]
fn the_new_model_scenarios_load_with_their_kinds() {
    for (f, kind, keys) in [("duffing-lag", "duffing-lag", 6), ("damper", "damper", 4)] {
        let s = Scenario::load(&scenario_path(f)).unwrap();
        assert_eq!((s.nominal.kind(), s.true_model.kind()), (kind, kind));
        assert_eq!(s.nominal.values().len(), keys);
    }
    // No `kind` is the paper's Duffing slider, as before.
    assert_eq!(parse(&good()).unwrap().nominal.kind(), "duffing");
}

#[test]
fn an_unknown_model_kind_lists_the_registered_ones() {
    let m = err(&with_model(
        "[model]\nkind = \"duffing-lagg\"\nmass_kg = 1.0",
    ));
    assert!(m.contains("unknown variant `duffing-lagg`"), "{m}");
    assert!(m.contains("`duffing`, `duffing-lag`, `damper`"), "{m}");
    assert!(m.contains("line 9"), "{m}");
}

#[test]
fn a_parameter_of_another_kind_names_the_kind_and_its_keys() {
    let m = err(&with_model(
        "[model]\nkind = \"damper\"\nmass_kg = 1.0\ndamping_ns_m = 5.0\ndamping3_ns3_m3 = 1.0\nkt_n_per_u = 1.0\nf1_n_m = 100.0",
    ));
    assert!(m.contains("unknown field `f1_n_m` in [model]"), "{m}");
    assert!(m.contains("kind \"damper\""), "{m}");
    assert!(
        m.contains("`damping3_ns3_m3`"),
        "lists what is allowed: {m}"
    );
    assert!(m.contains("line 14"), "{m}");
    // A missing parameter names it and the kind's full list.
    let m = err(&with_model(
        "[model]\nkind = \"duffing-lag\"\nmass_kg = 1.0",
    ));
    assert!(m.contains("`model.damping_ns_m` = missing"), "{m}");
    assert!(m.contains("`tau_s`"), "{m}");
    // A plant override follows the same names.
    let m = err(&with_model(
        &lag_model().replace("tau_s = 0.02", "tau_s = -0.02"),
    ));
    assert!(m.contains("`model.tau_s` = -0.02: finite and > 0 s"), "{m}");
    let m = err(&with_model(lag_model()).replacen(
        "coulomb_n = 0.2",
        "coulomb_n = 0.2\ndamping3_ns3_m3 = 1.0",
        1,
    ));
    assert!(
        m.contains("unknown field `damping3_ns3_m3` in [plant]"),
        "{m}"
    );
    assert!(m.contains("`tau_s`"), "{m}");
}

#[test]
fn a_controller_that_does_not_fit_the_model_says_which_does() {
    // pid-predictive is eq. (41), for relative degree 2; the actuator-lag slider has 3.
    let m = err(&with_model(lag_model()));
    assert!(
        m.contains("`controller[0].kind` = \"pid-predictive\""),
        "{m}"
    );
    assert!(
        m.contains("needs a model of relative degree 2; this model has relative degree 3"),
        "{m}"
    );
    assert!(m.contains("ngpc-integral"), "{m}");
    // A key of another controller kind is named as such.
    let m = err(&with("p0 = 20.0", "p0 = 20.0\ndisturbance_n = 0.1"));
    assert!(
        m.contains("unknown field `disturbance_n` in [controller[0]]"),
        "{m}"
    );
    assert!(m.contains("kind \"pid-predictive\""), "{m}");
}

#[test]
fn a_damper_with_a_spring_in_its_urdf_or_a_position_reference_is_refused() {
    let damper = "[model]\nkind = \"damper\"\nmass_kg = 1.0\ndamping_ns_m = 5.0\ndamping3_ns3_m3 = 1.0\nkt_n_per_u = 1.0\n";
    let m = err(&with_model(damper).replace("pid-predictive", "pi-predictive"));
    assert!(
        m.contains("<cubic_spring>") && m.contains("\"damper\" has none"),
        "{m}"
    );
    let free = urdf().replace("slider.urdf", "slider-free.urdf");
    let m = err(&with_model(damper)
        .replace("pid-predictive", "pi-predictive")
        .replace(&urdf(), &free));
    assert!(
        m.contains("`reference.amplitude_m` = 0.01") && m.contains("write amplitude_m_s"),
        "{m}"
    );
}

#[test]
fn a_reference_key_of_another_kind_is_refused() {
    let m = err(&with(
        "amplitude_m = 0.01",
        "amplitude_m = 0.01\nfrequency_hz = 2.0",
    ));
    assert!(
        m.contains("unknown field `frequency_hz` in [reference]"),
        "{m}"
    );
    assert!(
        m.contains("\"step\" reference") && m.contains("`time_s`"),
        "{m}"
    );
}

/// The fixture with `extra` appended (new tables go at the end of the file).
fn plus(extra: &str) -> String {
    format!("{}\n{extra}", good())
}

/// The fixture plus `extra` is refused naming `key`, the line of `needle` and `allowed`.
fn value_error(extra: &str, needle: &str, key: &str, allowed: &str) {
    let text = plus(extra);
    let m = err(&text);
    let line = line_of(&text, needle);
    assert!(
        m.contains(key) && m.contains(allowed) && m.contains(&format!(":{line}")),
        "{extra}: {m}"
    );
}

/// The line of `needle` in `text`, 1-based.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn bad_loads_name_the_entry_the_key_the_line_and_what_is_allowed() {
    for (extra, needle, key, allowed) in [
        (
            "[[load]]\nkind = \"step\"\ntime_s = 2.0\nforce_n = 0.5\n",
            "time_s = 2.0",
            "load[0].time_s",
            "0 to the duration",
        ),
        (
            "[[load]]\nkind = \"ramp\"\nstart_s = 0.5\nend_s = 0.2\nforce_n = 1\n",
            "end_s = 0.2",
            "load[0].end_s",
            "after its start",
        ),
        (
            "[[load]]\nkind = \"step\"\ntime_s = 0.5\nforce_n = 2e9\n",
            "force_n = 2e9",
            "load[0].force_n",
            "|F| <=",
        ),
        (
            "[[load]]\nkind = \"table\"\ntime_s = [0.1, 0.1]\nforce_n = [1, 2]\n",
            "time_s = [0.1, 0.1]",
            "load[0].time_s",
            "increase",
        ),
        (
            "[[load]]\nkind = \"table\"\ntime_s = [0.1, 0.2]\nforce_n = [1]\n",
            "force_n = [1]",
            "load[0].force_n",
            "one force per time",
        ),
        (
            "[[load]]\nkind = \"sine\"\namplitude_n = 1\nfrequency_hz = 0\n",
            "frequency_hz = 0",
            "load[0].frequency_hz",
            "> 0",
        ),
    ] {
        value_error(extra, needle, key, allowed);
    }
    // A key of another kind, and a missing one.
    let m = err(&plus(
        "[[load]]\nkind = \"step\"\ntime_s = 0.5\nforce_n = 1\nend_s = 2\n",
    ));
    assert!(
        m.contains("unknown field `end_s`") && m.contains("\"step\" load"),
        "{m}"
    );
    let m = err(&plus("[[load]]\nkind = \"step\"\nforce_n = 1\n"));
    assert!(
        m.contains("load[0].time_s") && m.contains("needs `time_s`"),
        "{m}"
    );
    let m = err(&plus("[[load]]\nkind = \"pulse\"\n"));
    assert!(m.contains("`step`") && m.contains("`table`"), "{m}");
}

#[test]
fn bad_sensors_name_the_key_the_line_and_what_is_allowed() {
    for (extra, needle, key, allowed) in [
        (
            "[sensor]\ncounts_per_m = 0\n",
            "counts_per_m = 0",
            "sensor.counts_per_m",
            "more than 1/travel = 1",
        ),
        (
            "[sensor]\nvelocity = \"filtered-difference\"\nvelocity_cutoff_hz = 900\n",
            "velocity_cutoff_hz = 900",
            "sensor.velocity_cutoff_hz",
            "half the control rate (500 Hz)",
        ),
        (
            "[sensor]\nvelocity_cutoff_hz = 50\n",
            "velocity_cutoff_hz = 50",
            "sensor.velocity_cutoff_hz",
            "filtered-difference",
        ),
        (
            "[sensor]\ndelay_ticks = -1\n",
            "delay_ticks = -1",
            "sensor.delay_ticks",
            "0 to 10000",
        ),
        (
            "[sensor]\nvelocity = \"backward-difference\"\nvelocity_bias_m_s = 0.1\n",
            "velocity_bias_m_s = 0.1",
            "sensor.velocity_bias_m_s",
            "measured velocity",
        ),
    ] {
        value_error(extra, needle, key, allowed);
    }
    let m = err(&plus("[sensor]\nvelocity = \"estimated\"\n"));
    assert!(m.contains("`backward-difference`"), "{m}");
    let m = err(&plus("[sensor]\nposition_std_m = 1e-6\n"));
    assert!(
        m.contains("unknown field `position_std_m`") && m.contains("[noise]"),
        "{m}"
    );
    let m = err(&plus(
        "[noise]\nvelocity_std_m_s = 0.01\n[sensor]\nvelocity = \"backward-difference\"\n",
    ));
    assert!(
        m.contains("noise.velocity_std_m_s") && m.contains("measured velocity"),
        "{m}"
    );
}

#[test]
fn the_effort_limit_may_only_be_lowered_and_anti_windup_is_for_integral_forms() {
    let text = with("coulomb_n = 0.2", "coulomb_n = 0.2\neffort_limit_n = 80");
    let m = err(&text);
    assert!(
        m.contains("plant.effort_limit_n")
            && m.contains("at most the URDF's <limit effort> (50 N)")
            && m.contains(&format!(":{}", line_of(&text, "effort_limit_n"))),
        "{m}"
    );
    let sc = parse(&with(
        "coulomb_n = 0.2",
        "coulomb_n = 0.2\neffort_limit_n = 3",
    ))
    .unwrap();
    assert_eq!(sc.slider.effort_limit_n, 3.0);

    let text = with("p0 = 20.0", "p0 = 20.0\nanti_windup = \"clamp\"");
    let m = err(&text);
    assert!(
        m.contains("`conditional`") && m.contains("`back-calculation`"),
        "{m}"
    );
    let text = with("p0 = 20.0", "p0 = 20.0\ntracking_time_s = 0.1");
    let m = err(&text);
    assert!(
        m.contains("controller[0].tracking_time_s") && m.contains("back-calculation"),
        "{m}"
    );
    let text = with(
        "p0 = 20.0",
        "p0 = 20.0\nanti_windup = \"back-calculation\"\ntracking_time_s = 0.0001",
    );
    let m = err(&text);
    assert!(m.contains("at least the control period (0.001 s)"), "{m}");
    let text = with(
        "kind = \"pid-predictive\"",
        "kind = \"ngpc-observer\"\nanti_windup = \"conditional\"",
    )
    .replace("order = 3\n", "");
    let m = err(&text);
    assert!(
        m.contains("anti-windup is for the integral forms") && m.contains("needs none"),
        "{m}"
    );
}

/// A copy of shipped scenario `name` with `edits`, run by the binary (the model plant, no
/// recording, `run_s` of its duration): (exit code, stderr, the copy's text).
fn run_edited(
    dir: &std::path::Path,
    name: &str,
    edits: &[(&str, &str)],
    run_s: &str,
) -> (i32, String, String) {
    let sc = scenario_copy(dir, name, edits);
    let args = [
        "run",
        &sc,
        "--no-save",
        "--plant",
        "model",
        "--duration",
        run_s,
    ];
    let (code, _, err) = ngpc_in(dir, &args);
    (code, err, std::fs::read_to_string(&sc).unwrap())
}

/// A refused edit: the shipped scenario, the edits, the key refused, a needle of its line, and
/// what the message says is allowed.
type Refusal<'a> = (&'a str, Vec<(&'a str, &'a str)>, &'a str, &'a str, &'a str);

// 13 refused, 7 accepted at the edge: a reference sine at the control Nyquist frequency (1 kHz
// and 100 Hz control; just below it runs), a load sine at the physics Nyquist frequency (just
// below runs), a step or a smooth step starting at the end of the run (just before runs), a
// step, an initial level and a sine peak beyond the joint's travel (the travel's end runs), a
// velocity reference beyond the joint's velocity limit, an encoder count longer than the
// travel (just shorter runs), a delay as long as the run (one tick shorter runs), and an
// actuator lag too short for RK4 at the physics step, given or inherited (just long enough
// runs).
#[test]
fn values_the_sampling_or_the_physics_cannot_carry_are_refused_with_key_line_and_range() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The default's reference, and control-period's.
    let step = "kind = \"step\"\namplitude_m = 0.01\ntime_s = 0.0";
    let step_cp = "kind = \"step\"\namplitude_m = 0.01";
    let sine = |a: &str, f: &str| format!("kind = \"sine\"\n{a}\nfrequency_hz = {f}");
    let load = |f: &str| {
        format!("[[load]]\nkind = \"sine\"\namplitude_n = 0.1\nfrequency_hz = {f}\n\n[timing]")
    };
    let sensor = |k: &str| format!("[sensor]\n{k}\n\n[timing]");
    let small = "amplitude_m = 0.01";
    let (s500, s499, s50) = (sine(small, "500"), sine(small, "499"), sine(small, "50"));
    let peak = sine("amplitude_m = 0.1\ninitial_m = 0.45", "5");
    let (l500, l499) = (load("500"), load("499.9"));
    let (c05, c15) = (sensor("counts_per_m = 0.5"), sensor("counts_per_m = 1.5"));
    let (d10k, d9999) = (sensor("delay_ticks = 10000"), sensor("delay_ticks = 9999"));
    let initial = "kind = \"step\"\namplitude_m = -0.9\ninitial_m = 0.6\ntime_s = 1.0";
    let smooth = "kind = \"smooth-step\"\nduration_s = 0.5\namplitude_m = 0.01\ntime_s = 12";
    let models = root()
        .join("models")
        .display()
        .to_string()
        .replace('\\', "/");
    let free = format!("{models}/slider-free.urdf");
    let slow_path = d.join("slow.urdf").display().to_string().replace('\\', "/");
    let slow = std::fs::read_to_string(root().join("models/slider-free.urdf"))
        .unwrap()
        .replace("velocity=\"2\"", "velocity=\"0.05\"");
    std::fs::write(&slow_path, slow).unwrap();
    let lag = "tau_s = 0.02              #";
    #[rustfmt::skip]
    let refused: &[Refusal<'_>] = &[
        ("default", vec![(step, &s500)], "reference.frequency_hz", "frequency_hz", "below half the control rate (500 Hz)"),
        ("control-period", vec![(step_cp, &s50)], "reference.frequency_hz", "frequency_hz", "below half the control rate (50 Hz)"),
        ("default", vec![("[timing]", &l500)], "load[0].frequency_hz", "frequency_hz", "below half the physics rate (500 Hz)"),
        ("default", vec![("time_s = 0.0", "time_s = 10.0")], "reference.time_s", "time_s = 10.0", "before the end of the run (timing.duration_s = 10 s)"),
        ("default", vec![(step, smooth)], "reference.time_s", "time_s = 12", "before the end of the run"),
        ("default", vec![(small, "amplitude_m = 0.6")], "reference.amplitude_m", "amplitude_m", "reaches 0.6 m, outside the joint's travel [-0.5, 0.5] m"),
        ("default", vec![(step, initial)], "reference.initial_m", "initial_m", "the initial level must lie within the joint's travel"),
        ("default", vec![(step, &peak)], "reference.amplitude_m", "amplitude_m", "reaches 0.55 m, outside"),
        ("damper", vec![(&free, &slow_path)], "reference.amplitude_m_s", "amplitude_m_s", "velocity limit ±0.05 m/s"),
        ("default", vec![("[timing]", &c05)], "sensor.counts_per_m", "counts_per_m", "one count shorter than the joint's travel, 1 m"),
        ("default", vec![("[timing]", &d10k)], "sensor.delay_ticks", "delay_ticks", "shorter than the run (10000 ticks of 0.001 s): here at most 9999"),
        ("duffing-lag", vec![(lag, "tau_s = 0.0003 #")], "plant.tau_s", "tau_s = 0.0003", "at least timing.step_s / 2.785 = 3.591e-4 s"),
        ("duffing-lag", vec![(lag, "#"), ("tau_s = 0.02", "tau_s = 0.0003")], "plant.tau_s", "[plant]", "(the nominal model's, which [plant] does not override)"),
    ];
    for (name, edits, key, needle, allowed) in refused {
        let (code, err, text) = run_edited(d, name, edits, "0.01");
        assert_eq!(code, 2, "{key}: {err}");
        let line = line_of(&text, needle);
        assert!(
            err.contains(&format!(":{line}: `{key}`")) && err.contains(allowed),
            "{key} at line {line}, {allowed}: {err}"
        );
    }
    let accepted: &[(&str, Vec<(&str, &str)>)] = &[
        ("default", vec![(step, &s499)]),
        ("default", vec![("[timing]", &l499)]),
        ("default", vec![("time_s = 0.0", "time_s = 9.999")]),
        ("default", vec![(small, "amplitude_m = 0.5")]),
        ("default", vec![("[timing]", &c15)]),
        ("default", vec![("[timing]", &d9999)]),
        ("duffing-lag", vec![(lag, "tau_s = 0.00036 #")]),
    ];
    for (name, edits) in accepted {
        let (code, err, _) = run_edited(d, name, edits, "0.01");
        assert_eq!(code, 0, "{name} {edits:?}: {err}");
    }
    // The shipped scenarios stand as they are.
    for name in [
        "default",
        "damper",
        "duffing-lag",
        "encoder-quantisation",
        "control-period",
    ] {
        let (code, err, _) = run_edited(d, name, &[], "0.01");
        assert_eq!(code, 0, "{name}: {err}");
    }
}

#[test]
fn plant_may_be_left_out_of_a_formula_model_but_not_of_a_slider() {
    let dir = tempfile::tempdir().unwrap();
    let tank = crate::common::scenario_text(
        "tank-level",
        &[(
            "[plant]                  # the true tank is the nominal one\n",
            "",
        )],
    );
    let path = dir.path().join("tank.toml");
    std::fs::write(&path, &tank).unwrap();
    let sc = ngpc_testbed::scenario::Scenario::load(&path).unwrap();
    assert_eq!(sc.plants(), vec![ngpc_testbed::plant::PlantKind::Model]);
    let slider = crate::common::scenario_text("default", &[("[plant]\n", "[other]\n")]);
    let slider = slider.replace("[other]\n", "");
    let slider: String = slider
        .lines()
        .filter(|l| !l.starts_with("urdf") && !l.starts_with("coulomb_n"))
        .map(|l| format!("{l}\n"))
        .collect();
    let path = dir.path().join("slider.toml");
    std::fs::write(&path, slider).unwrap();
    let e = ngpc_testbed::scenario::Scenario::load(&path)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("slider.toml:1") && e.contains("plant.urdf") && e.contains("URDF"),
        "{e}"
    );
}
