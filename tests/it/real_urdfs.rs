//! URDFs written the way real ones are — ros2_control and Gazebo markup, a `world` link, xacro
//! leftovers, cylinders, a fixed payload, a cart-pole's pole, two gripper fingers, a vertical
//! stage with joint friction, no `<limit>`, a carriage inside or above its rail, a mesh — each
//! either runs with physically sensible contact and friction (normal force, friction level,
//! lumped mass from the acceleration under a known push) or is refused with one message naming
//! element and line.

use std::path::Path;

use ngpc_testbed::plant::engine::GRAVITY_M_S2;
use ngpc_testbed::plant::urdf::Support;
use ngpc_testbed::plant::{Plant, PlantKind};
use ngpc_testbed::run::{RunOptions, run};
use ngpc_testbed::scenario::Scenario;

use crate::common::push;

/// A cart on a rail in the style of a ros2_control demo: `world` → fixed → `base` (the rail),
/// `base` → prismatic → `cart`; Gazebo, ros2_control and transmission markup; `extra` goes
/// inside `<robot>`, `cart_collision` is the cart's collision geometry.
fn cart(cart_collision: &str, extra: &str, joint_extra: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<robot name="cart" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="cart_mass" value="1.0"/>
  <link name="world"/>
  <joint name="world_to_base" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="base">
    <visual><geometry><box size="2 0.2 0.1"/></geometry><material name="grey"><color rgba="0.5 0.5 0.5 1"/></material></visual>
    <collision>
      <origin xyz="0 0 -0.05"/>
      <geometry><box size="2 0.2 0.1"/></geometry>
    </collision>
    <inertial><mass value="10"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
  </link>
  <link name="cart">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <collision>{cart_collision}</collision>
  </link>
  <joint name="slider_to_cart" type="prismatic">
    <parent link="base"/>
    <child link="cart"/>
    <origin xyz="0 0 0.025"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="50" velocity="3"/>
    {joint_extra}
  </joint>
  {extra}
  <gazebo reference="cart"><material>Gazebo/Orange</material><mu1>0.2</mu1></gazebo>
  <ros2_control name="GazeboSystem" type="system">
    <hardware><plugin>gazebo_ros2_control/GazeboSystem</plugin></hardware>
    <joint name="slider_to_cart"><command_interface name="effort"/><state_interface name="position"/></joint>
  </ros2_control>
  <transmission name="cart_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="slider_to_cart"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
  </transmission>
</robot>
"#
    )
}

const BOX: &str = r#"<geometry><box size="0.1 0.1 0.05"/></geometry>"#;
/// A wheel-like cylinder lying across the rail (its axis along y), resting on it.
const CYLINDER: &str = r#"<origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.025" length="0.1"/></geometry>"#;

/// A scenario on `urdf` (written beside it) with a plant section's extra keys.
fn scenario(dir: &Path, urdf: &str, plant: &str) -> Result<Scenario, String> {
    std::fs::write(dir.join("robot.urdf"), urdf).unwrap();
    let text = format!(
        "[plant]\nurdf = \"robot.urdf\"\ncoulomb_n = 0.2\n{plant}\n\n[[controller]]\nkind = \"ngpc\"\n\n[reference]\nkind = \"step\"\namplitude_m = 0.01\n\n[timing]\nstep_s = 0.001\ncontrol_period_s = 0.001\nduration_s = 1.0\n"
    );
    let path = dir.join("s.toml");
    std::fs::write(&path, text).unwrap();
    Scenario::load(&path).map_err(|e| e.to_string())
}

