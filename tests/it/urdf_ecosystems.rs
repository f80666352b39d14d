//! Robot descriptions written the way each ecosystem writes them — ROS/urdfdom, Gazebo,
//! PyBullet, Drake, Isaac — written here (not copies of public files). What URDF reads is read
//! (checked against the file as written and against the physics of a push); what other tools
//! read is warned, each warning naming file:line of the element as the file has it; typos that
//! would lose a value are refused, naming file:line. A seeded mutation test over these files
//! asserts that nothing panics and every refusal and warning names file:line.

use std::path::Path;

use ngpc_testbed::plant::Plant;
use ngpc_testbed::plant::engine::GRAVITY_M_S2;
use ngpc_testbed::plant::urdf::{SliderOptions, Support, parse_slider_with};
use ngpc_testbed::scenario::Scenario;

use crate::common::push;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// ROS/urdfdom: a linear axis as the URDF tutorial and ros2_control demos write it — a
/// `world` link, a material defined at robot level (and once, by habit, inside a collision),
/// calibration and a safety controller, transmission, Gazebo and ros2_control markup, an xacro
/// include left in, a collision attribute of a tool's, an element urdfdom does not know.
const ROS: &str = r#"<?xml version="1.0"?>
<robot name="linear_axis" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <material name="blue"><color rgba="0 0 0.8 1"/></material>
  <link name="world"/>
  <joint name="fixed_base" type="fixed">
    <parent link="world"/>
    <child link="rail"/>
  </joint>
  <link name="rail">
    <visual><origin xyz="0 0 -0.05"/><geometry><box size="2 0.2 0.1"/></geometry><material name="blue"/></visual>
    <collision>
      <origin xyz="0 0 -0.05"/>
      <geometry><box size="2 0.2 0.1"/></geometry>
      <material name="blue"/>
    </collision>
    <inertial><mass value="5"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
  </link>
  <link name="carriage">
    <visual><geometry><box size="0.1 0.1 0.05"/></geometry></visual>
    <collision name="carriage_collision" group="default">
      <geometry><box size="0.1 0.1 0.05"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <self_collision_checking><geometry><sphere radius="0.1"/></geometry></self_collision_checking>
  </link>
  <joint name="axis_x" type="prismatic">
    <parent link="rail"/>
    <child link="carriage"/>
    <origin xyz="0 0 0.025" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="40" velocity="1.5"/>
    <dynamics damping="2.0" friction="0.1"/>
    <calibration rising="0.0"/>
    <safety_controller soft_lower_limit="-0.45" soft_upper_limit="0.45" k_position="100" k_velocity="10"/>
  </joint>
  <transmission name="axis_x_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="axis_x"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="axis_x_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <gazebo reference="carriage"><mu1>0.2</mu1><mu2>0.2</mu2></gazebo>
  <ros2_control name="AxisSystem" type="system">
    <hardware><plugin>mock_components/GenericSystem</plugin></hardware>
    <joint name="axis_x"><command_interface name="effort"/><state_interface name="position"/></joint>
  </ros2_control>
  <xacro:include filename="$(find linear_axis)/urdf/axis.gazebo.xacro"/>
</robot>
"#;

/// Gazebo: a cart described for gazebo_ros2_control — robot-level plugins, `<gazebo
/// reference>` blocks for links and the joint, a `<sensor>` in one of them.
const GAZEBO: &str = r#"<?xml version="1.0"?>
<robot name="gz_cart">
  <link name="world"/>
  <joint name="world_joint" type="fixed"><parent link="world"/><child link="track"/><origin xyz="0 0 0.2"/></joint>
  <link name="track">
    <collision><origin xyz="0 0 -0.025"/><geometry><box size="3 0.3 0.05"/></geometry></collision>
    <inertial><mass value="20"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
  </link>
  <link name="cart">
    <collision><origin xyz="0 0 0.05"/><geometry><box size="0.3 0.2 0.1"/></geometry></collision>
    <visual><origin xyz="0 0 0.05"/><geometry><mesh filename="package://gz_cart/meshes/cart.dae"/></geometry></visual>
    <inertial><origin xyz="0 0 0.05"/><mass value="2.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
  </link>
  <joint name="cart_joint" type="prismatic">
    <parent link="track"/><child link="cart"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.2" upper="1.2" effort="100" velocity="2"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <gazebo>
    <plugin filename="libgazebo_ros2_control.so" name="gazebo_ros2_control"><parameters>cart.yaml</parameters></plugin>
  </gazebo>
  <gazebo reference="cart">
    <mu1>0.3</mu1><mu2>0.3</mu2><kp>1e6</kp><kd>1</kd><material>Gazebo/Orange</material>
    <sensor name="imu" type="imu"><update_rate>100</update_rate></sensor>
  </gazebo>
  <gazebo reference="cart_joint"><implicitSpringDamper>true</implicitSpringDamper></gazebo>
</robot>
"#;

/// PyBullet: as pybullet_data writes its robots — `<contact>` blocks in links, a `concave`
/// collision attribute, an `<inertial>` without `<inertia>` on the cart and one with only the
/// diagonal on the rail. `CART_MU` and `RAIL_MU` are replaced by the test.
const PYBULLET: &str = r#"<?xml version="1.0" ?>
<robot name="slider_cart">
  <link name="rail">
    <contact>
      RAIL_MU
      <rolling_friction value="0.0"/>
      <contact_cfm value="0.0"/>
      <contact_erp value="1.0"/>
    </contact>
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <mass value="0.0"/>
      <inertia ixx="0" iyy="0" izz="0"/>
    </inertial>
    <visual><origin xyz="0 0 -0.05"/><geometry><box size="2 0.2 0.1"/></geometry><material name="white"><color rgba="1 1 1 1"/></material></visual>
    <collision concave="yes"><origin xyz="0 0 -0.05"/><geometry><box size="2 0.2 0.1"/></geometry></collision>
  </link>
  <link name="cart">
    <contact>
      CART_MU
      <spinning_friction value="0.001"/>
    </contact>
    <inertial>
      <mass value="1.0"/>
    </inertial>
    <collision><geometry><box size="0.1 0.1 0.05"/></geometry></collision>
  </link>
  <joint name="slider_to_cart" type="prismatic">
    <parent link="rail"/><child link="cart"/>
    <origin xyz="0 0 0.025"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="50" velocity="5"/>
  </joint>
</robot>
"#;

/// Drake: a cart-pole as the Underactuated course writes it — the default namespace
/// `xmlns="http://drake.mit.edu"`, an `xsi:schemaLocation`, `drake:` elements inside a
/// collision and a joint, a transmission, a `<frame>`, a prismatic `x` without `<limit>`.
const DRAKE: &str = r#"<?xml version="1.0"?>
<robot xmlns="http://drake.mit.edu" xmlns:drake="http://drake.mit.edu" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:schemaLocation="http://drake.mit.edu ../../doc/drakeURDF.xsd" name="CartPole">
  <link name="world"/>
  <link name="ground">
    <visual><origin xyz="0 0 -0.05"/><geometry><box size="4 0.4 0.1"/></geometry></visual>
    <collision><origin xyz="0 0 -0.05"/><geometry><box size="4 0.4 0.1"/></geometry></collision>
  </link>
  <joint name="ground_weld" type="fixed"><parent link="world"/><child link="ground"/></joint>
  <drake:collision_filter_group name="cart_ground"><drake:member link="cart"/></drake:collision_filter_group>
  <link name="cart">
    <inertial><origin xyz="0 0 0.1"/><mass value="10"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
    <collision>
      <origin xyz="0 0 0.1"/>
      <geometry><box size="0.6 0.3 0.2"/></geometry>
      <drake:proximity_properties><drake:mu_dynamic value="0.3"/></drake:proximity_properties>
    </collision>
  </link>
  <link name="pole">
    <inertial><origin xyz="0 0 -0.5"/><mass value="1"/><inertia ixx="0.08" iyy="0.08" izz="0"/></inertial>
  </link>
  <joint name="x" type="prismatic">
    <parent link="ground"/>
    <child link="cart"/>
    <axis xyz="1 0 0"/>
    <drake:rotor_inertia value="0"/>
  </joint>
  <joint name="theta" type="continuous">
    <parent link="cart"/>
    <child link="pole"/>
    <origin xyz="0 0 0.2"/>
    <axis xyz="0 -1 0"/>
    <dynamics damping="0.1"/>
  </joint>
  <transmission type="SimpleTransmission" name="cart_force">
    <actuator name="force"/>
    <joint name="x"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <frame name="pole_tip" link="pole" xyz="0 0 -1" rpy="0 0 0"/>
</robot>
"#;

/// Isaac Gym: its cart-pole as IsaacGymEnvs ships the kind — a thin `slider` link the cart
/// sits inside (Isaac drives the joint; nothing rests on anything), a pole on a continuous
/// joint.
const ISAAC_CARTPOLE: &str = r#"<?xml version="1.0"?>
<robot name="cartpole.urdf">
  <link name="slider">
    <visual><geometry><box size="8 0.03 0.03"/></geometry><material name="slider_mat"><color rgba="0.9 0.6 0.2 1"/></material></visual>
    <collision><geometry><box size="8 0.03 0.03"/></geometry></collision>
  </link>
  <joint name="slider_to_cart" type="prismatic">
    <axis xyz="1 0 0"/>
    <origin xyz="0.0 0.0 0.0"/>
    <parent link="slider"/>
    <child link="cart"/>
    <limit effort="1000.0" lower="-4" upper="4" velocity="100"/>
  </joint>
  <link name="cart">
    <visual><geometry><box size="0.25 0.2 0.2"/></geometry><material name="cart_mat"><color rgba="0.3 0.5 0.7 1"/></material></visual>
    <collision><geometry><box size="0.25 0.2 0.2"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="0.0083" ixy="0.0" ixz="0.0" iyy="0.0083" iyz="0.0" izz="0.0083"/></inertial>
  </link>
  <joint name="cart_to_pole" type="continuous">
    <axis xyz="0 1 0"/>
    <origin xyz="0.12 0.0 0.0"/>
    <parent link="cart"/>
    <child link="pole"/>
  </joint>
  <link name="pole">
    <visual><origin xyz="0 0 0.47"/><geometry><box size="0.04 0.06 1.0"/></geometry></visual>
    <collision><origin xyz="0 0 0.47"/><geometry><box size="0.04 0.06 1.0"/></geometry></collision>
    <inertial><origin xyz="0 0 0.47"/><mass value="1"/><inertia ixx="0.0833" ixy="0" ixz="0" iyy="0.0833" iyz="0" izz="0.0003"/></inertial>
  </link>
</robot>
"#;