#[test]
fn a_ros2_control_cart_with_gazebo_markup_and_a_world_link_runs_with_its_contact() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(dir.path(), &cart(BOX, "", ""), "").unwrap();
    let w = sc.warnings.join("\n");
    for skipped in [
        "<gazebo>",
        "<ros2_control>",
        "<transmission>",
        "<xacro:property>",
    ] {
        // Each warning names the file and the line (issue 23): `robot.urdf:LINE: <gazebo> …`.
        let line = w
            .lines()
            .find(|l| l.contains(&format!("{skipped} ")) && l.contains("skipped"))
            .unwrap_or_else(|| panic!("{skipped}: {w}"));
        let (_, at) = line.split_once("robot.urdf:").expect("names the file");
        assert!(at.starts_with(|c: char| c.is_ascii_digit()), "{line}");
    }
    assert_eq!(sc.slider.base_links, ["world", "base"]);
    assert_eq!(sc.slider.support, Support::Contact);
    // The rail sits 0.1 m up on the world link; the cart rests on it.
    let (a, normal, friction) = push(&sc, 1.0, 400);
    assert!(
        (normal - GRAVITY_M_S2).abs() < 0.005 * GRAVITY_M_S2,
        "normal {normal}"
    );
    assert!((friction + 0.2).abs() < 0.002, "friction {friction}");
    assert!((a - 0.8).abs() < 0.01, "a = (F − b0)/m = 0.8: {a}");
    // The summary lists the warnings.
    let r = run(
        &sc,
        PlantKind::Engine,
        &sc.controllers[0],
        RunOptions::new(0.1),
    )
    .unwrap();
    assert!(
        r.summary(&sc)
            .warnings
            .iter()
            .any(|w| w.contains("<gazebo>"))
    );
}

#[test]
fn a_cylinder_cart_with_a_fixed_payload_is_lumped_and_weighs_both() {
    let dir = tempfile::tempdir().unwrap();
    let payload = r#"<link name="payload"><inertial><origin xyz="0 0 0.05"/><mass value="0.5"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial></link>
  <joint name="cart_to_payload" type="fixed"><parent link="cart"/><child link="payload"/><origin xyz="0 0 0.03"/></joint>"#;
    let sc = scenario(dir.path(), &cart(CYLINDER, payload, ""), "").unwrap();
    assert_eq!(sc.slider.carriage_links, ["cart", "payload"]);
    assert!((sc.slider.mass_kg - 1.5).abs() < 1e-12);
    // The centre of mass is the mass-weighted mean: 0.5·0.08/1.5 above the cart's origin.
    assert!(
        (sc.slider.com_m[2] - 0.5 * 0.08 / 1.5).abs() < 1e-12,
        "{:?}",
        sc.slider.com_m
    );
    assert!(matches!(
        sc.slider.carriage_shapes[0].geometry,
        ngpc_testbed::plant::urdf::Geometry::Cylinder { .. }
    ));
    assert!(
        sc.describe_plant()
            .join("\n")
            .contains("lumped: cart, payload")
    );
    let (a, normal, friction) = push(&sc, 1.5, 400);
    assert!(
        (normal - 1.5 * GRAVITY_M_S2).abs() < 0.01 * 1.5 * GRAVITY_M_S2,
        "normal {normal}"
    );
    assert!((friction + 0.2).abs() < 0.004, "friction {friction}");
    let mass = (1.5 - 0.2) / a;
    assert!(
        (mass - 1.5).abs() < 0.02,
        "lumped mass from the push: {mass} kg"
    );
}

const POLE: &str = r#"<link name="pole"><inertial><origin xyz="0 0 0.25"/><mass value="0.2"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.0001"/></inertial>
    <collision><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.01" length="0.5"/></geometry></collision></link>
  <joint name="cart_to_pole" type="continuous"><parent link="cart"/><child link="pole"/><origin xyz="0 0 0.025"/><axis xyz="0 1 0"/></joint>"#;

#[test]
fn a_cart_pole_s_pole_is_refused_unless_locked() {
    let dir = tempfile::tempdir().unwrap();
    let e = scenario(dir.path(), &cart(BOX, POLE, ""), "").unwrap_err();
    assert!(
        e.contains("`cart_to_pole` (Continuous, child `pole`)")
            && e.contains("[plant] lock = [\"cart_to_pole\"]"),
        "{e}"
    );
    let sc = scenario(
        dir.path(),
        &cart(BOX, POLE, ""),
        "lock = [\"cart_to_pole\"]",
    )
    .unwrap();
    assert!((sc.slider.mass_kg - 1.2).abs() < 1e-12);
    assert!(sc.warnings.iter().any(|w| w.contains("locked at 0")));
    let (a, normal, _) = push(&sc, 1.2, 400);
    assert!(
        (normal - 1.2 * GRAVITY_M_S2).abs() < 0.012 * GRAVITY_M_S2,
        "normal {normal}"
    );
    assert!(((1.2 - 0.2) / a - 1.2).abs() < 0.02, "a = {a}");
}

/// A parallel gripper: two prismatic fingers on a palm, each carried by its joint.
const GRIPPER: &str = r#"<?xml version="1.0"?>
<robot name="gripper">
  <link name="palm"><collision><geometry><box size="0.1 0.04 0.02"/></geometry></collision></link>
  <link name="left_finger"><inertial><mass value="0.05"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
    <collision><origin xyz="0 0 0.03"/><geometry><box size="0.01 0.02 0.04"/></geometry></collision></link>
  <link name="right_finger"><inertial><mass value="0.05"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
    <collision><origin xyz="0 0 0.03"/><geometry><box size="0.01 0.02 0.04"/></geometry></collision></link>
  <joint name="left_finger_joint" type="prismatic"><parent link="palm"/><child link="left_finger"/><origin xyz="-0.03 0 0.01"/><axis xyz="1 0 0"/><limit lower="0" upper="0.02" effort="10" velocity="0.1"/><dynamics damping="0.5" friction="0.05"/></joint>
  <joint name="right_finger_joint" type="prismatic"><parent link="palm"/><child link="right_finger"/><origin xyz="0.03 0 0.01"/><axis xyz="-1 0 0"/><limit lower="0" upper="0.02" effort="10" velocity="0.1"/><mimic joint="left_finger_joint"/></joint>
</robot>
"#;

#[test]
fn two_gripper_fingers_need_the_joint_named_and_the_finger_is_carried_by_it() {
    let dir = tempfile::tempdir().unwrap();
    let e = scenario(dir.path(), GRIPPER, "").unwrap_err();
    assert!(
        e.contains("2 prismatic joints (left_finger_joint, right_finger_joint)")
            && e.contains("[plant] joint = \"left_finger_joint\""),
        "{e}"
    );
    // Named, it is a horizontal slide with collisions: resting on the palm is asked for and
    // refused (the finger floats above it), with the way out named.
    std::fs::write(dir.path().join("robot.urdf"), GRIPPER).unwrap();
    let text = "[plant]\nurdf = \"robot.urdf\"\njoint = \"left_finger_joint\"\n\n[model]\nmass_kg = 0.05\ndamping_ns_m = 0.5\nf1_n_m = 0.0\nf3_n_m3 = 0.0\nkt_n_per_u = 1.0\n\n[[controller]]\nkind = \"ngpc\"\n\n[reference]\nkind = \"step\"\namplitude_m = 0.01\n\n[timing]\nstep_s = 0.001\ncontrol_period_s = 0.001\nduration_s = 1.0\n";
    std::fs::write(dir.path().join("g.toml"), text).unwrap();
    let sc = Scenario::load(&dir.path().join("g.toml")).unwrap();
    let e = sc.try_engine_plant().unwrap_err();
    assert!(
        e.contains("above the rail") && e.contains("support = \"joint\""),
        "{e}"
    );
    // With support = "joint": the joint carries it, its friction is <dynamics friction>, the
    // other finger is ignored with a warning.
    std::fs::write(
        dir.path().join("g.toml"),
        text.replace(
            "joint = \"left_finger_joint\"",
            "joint = \"left_finger_joint\"\nsupport = \"joint\"",
        ),
    )
    .unwrap();
    let sc = Scenario::load(&dir.path().join("g.toml")).unwrap();
    assert_eq!(sc.slider.support, Support::Joint);
    assert_eq!(
        (sc.coulomb_n, sc.friction_source.as_str()),
        (0.05, "<dynamics friction>")
    );
    // The other finger mimics it (multiplier 1): lumped as 1^2 * 0.05 kg.
    assert!(
        sc.warnings
            .iter()
            .any(|w| w.contains("right_finger_joint") && w.contains("mimics")),
        "{:?}",
        sc.warnings
    );
    assert!(
        (sc.slider.mass_kg - 0.1).abs() < 1e-15,
        "{}",
        sc.slider.mass_kg
    );
    let r = run(
        &sc,
        PlantKind::Engine,
        &sc.controllers[0],
        RunOptions::new(1.0),
    )
    .unwrap();
    assert!(r.trace.final_truth.normal_force_n.is_nan(), "no contact");
    assert!(r.metrics.final_output > 0.0 && r.metrics.final_output <= 0.02 + 1e-3);
}