/// Isaac: a two-finger hand in the style of the arms Isaac Sim imports — the second finger's
/// joint mimics the first (multiplier `K`), a fixed pad on it, safety controllers.
const ISAAC_HAND: &str = r#"<?xml version="1.0"?>
<robot name="hand">
  <link name="hand_base"><inertial><mass value="0.7"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>
  <link name="finger_a"><inertial><mass value="0.3"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>
  <link name="finger_b"><inertial><mass value="0.2"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>
  <link name="pad_b"><inertial><mass value="0.05"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>
  <joint name="finger_joint1" type="prismatic">
    <parent link="hand_base"/><child link="finger_a"/>
    <origin xyz="0 0.02 0.06"/><axis xyz="1 0 0"/>
    <limit effort="20" lower="-0.3" upper="0.3" velocity="10"/>
    <safety_controller k_position="30" k_velocity="2" soft_lower_limit="-0.29" soft_upper_limit="0.29"/>
  </joint>
  <joint name="finger_joint2" type="prismatic">
    <parent link="hand_base"/><child link="finger_b"/>
    <origin xyz="0 -0.02 0.06"/><axis xyz="-1 0 0"/>
    <limit effort="20" lower="-0.6" upper="0.6" velocity="20"/>
    <mimic joint="finger_joint1" multiplier="K" offset="0"/>
  </joint>
  <joint name="pad_joint" type="fixed"><parent link="finger_b"/><child link="pad_b"/><origin xyz="0 0 0.03"/></joint>
</robot>
"#;

/// The 1-based line of the first `needle` in `text`: the file as written.
fn line_of(text: &str, needle: &str) -> usize {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("`{needle}` is not in the file"));
    text[..at].matches('\n').count() + 1
}

/// The elements of `text` (start tags), for the counts the test prints.
fn elements(text: &str) -> usize {
    text.split('<')
        .skip(1)
        .filter(|s| s.starts_with(|c: char| c.is_ascii_alphabetic()))
        .count()
}

/// The warning naming `file:line` of `needle` in `text` and saying `what`, or a panic listing
/// them all.
fn warned<'w>(warnings: &'w [String], file: &str, text: &str, needle: &str, what: &str) -> &'w str {
    let at = format!("{file}:{}: ", line_of(text, needle));
    warnings
        .iter()
        .find(|w| w.starts_with(&at) && w.contains(what))
        .unwrap_or_else(|| panic!("no warning `{at}… {what} …` in\n{}", warnings.join("\n")))
}

/// How many of `warnings` are the URDF's (name `file`), not the scenario's.
fn urdf_warnings(warnings: &[String], file: &str) -> usize {
    warnings.iter().filter(|w| w.starts_with(file)).count()
}

/// A scenario on `urdf` with extra `[plant]` keys (from line 3 on), written beside it; the
/// scenario's path.
fn write(dir: &Path, urdf: &str, plant: &str) -> std::path::PathBuf {
    std::fs::write(dir.join("robot.urdf"), urdf).unwrap();
    let text = format!(
        "[plant]\nurdf = \"robot.urdf\"\n{plant}\n\n[[controller]]\nkind = \"ngpc\"\n\n[reference]\nkind = \"step\"\namplitude_m = 0.01\n\n[timing]\nstep_s = 0.001\ncontrol_period_s = 0.001\nduration_s = 1.0\n"
    );
    let path = dir.join("s.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn load(dir: &Path, urdf: &str, plant: &str) -> Result<Scenario, String> {
    Scenario::load(&write(dir, urdf, plant)).map_err(|e| e.to_string())
}

/// The URDF's path as messages print it.
fn urdf_name(dir: &Path) -> String {
    dir.join("robot.urdf").display().to_string()
}

/// `text` with `from` replaced once (it must be there).
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "the file has `{from}`");
    text.replacen(from, to, 1)
}

/// Each refused variant of `text`: the message names `file:line` of its `needle` (in the
/// variant as written) and says `what`. Returns how many were refused.
fn refused(dir: &Path, text: &str, plant: &str, variants: &[(&str, &str, &str, &str)]) -> usize {
    for (from, to, needle, what) in variants {
        let v = edit(text, from, to);
        let Err(e) = load(dir, &v, plant) else {
            panic!("`{to}` was read");
        };
        let at = format!("{}:{}: ", urdf_name(dir), line_of(&v, needle));
        assert!(
            e.contains(&at) && e.contains(what),
            "`{to}`: want `{at}… {what}`: {e}"
        );
    }
    variants.len()
}

#[test]
fn ros_urdfdom_extras_are_warned_with_their_lines_and_its_values_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let sc = load(dir.path(), ROS, "").unwrap();
    let (f, w) = (urdf_name(dir.path()), &sc.warnings);
    warned(
        w,
        &f,
        ROS,
        "<material name=\"blue\"/>\n    </collision>",
        "URDF reads it inside <robot> or <visual>, not inside <collision>",
    );
    warned(
        w,
        &f,
        ROS,
        "<collision name=\"carriage_collision\"",
        "attribute `group`: not URDF's, ignored",
    );
    warned(
        w,
        &f,
        ROS,
        "<self_collision_checking>",
        "not an element of URDF's <link>",
    );
    warned(w, &f, ROS, "<calibration", "<calibration> read but ignored");
    warned(
        w,
        &f,
        ROS,
        "<safety_controller",
        "<safety_controller> read but ignored",
    );
    warned(
        w,
        &f,
        ROS,
        "<transmission",
        "<transmission> inside <robot> skipped",
    );
    warned(w, &f, ROS, "<gazebo", "<gazebo> inside <robot> skipped");
    warned(
        w,
        &f,
        ROS,
        "<ros2_control",
        "<ros2_control> inside <robot> skipped",
    );
    warned(
        w,
        &f,
        ROS,
        "<xacro:include",
        "<xacro:include> skipped: an extension element",
    );
    // What URDF says is read as written.
    let s = &sc.slider;
    assert_eq!(
        (s.lower_m, s.upper_m, s.effort_limit_n, s.velocity_limit_m_s),
        (-0.5, 0.5, 40.0, 1.5)
    );
    assert_eq!(
        (s.damping_ns_m, s.mass_kg, s.support),
        (2.0, 1.0, Support::Contact)
    );
    assert_eq!(
        (sc.coulomb_n, sc.friction_source.as_str()),
        (0.1, "<dynamics friction>")
    );
}