/// A vertical linear stage: the joint carries the weight, with Coulomb joint friction.
fn vertical(friction: f64) -> String {
    format!(
        r#"<robot name="z_stage">
  <link name="frame"/>
  <link name="stage"><inertial><mass value="0.2"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <joint name="z" type="prismatic"><parent link="frame"/><child link="stage"/><axis xyz="0 0 1"/>
    <limit lower="-0.2" upper="0.2" effort="20" velocity="1"/><dynamics damping="0" friction="{friction}"/></joint>
</robot>"#
    )
}

#[test]
fn a_vertical_stage_has_gravity_along_its_axis_and_coulomb_joint_friction() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("robot.urdf"), vertical(0.3)).unwrap();
    let text = "[plant]\nurdf = \"robot.urdf\"\n\n[model]\nmass_kg = 0.2\ndamping_ns_m = 0.0\nf1_n_m = 0.0\nf3_n_m3 = 0.0\nkt_n_per_u = 1.0\n\n[[controller]]\nkind = \"ngpc\"\n\n[reference]\nkind = \"step\"\namplitude_m = 0.01\n\n[timing]\nstep_s = 0.001\ncontrol_period_s = 0.001\nduration_s = 1.0\n";
    std::fs::write(dir.path().join("v.toml"), text).unwrap();
    let sc = Scenario::load(&dir.path().join("v.toml")).unwrap();
    assert_eq!(sc.slider.support, Support::Joint);
    assert_eq!(sc.friction_source, "<dynamics friction>");
    let w = 0.2 * GRAVITY_M_S2;
    // Holding the weight plus a push below the friction level: stuck. Above it: a = (F − b0)/m.
    for (extra, stuck) in [(0.2, true), (-0.25, true), (0.8, false)] {
        let (a, normal, friction) = push(&sc, w + extra, 400);
        assert!(normal.is_nan());
        if stuck {
            assert!(a.abs() < 1e-3, "push {extra}: a = {a}");
            assert!(
                (friction + extra).abs() < 0.01,
                "push {extra}: friction {friction}"
            );
        } else {
            assert!(
                (a - (extra - 0.3) / 0.2).abs() < 0.02,
                "push {extra}: a = {a}"
            );
            assert!(
                (friction + 0.3).abs() < 0.006,
                "push {extra}: friction {friction}"
            );
        }
    }
}

#[test]
fn a_carriage_inside_or_above_its_rail_is_refused_with_what_was_found() {
    let dir = tempfile::tempdir().unwrap();
    let inside =
        cart(BOX, "", "").replace("<origin xyz=\"0 0 0.025\"/>", "<origin xyz=\"0 0 0.015\"/>");
    let sc = scenario(dir.path(), &inside, "").unwrap();
    let e = sc.try_engine_plant().unwrap_err();
    assert!(e.contains("starts 10.0 mm inside the rail `base`"), "{e}");
    let above =
        cart(BOX, "", "").replace("<origin xyz=\"0 0 0.025\"/>", "<origin xyz=\"0 0 0.525\"/>");
    let sc = scenario(dir.path(), &above, "").unwrap();
    let e = sc.try_engine_plant().unwrap_err();
    assert!(
        e.contains("0.5000 m above the rail `base`: it would fall"),
        "{e}"
    );
    // Through the command line it is bad input (exit 2), found before anything runs.
    let (code, _, err) = crate::common::ngpc_in(dir.path(), &["run", "s.toml", "--no-save"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("it would fall"), "{err}");
}

#[test]
fn urdf_conventions_that_are_not_urdf_s_are_named() {
    let dir = tempfile::tempdir().unwrap();
    // Bullet's free joint (lower above upper): no travel limit, with a warning naming the
    // convention (issue 29; `real_files_round3.rs` runs one).
    let bullet =
        cart(BOX, "", "").replace("lower=\"-0.8\" upper=\"0.8\"", "lower=\"1\" upper=\"-1\"");
    let sc = scenario(dir.path(), &bullet, "").unwrap();
    assert!(!sc.slider.has_limit && sc.slider.upper_m == f64::INFINITY);
    assert!(
        sc.warnings
            .iter()
            .any(|w| w.contains("Bullet's convention")),
        "{:?}",
        sc.warnings
    );
    let zero = cart(BOX, "", "").replace("effort=\"50\"", "effort=\"0\"");
    let e = scenario(dir.path(), &zero, "").unwrap_err();
    assert!(
        e.contains("effort = 0 N") && e.contains("\"unlimited\""),
        "{e}"
    );
    let mesh = cart(
        r#"<geometry><mesh filename="package://cart/meshes/cart.dae"/></geometry>"#,
        "",
        "",
    );
    // A cart whose only collision is a mesh has no contact surface: the joint carries it, the
    // mesh is left out with a warning (issue 29); asked to rest on the rail, it is refused.
    let sc = scenario(dir.path(), &mesh, "").unwrap();
    assert_eq!(sc.slider.support, Support::Joint);
    assert!(
        sc.warnings.iter().any(|w| w
            .contains("<mesh filename=\"package://cart/meshes/cart.dae\">")
            && w.contains("left out of the contact")),
        "{:?}",
        sc.warnings
    );
    let e = scenario(dir.path(), &mesh, "support = \"contact\"").unwrap_err();
    assert!(
        e.contains("<mesh filename=\"package://cart/meshes/cart.dae\">") && e.contains("<box>"),
        "{e}"
    );
    // A typo of URDF's own element is still an error with its line.
    let typo = cart(BOX, "<jiont name=\"x\" type=\"fixed\"/>", "");
    let e = scenario(dir.path(), &typo, "").unwrap_err();
    assert!(
        e.contains("unknown element <jiont>") && e.contains("robot.urdf:"),
        "{e}"
    );
}

#[test]
fn dynamics_friction_a_missing_limit_and_a_velocity_limit_mean_what_urdf_says() {
    let dir = tempfile::tempdir().unwrap();
    // <dynamics friction> is the contact's friction level where nothing overrides it.
    let urdf = cart(BOX, "", "<dynamics damping=\"0\" friction=\"0.3\"/>");
    std::fs::write(dir.path().join("robot.urdf"), &urdf).unwrap();
    let text = "[plant]\nurdf = \"robot.urdf\"\n\n[[controller]]\nkind = \"ngpc\"\n\n[reference]\nkind = \"step\"\namplitude_m = 0.01\n\n[timing]\nstep_s = 0.001\ncontrol_period_s = 0.001\nduration_s = 1.0\n";
    std::fs::write(dir.path().join("f.toml"), text).unwrap();
    let sc = Scenario::load(&dir.path().join("f.toml")).unwrap();
    assert_eq!(
        (sc.coulomb_n, sc.friction_source.as_str()),
        (0.3, "<dynamics friction>")
    );
    let (_, _, friction) = push(&sc, 1.0, 300);
    assert!((friction + 0.3).abs() < 0.003, "{friction}");
    // The URDF has no spring, the default nominal model has one: a warning says so.
    assert!(
        sc.warnings
            .iter()
            .any(|w| w.contains("spring") && w.contains("f1_n_m")),
        "{:?}",
        sc.warnings
    );
    // No <limit>: unlimited travel, with a warning; leaving the rail fails the run.
    let nolimit = cart(BOX, "", "").replace(
        "<limit lower=\"-0.8\" upper=\"0.8\" effort=\"50\" velocity=\"3\"/>",
        "",
    );
    let sc = scenario(dir.path(), &nolimit, "").unwrap();
    assert!(sc.warnings.iter().any(|w| w.contains("no <limit>")));
    let mut p = sc.try_engine_plant().unwrap();
    p.command(20.0);
    let mut left = false;
    for _ in 0..3000 {
        p.step();
        if let Some(f) = p.fault() {
            assert!(f.contains("off the rail"), "{f}");
            left = true;
            break;
        }
    }
    assert!(left, "the carriage was pushed off the 2 m rail");
    // A velocity limit of 0.05 m/s: the actuator stops pushing beyond it, on both plants.
    let slow = cart(BOX, "", "").replace("velocity=\"3\"", "velocity=\"0.05\"");
    let sc = scenario(dir.path(), &slow, "").unwrap();
    let mut e = sc.try_engine_plant().unwrap();
    let ngpc_testbed::model::ModelSpec::Duffing(m) = sc.true_model.clone() else {
        unreachable!()
    };
    let mut mp = ngpc_testbed::plant::ModelPlant::new(sc.model_plant_config(m));
    for p in [&mut e as &mut dyn Plant, &mut mp as &mut dyn Plant] {
        p.command(5.0);
        let mut vmax: f64 = 0.0;
        for _ in 0..500 {
            p.step();
            vmax = vmax.max(p.measure().velocity_m_s());
        }
        assert!(vmax > 0.045 && vmax < 0.056, "{:?}: max v {vmax}", p.kind());
    }
}