#[test]
fn ros_typos_that_would_lose_a_value_are_refused_at_their_line() {
    let dir = tempfile::tempdir().unwrap();
    let f = urdf_name(dir.path());
    let warnings = urdf_warnings(&load(dir.path(), ROS, "").unwrap().warnings, &f);
    // Typos that lose a value, and malformed values, are refused at their line.
    let n = refused(
        dir.path(),
        ROS,
        "",
        &[
            (
                "effort=\"40\"",
                "efort=\"40\"",
                "<limit",
                "attribute `efort`: not an attribute of <limit>, and `effort` is missing",
            ),
            (
                "<mass value=\"1.0\"/>",
                "<mass valeu=\"1.0\"/>",
                "<mass valeu",
                "attribute `valeu`: not an attribute of <mass>, and `value` is missing",
            ),
            (
                "<geometry><box size=\"0.1 0.1 0.05\"/></geometry>\n    </collision>",
                "<geometery><box size=\"0.1 0.1 0.05\"/></geometery>\n    </collision>",
                "<geometery>",
                "unknown element <geometery> inside <collision>",
            ),
            (
                "type=\"prismatic\"",
                "type=\"prismatc\"",
                "<joint name=\"axis_x\"",
                "\"prismatc\" is not one of revolute",
            ),
            (
                "velocity=\"1.5\"",
                "velocity=\"1,5\"",
                "<limit",
                "\"1,5\" is not a number",
            ),
            (
                "  <joint name=\"axis_x\"",
                "  <link name=\"rail\"/>\n  <joint name=\"axis_x\"",
                "<link name=\"rail\"/>",
                "link names must be unique (the first is at line 9)",
            ),
        ],
    );
    eprintln!(
        "ROS/urdfdom: {} elements, {} warnings, {n} variants refused",
        elements(ROS),
        warnings
    );
    // A near miss of an optional attribute that is missing is only a warning (urdfdom reads
    // the default), naming what it may have meant.
    let sc = load(
        dir.path(),
        &edit(ROS, "lower=\"-0.5\"", "lowr=\"-0.5\""),
        "",
    )
    .unwrap();
    warned(
        &sc.warnings,
        &f,
        ROS,
        "<limit",
        "attribute `lowr`: not URDF's, ignored (did you mean `lower`?",
    );
}

#[test]
fn gazebo_markup_is_warned_with_its_lines_and_a_mesh_contact_is_refused_at_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let sc = load(dir.path(), GAZEBO, "").unwrap();
    let (f, w) = (urdf_name(dir.path()), &sc.warnings);
    let gz: Vec<&String> = w
        .iter()
        .filter(|m| m.contains("<gazebo> inside <robot> skipped: Gazebo's"))
        .collect();
    assert_eq!(gz.len(), 3, "{w:?}");
    warned(
        w,
        &f,
        GAZEBO,
        "<gazebo reference=\"cart_joint\">",
        "<gazebo>",
    );
    // The cart rests on the track 0.2 m up: the contact carries its weight.
    assert_eq!(
        (sc.slider.support, sc.slider.mass_kg),
        (Support::Contact, 2.0)
    );
    let (a, normal, friction) = push(&sc, 1.0, 300);
    assert!(
        (normal - 2.0 * GRAVITY_M_S2).abs() < 0.01 * 2.0 * GRAVITY_M_S2,
        "normal {normal}"
    );
    assert!(
        friction.abs() < 1e-3 && (a - 0.5).abs() < 0.01,
        "no friction given: a = F/m: {a} ({friction})"
    );
    // A mesh (or capsule, or zero-size) collision cannot be a contact: refused at the line of
    // its <collision> (issue 23), the link's second collision's own line.
    let second = "<collision><origin xyz=\"0 0 0.05\"/><geometry><box size=\"0.3 0.2 0.1\"/></geometry></collision>\n    <collision><origin xyz=\"0 0 0.12\"/><geometry>SHAPE</geometry></collision>";
    let n = refused(
        dir.path(),
        GAZEBO,
        "",
        &[
            (
                "<collision><origin xyz=\"0 0 0.05\"/><geometry><box size=\"0.3 0.2 0.1\"/></geometry></collision>",
                &second.replace(
                    "SHAPE",
                    "<mesh filename=\"package://gz_cart/meshes/cart.stl\"/>",
                ),
                "<collision><origin xyz=\"0 0 0.12\"/>",
                "a <mesh filename=\"package://gz_cart/meshes/cart.stl\"> cannot be a contact surface",
            ),
            (
                "<collision><origin xyz=\"0 0 0.05\"/><geometry><box size=\"0.3 0.2 0.1\"/></geometry></collision>",
                &second.replace("SHAPE", "<capsule radius=\"0.05\" length=\"0.2\"/>"),
                "<collision><origin xyz=\"0 0 0.12\"/>",
                "<capsule> is not supported",
            ),
            (
                "<box size=\"3 0.3 0.05\"/>",
                "<box size=\"3 0 0.05\"/>",
                "<collision><origin xyz=\"0 0 -0.025\"/>",
                "every size must be finite and > 0 m",
            ),
        ],
    );
    eprintln!(
        "Gazebo: {} elements, {} warnings, {n} variants refused",
        elements(GAZEBO),
        urdf_warnings(w, &f)
    );
}

#[test]
fn pybullet_contact_friction_is_read_overridden_by_coulomb_n_and_named_in_the_header() {
    let dir = tempfile::tempdir().unwrap();
    let file = |cart: &str, rail: &str| PYBULLET.replace("CART_MU", cart).replace("RAIL_MU", rail);
    let cart_only = file("<lateral_friction value=\"0.3\"/>", "");
    let sc = load(dir.path(), &cart_only, "").unwrap();
    let (f, w) = (urdf_name(dir.path()), &sc.warnings);
    // b0 = mu*m*g from the cart's <lateral_friction>; the header names it and its line.
    let b0 = 0.3 * 1.0 * GRAVITY_M_S2;
    assert!((sc.coulomb_n - b0).abs() < 1e-12, "{}", sc.coulomb_n);
    let lf = line_of(&cart_only, "<lateral_friction");
    let header = sc.describe_plant().join("\n");
    assert!(
        header.contains(&format!(
            "<contact><lateral_friction> mu = 0.3 of link `cart` (line {lf})"
        )),
        "{header}"
    );
    // The physics: a push of 5 N accelerates at (F - mu*m*g)/m against friction mu*m*g.
    let (a, normal, friction) = push(&sc, 5.0, 300);
    assert!(
        (normal - GRAVITY_M_S2).abs() < 0.01 * GRAVITY_M_S2,
        "normal {normal}"
    );
    assert!(
        (friction + b0).abs() < 0.01 * b0,
        "friction {friction} vs {b0}"
    );
    assert!(
        (a - (5.0 - b0)).abs() < 0.02,
        "a = {a}, (F - b0)/m = {}",
        5.0 - b0
    );
    // Its other children are warned, each at its line; the defaults for inertia too.
    for (needle, what) in [
        ("<rolling_friction", "<contact>/<rolling_friction> ignored"),
        ("<contact_cfm", "<contact>/<contact_cfm> ignored"),
        ("<contact_erp", "<contact>/<contact_erp> ignored"),
        (
            "<spinning_friction",
            "<contact>/<spinning_friction> ignored",
        ),
        (
            "<collision concave=\"yes\">",
            "attribute `concave`: not URDF's, ignored",
        ),
        (
            "<inertial>\n      <mass value=\"1.0\"/>",
            "<link name=\"cart\">/<inertial> has no <inertia>: read as zero",
        ),
        (
            "<inertia ixx=\"0\" iyy=\"0\" izz=\"0\"/>",
            "attribute `ixy` missing: read as 0 kg*m^2",
        ),
        (
            "<inertia ixx=\"0\" iyy=\"0\" izz=\"0\"/>",
            "attribute `iyz` missing: read as 0 kg*m^2",
        ),
    ] {
        warned(w, &f, &cart_only, needle, what);
    }
    assert_eq!(sc.slider.inertia, [0.0; 6], "no <inertia>: zero");
    eprintln!(
        "PyBullet: {} elements, {} warnings",
        elements(&cart_only),
        urdf_warnings(w, &f)
    );
}

#[test]
fn pybullet_friction_of_both_links_is_their_product_and_coulomb_n_overrides_it() {
    let dir = tempfile::tempdir().unwrap();
    let file = |cart: &str, rail: &str| PYBULLET.replace("CART_MU", cart).replace("RAIL_MU", rail);
    // Both links give one: their product, as Bullet combines them.
    let both = file(
        "<lateral_friction value=\"0.5\"/>",
        "<lateral_friction value=\"0.8\"/>",
    );
    let sc = load(dir.path(), &both, "").unwrap();
    assert!(
        (sc.coulomb_n - 0.4 * GRAVITY_M_S2).abs() < 1e-12,
        "{}",
        sc.coulomb_n
    );
    assert!(
        sc.friction_source.contains("product"),
        "{}",
        sc.friction_source
    );
    // [plant] coulomb_n still overrides it, and the header says so.
    let sc = load(dir.path(), &both, "coulomb_n = 0.2").unwrap();
    assert_eq!(
        (sc.coulomb_n, sc.friction_source.as_str()),
        (0.2, "[plant] coulomb_n")
    );
    assert!(
        sc.describe_plant()
            .join("\n")
            .contains("friction 0.2 N ([plant] coulomb_n)")
    );
    let (a, _, friction) = push(&sc, 1.0, 300);
    assert!(
        (friction + 0.2).abs() < 0.003 && (a - 0.8).abs() < 0.01,
        "{friction} {a}"
    );
    let n = refused(
        dir.path(),
        &both,
        "",
        &[
            (
                "<lateral_friction value=\"0.5\"/>",
                "<lateral_friction value=\"-0.5\"/>",
                "<lateral_friction value=\"-0.5\"",
                "must be a finite friction coefficient >= 0",
            ),
            (
                "<lateral_friction value=\"0.5\"/>",
                "<lateral_friction valu=\"0.5\"/>",
                "<lateral_friction valu=",
                "and `value` is missing",
            ),
            (
                "<mass value=\"1.0\"/>",
                "<mass value=\"0.0\"/>",
                "<link name=\"cart\">",
                "value = 0 kg must be finite and > 0",
            ),
        ],
    );
    eprintln!("PyBullet: {n} variants refused");
}

#[test]
fn drake_s_default_namespace_and_prefixed_elements_do_not_hide_its_joints() {
    let dir = tempfile::tempdir().unwrap();
    // Its joints are read: a lock that names none lists them (it read "joints: ;" before).
    let e = load(dir.path(), DRAKE, "lock = [\"thetaa\"]").unwrap_err();
    assert!(
        e.contains("no such joint (joints: ground_weld, x, theta)"),
        "{e}"
    );
    let sc = load(dir.path(), DRAKE, "joint = \"x\"\nlock = [\"theta\"]").unwrap();
    let (f, w) = (urdf_name(dir.path()), &sc.warnings);
    assert_eq!(sc.slider.joint_name, "x");
    assert_eq!(sc.slider.carriage_links, ["cart", "pole"]);
    assert_eq!(
        (sc.slider.mass_kg, sc.slider.support),
        (11.0, Support::Contact)
    );
    for (needle, what) in [
        (
            "<robot",
            "attribute `xsi:schemaLocation`: an extension attribute, ignored",
        ),
        (
            "<drake:collision_filter_group",
            "<drake:collision_filter_group> skipped",
        ),
        (
            "<drake:proximity_properties>",
            "<drake:proximity_properties> skipped",
        ),
        ("<drake:rotor_inertia", "<drake:rotor_inertia> skipped"),
        ("<transmission", "<transmission> inside <robot> skipped"),
        ("<frame", "<frame> inside <robot> skipped"),
        ("<joint name=\"x\"", "no <limit>"),
        (
            "<inertia ixx=\"0.08\" iyy=\"0.08\" izz=\"0\"/>",
            "attribute `ixz` missing: read as 0",
        ),
        ("<joint name=\"theta\"", "locked at 0 by [plant] lock"),
    ] {
        warned(w, &f, DRAKE, needle, what);
    }
    // A second reading: the same file without Drake's namespace and extensions reads as the
    // same slider.
    let plain = DRAKE
        .replace(" xmlns=\"http://drake.mit.edu\"", "")
        .replace("<drake:rotor_inertia value=\"0\"/>", "")
        .replace("<drake:proximity_properties><drake:mu_dynamic value=\"0.3\"/></drake:proximity_properties>", "");
    let plain_sc = load(dir.path(), &plain, "joint = \"x\"\nlock = [\"theta\"]").unwrap();
    let strip = |mut s: ngpc_testbed::plant::urdf::SliderSpec| {
        s.warnings.clear();
        s
    };
    assert_eq!(strip(plain_sc.slider.clone()), strip(sc.slider.clone()));
    // It rests on the ground and moves as 11 kg under a push (F - b0 = 11 N at b0 = 0).
    let (a, normal, _) = push(&sc, 11.0, 300);
    assert!(
        (normal - 11.0 * GRAVITY_M_S2).abs() < 0.01 * 11.0 * GRAVITY_M_S2,
        "normal {normal}"
    );
    assert!((a - 1.0).abs() < 0.01, "a = {a}");
    let n = refused(
        dir.path(),
        DRAKE,
        "joint = \"x\"\nlock = [\"theta\"]",
        &[
            (
                "<mass value=\"10\"/>",
                "<mass/>",
                "<mass/>",
                "attribute `value`: missing (URDF requires it)",
            ),
            (
                "<child link=\"pole\"/>",
                "<child link=\"pol\"/>",
                "<joint name=\"theta\"",
                "link `pol` does not exist",
            ),
        ],
    );
    eprintln!(
        "Drake: {} elements, {} warnings, {n} variants refused",
        elements(DRAKE),
        urdf_warnings(w, &f)
    );
}

#[test]
fn isaac_s_cart_pole_and_a_mimic_finger_lumped_with_k_squared_m() {
    let dir = tempfile::tempdir().unwrap();
    // The cart sits inside its slider (Isaac drives the joint): resting on it is refused
    // before t = 0, with the way out; with it, the joint carries the cart and the locked pole.
    let sc = load(dir.path(), ISAAC_CARTPOLE, "lock = [\"cart_to_pole\"]").unwrap();
    let e = sc.try_engine_plant().unwrap_err();
    assert!(e.contains("inside the rail `slider`"), "{e}");
    let sc = load(
        dir.path(),
        ISAAC_CARTPOLE,
        "lock = [\"cart_to_pole\"]\nsupport = \"joint\"",
    )
    .unwrap();
    assert_eq!((sc.slider.mass_kg, sc.slider.effort_limit_n), (2.0, 1000.0));
    let (a, normal, _) = push(&sc, 1.0, 300);
    assert!(
        normal.is_nan() && (a - 0.5).abs() < 0.005,
        "a = F/m = 0.5: {a}"
    );
    let cartpole_warnings = urdf_warnings(&sc.warnings, &urdf_name(dir.path()));
    // The hand: the second finger mimics the slide with k = -2, so it (0.2 kg) and its pad
    // (0.05 kg) move twice as far: kinetic energy 1/2 (M + k^2 m) v^2, effective mass
    // 0.3 + 4 * 0.25 = 1.3 kg (not 0.3 without it, 0.8 with |k|*m).
    let hand = ISAAC_HAND.replace("multiplier=\"K\"", "multiplier=\"-2\"");
    let sc = load(dir.path(), &hand, "joint = \"finger_joint1\"").unwrap();
    let (f, w) = (urdf_name(dir.path()), &sc.warnings);
    assert!(
        (sc.slider.mimic_mass_kg - 1.0).abs() < 1e-12 && (sc.slider.mass_kg - 1.3).abs() < 1e-12
    );
    assert_eq!(sc.slider.mimic_links, ["finger_b", "pad_b"]);
    warned(
        w,
        &f,
        &hand,
        "<joint name=\"finger_joint2\"",
        "mimics the slide `finger_joint1` with multiplier -2",
    );
    warned(w, &f, &hand, "<safety_controller", "read but ignored");
    let header = sc.describe_plant().join("\n");
    assert!(
        header.contains("mimic links lumped as k^2*m = 1 kg: finger_b, pad_b"),
        "{header}"
    );
    assert!(header.contains("m = 1.3 kg"), "{header}");
    // The engine: a known push accelerates the lumped mass, a = F / 1.3.
    let (a, normal, _) = push(&sc, 2.6, 300);
    assert!(normal.is_nan());
    assert!((a - 2.0).abs() < 0.01, "a = F/(M + k^2 m) = 2: {a}");
    // And the free response of a spring on it: the period is 2 pi sqrt((M + k^2 m)/f1).
    let sprung = hand.replace(
        "</robot>",
        "<ngpc_testbed><cubic_spring joint=\"finger_joint1\" f1=\"130\" f3=\"0\"/></ngpc_testbed>\n</robot>",
    );
    let sc = load(dir.path(), &sprung, "joint = \"finger_joint1\"").unwrap();
    let mut p = sc.try_engine_plant().unwrap();
    p.command(1.3);
    let (mut x_prev, mut crossings) = (0.0, Vec::new());
    for k in 0..3000 {
        p.step();
        let x = p.measure().position_m() - 0.01;
        if x_prev < 0.0 && x >= 0.0 {
            crossings.push(k as f64 * 1e-3);
        }
        x_prev = x;
    }
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let want = 2.0 * std::f64::consts::PI * (1.3f64 / 130.0).sqrt();
    assert!(
        (period - want).abs() < 0.01 * want,
        "period {period} s, 2 pi sqrt(m/k) = {want}"
    );
    eprintln!(
        "Isaac: {} + {} elements, {} + {} warnings, 1 run refused before t = 0",
        elements(ISAAC_CARTPOLE),
        elements(ISAAC_HAND),
        cartpole_warnings,
        urdf_warnings(w, &f)
    );
}

#[test]
fn joint_lock_and_support_refusals_name_the_scenario_s_line_and_the_urdf_s() {
    let dir = tempfile::tempdir().unwrap();
    let s = urdf_name(dir.path());
    let scen = dir.path().join("s.toml").display().to_string();
    for (plant, key, line, urdf_needle, what) in [
        (
            "joint = \"nope\"",
            "joint",
            3,
            "<robot",
            "no such joint (joints: slider_to_cart, cart_to_pole",
        ),
        (
            "joint = \"cart_to_pole\"",
            "joint",
            3,
            "<joint name=\"cart_to_pole\"",
            "type is Continuous",
        ),
        (
            "coulomb_n = 0.1\nlock = [\"cart_to_pole\", \"elbow\"]",
            "lock",
            4,
            "<robot",
            "[plant] lock = \"elbow\": no such joint",
        ),
    ] {
        let e = load(dir.path(), ISAAC_CARTPOLE, plant).unwrap_err();
        let want = format!(
            "{scen}:{line}: plant.{key}: {s}:{}: ",
            line_of(ISAAC_CARTPOLE, urdf_needle)
        );
        assert!(
            e.starts_with(&want) && e.contains(what),
            "want `{want}… {what}`: {e}"
        );
    }
    // support = "contact" on a vertical stage: the support key's line and the axis's joint.
    let vertical = ISAAC_CARTPOLE.replacen("<axis xyz=\"1 0 0\"/>", "<axis xyz=\"0 0 1\"/>", 1);
    let e = load(
        dir.path(),
        &vertical,
        "lock = [\"cart_to_pole\"]\nsupport = \"contact\"",
    )
    .unwrap_err();
    let want = format!(
        "{scen}:4: plant.support: {s}:{}: ",
        line_of(&vertical, "<joint name=\"slider_to_cart\"")
    );
    assert!(
        e.starts_with(&want) && e.contains("needs a horizontal axis"),
        "want `{want}`: {e}"
    );
    // A refusal that is the URDF's own names the `urdf` key's line.
    let e = load(
        dir.path(),
        &edit(ISAAC_CARTPOLE, "effort=\"1000.0\"", "efort=\"1000.0\""),
        "",
    )
    .unwrap_err();
    assert!(e.starts_with(&format!("{scen}:2: plant.urdf: {s}:")), "{e}");
}

// ---- the seeded mutation test ---------------------------------------------------------

/// One URDF-shaped mutation of `text`: attributes dropped, misspelt or added, element names
/// misspelt or prefixed, lines moved, repeated or dropped, numbers made nasty, a default
/// namespace added.
fn mutate(text: &str, rng: &mut ChaCha8Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let k = rng.random_range(1..lines.len());
    let l = lines[k].clone();
    let letters = "abcdefghijklmnopqrstuvwxyz_";
    let pick =
        |rng: &mut ChaCha8Rng| letters.as_bytes()[rng.random_range(0..letters.len())] as char;
    // Byte offsets of attribute names (`name="`) and element names (`<name`) on the line.
    let attrs: Vec<usize> = l
        .match_indices("=\"")
        .map(|(i, _)| i)
        .filter(|i| *i >= 2)
        .collect();
    let tags: Vec<usize> = l
        .match_indices('<')
        .map(|(i, _)| i + 1)
        .filter(|i| l[*i..].starts_with(|c: char| c.is_ascii_alphabetic()))
        .collect();
    match rng.random_range(0..10) {
        0 if !attrs.is_empty() => {
            // Drop an attribute.
            let eq = attrs[rng.random_range(0..attrs.len())];
            let start = l[..eq].rfind(' ').unwrap_or(eq);
            let end = l[eq + 2..].find('"').map_or(l.len(), |e| eq + 3 + e);
            lines[k] = format!("{}{}", &l[..start], &l[end..]);
        }
        1 if !attrs.is_empty() => {
            // Misspell an attribute's name by one or two letters.
            let eq = attrs[rng.random_range(0..attrs.len())];
            let mut s = l.clone();
            for _ in 0..rng.random_range(1..=2) {
                let at = rng.random_range(eq.saturating_sub(2)..eq).max(1);
                if s.is_char_boundary(at) {
                    s.insert(at, pick(rng));
                }
            }
            lines[k] = s;
        }
        2 if !tags.is_empty() => {
            // Misspell an element's name (start tag only: the XML may break, as typos do).
            let at = tags[rng.random_range(0..tags.len())] + 1;
            let mut s = l.clone();
            s.insert(at.min(s.len()), pick(rng));
            lines[k] = s;
        }
        3 if !tags.is_empty() => {
            // An unknown attribute.
            let at = tags[rng.random_range(0..tags.len())];
            let end = l[at..].find([' ', '>', '/']).map_or(l.len(), |e| at + e);
            lines[k] = format!("{} {}x=\"1\"{}", &l[..end], pick(rng), &l[end..]);
        }
        4 if !tags.is_empty() => {
            // A namespace prefix on an element (declared there; its end tag, if any, keeps the
            // old name: XML that is not well formed, as an edit can leave it).
            let at = tags[rng.random_range(0..tags.len())];
            let end = l[at..].find([' ', '/', '>']).map_or(l.len(), |e| at + e);
            lines[k] = format!(
                "{}ext:{} xmlns:ext=\"urn:ext\"{}",
                &l[..at],
                &l[at..end],
                &l[end..]
            );
        }
        5 => {
            // Move the line elsewhere (an element in the wrong place).
            let moved = lines.remove(k);
            let to = rng.random_range(1..lines.len());
            lines.insert(to, moved);
        }
        6 => lines.insert(k, l),
        7 => {
            lines.remove(k);
        }
        8 => {
            let nasty = ["nan", "-1", "1e400", "inf", "0", "-0", "1e300", "x", ""];
            let digits: Vec<usize> = l
                .match_indices(|c: char| c.is_ascii_digit())
                .map(|(i, _)| i)
                .collect();
            if !digits.is_empty() {
                let i = digits[rng.random_range(0..digits.len())];
                lines[k] = format!(
                    "{}{}{}",
                    &l[..i],
                    nasty[rng.random_range(0..nasty.len())],
                    &l[i + 1..]
                );
            }
        }
        9 => {
            // A default namespace on <robot>.
            if let Some(r) = lines.iter().position(|x| x.starts_with("<robot")) {
                lines[r] =
                    lines[r].replacen("<robot", "<robot xmlns=\"http://example.org/urdf\"", 1);
            }
        }
        _ => {}
    }
    lines.join("\n")
}

/// Whether `msg` starts with `file:LINE:` for a line of `text`.
fn names_a_line(msg: &str, file: &str, text: &str) -> bool {
    let Some(rest) = msg.strip_prefix(file).and_then(|r| r.strip_prefix(':')) else {
        return false;
    };
    let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
    let line: usize = digits.parse().unwrap_or(0);
    line >= 1 && line <= text.lines().count() + 1 && rest[digits.len()..].starts_with(':')
}

#[test]
fn urdf_mutants_never_panic_and_every_refusal_and_warning_names_file_and_line() {
    let shipped =
        std::fs::read_to_string(crate::common::root().join("models/slider.urdf")).unwrap();
    let hand = ISAAC_HAND.replace("multiplier=\"K\"", "multiplier=\"-2\"");
    let pybullet = PYBULLET
        .replace("CART_MU", "<lateral_friction value=\"0.5\"/>")
        .replace("RAIL_MU", "");
    let lock_theta = ["theta".to_owned()];
    let lock_pole = ["cart_to_pole".to_owned()];
    let bases: Vec<(&str, &str, SliderOptions)> = vec![
        ("ROS", ROS, SliderOptions::default()),
        ("Gazebo", GAZEBO, SliderOptions::default()),
        ("PyBullet", &pybullet, SliderOptions::default()),
        (
            "Drake",
            DRAKE,
            SliderOptions {
                joint: Some("x"),
                lock: &lock_theta,
                support: None,
            },
        ),
        (
            "Isaac",
            ISAAC_CARTPOLE,
            SliderOptions {
                lock: &lock_pole,
                support: Some(Support::Joint),
                ..Default::default()
            },
        ),
        (
            "Isaac hand",
            &hand,
            SliderOptions {
                joint: Some("finger_joint1"),
                ..Default::default()
            },
        ),
        ("shipped", &shipped, SliderOptions::default()),
    ];
    let file = Path::new("mutant.urdf");
    let mut rng = ChaCha8Rng::seed_from_u64(20261223);
    for (name, text, opts) in &bases {
        let (mut refused, mut accepted, mut warnings) = (0, 0, 0);
        for i in 0..300 {
            let mut m = mutate(text, &mut rng);
            for _ in 0..rng.random_range(0..3) {
                m = mutate(&m, &mut rng);
            }
            let got = std::panic::catch_unwind(|| parse_slider_with(&m, file, opts))
                .unwrap_or_else(|_| panic!("{name} mutant {i} panicked:\n{m}"));
            match got {
                Ok(s) => {
                    accepted += 1;
                    warnings += s.warnings.len();
                    for w in &s.warnings {
                        assert!(
                            names_a_line(w, "mutant.urdf", &m),
                            "{name} mutant {i}: warning without file:line: {w}\n{m}"
                        );
                    }
                }
                Err(e) => {
                    refused += 1;
                    let e = e.to_string();
                    assert!(
                        names_a_line(&e, "mutant.urdf", &m),
                        "{name} mutant {i}: refusal without file:line: {e}\n{m}"
                    );
                    assert!(
                        !e.contains("OwnedName")
                            && !e.contains("XmlEvent")
                            && !e.contains("custom:"),
                        "{e}"
                    );
                }
            }
        }
        eprintln!(
            "{name}: 300 mutants, {refused} refused, {accepted} accepted with {warnings} warnings"
        );
        assert!(
            refused > 30 && accepted > 30,
            "{name}: the mutations reach both sides: {refused} / {accepted}"
        );
    }
}
