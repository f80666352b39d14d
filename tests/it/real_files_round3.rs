//! Real files, round three (issue 29 §5): robot descriptions written here in the style public
//! repositories write them (not copies), set up as a user would — the slide named, the joints
//! a user would weld locked, the paper's spring added — and run through the `ngpc` binary on
//! both plants at 1 ms: carts and cart-poles on ±2.5, ±4 and ±15 m rails, a PyBullet file with
//! Bullet's free limit `lower="1" upper="-1"`, a Panda-style finger with the seven arm joints
//! locked, a gripper carried by the slide whose collision is a `package://` mesh. The
//! stiff-step guard on both sides: a travel the run cannot reach no longer refuses a step, a
//! reachable one still does (with the step to use), and a run that reaches a stiffer state than
//! the check assumed ends `diverged` with the step named.

use std::path::{Path, PathBuf};

use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::plant::urdf::Support;
use ngpc_testbed::scenario::Scenario;

use crate::common::{ngpc_in, push, run_summary};

/// The paper's spring (eq. 42), f1 = 100 N/m, f3 = 5e5 N/m³.
const F1: f64 = 100.0;
const F3: f64 = 5e5;

/// ROS (ros2_control / Gazebo): a cart-pole on a ±2.5 m rail — a `world` link, the rail as a
/// box the cart rests on, the pole on a continuous joint, ros2_control and Gazebo markup.
const ROS_CARTPOLE: &str = r#"<?xml version="1.0"?>
<robot name="cartpole" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <link name="world"/>
  <joint name="world_to_rail" type="fixed">
    <parent link="world"/>
    <child link="rail"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
  </joint>
  <link name="rail">
    <visual>
      <origin xyz="0 0 -0.025"/>
      <geometry><box size="5.4 0.1 0.05"/></geometry>
      <material name="black"><color rgba="0 0 0 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.025"/>
      <geometry><box size="5.4 0.1 0.05"/></geometry>
    </collision>
    <inertial><mass value="5"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
  </link>
  <link name="cart">
    <visual><origin xyz="0 0 0.05"/><geometry><box size="0.3 0.2 0.1"/></geometry></visual>
    <collision><origin xyz="0 0 0.05"/><geometry><box size="0.3 0.2 0.1"/></geometry></collision>
    <inertial><origin xyz="0 0 0.05"/><mass value="1.0"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="pole">
    <visual><origin xyz="0 0 0.3"/><geometry><cylinder radius="0.01" length="0.6"/></geometry></visual>
    <collision><origin xyz="0 0 0.3"/><geometry><cylinder radius="0.01" length="0.6"/></geometry></collision>
    <inertial><origin xyz="0 0 0.3"/><mass value="0.1"/><inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.00001"/></inertial>
  </link>
  <joint name="slider_to_cart" type="prismatic">
    <parent link="rail"/>
    <child link="cart"/>
    <axis xyz="1 0 0"/>
    <origin xyz="0 0 0"/>
    <limit lower="-2.5" upper="2.5" effort="1000" velocity="5"/>
  </joint>
  <joint name="cart_to_pole" type="continuous">
    <parent link="cart"/>
    <child link="pole"/>
    <axis xyz="0 1 0"/>
    <origin xyz="0 0 0.1"/>
  </joint>
  <ros2_control name="GazeboSimSystem" type="system">
    <hardware><plugin>gz_ros2_control/GazeboSimSystem</plugin></hardware>
    <joint name="slider_to_cart">
      <command_interface name="effort"><param name="min">-1000</param><param name="max">1000</param></command_interface>
      <state_interface name="position"/><state_interface name="velocity"/>
    </joint>
  </ros2_control>
  <gazebo><plugin filename="gz_ros2_control-system" name="gz_ros2_control::GazeboSimROS2ControlPlugin"/></gazebo>
</robot>
"#;

/// Isaac Gym: its cart-pole — a thin `slider` link the cart sits inside (the joint carries
/// the cart), ±4 m, effort 1000 N, the pole on a continuous joint.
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
    <visual><geometry><box size="0.5 0.25 0.2"/></geometry></visual>
    <collision><geometry><box size="0.5 0.25 0.2"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="0.0083" ixy="0.0" ixz="0.0" iyy="0.0083" iyz="0.0" izz="0.0083"/></inertial>
  </link>
  <joint name="cart_to_pole" type="continuous">
    <axis xyz="0 1 0"/>
    <origin xyz="0.25 0.0 0.0"/>
    <parent link="cart"/>
    <child link="pole"/>
  </joint>
  <link name="pole">
    <visual><origin xyz="0 0 0.5"/><geometry><box size="0.04 0.06 1.0"/></geometry></visual>
    <collision><origin xyz="0 0 0.5"/><geometry><box size="0.04 0.06 1.0"/></geometry></collision>
    <inertial><origin xyz="0 0 0.5"/><mass value="0.2"/><inertia ixx="0.0167" ixy="0" ixz="0" iyy="0.0167" iyz="0" izz="0.0001"/></inertial>
  </link>
</robot>
"#;

/// PyBullet: a cart-pole as pybullet_data writes it — a 30 m `slideBar` with a visual only
/// (no collision: nothing rests on it), a ±15 m travel, effort 1000 N, velocity 5 m/s,
/// `<visual name>`s, a pole on a continuous joint. `LIMIT` is the joint's `<limit>`.
const PYBULLET_CARTPOLE: &str = r#"<?xml version="1.0"?>
<robot name="physics">
  <link name="slideBar">
    <visual name="slideBar_visual">
      <geometry><box size="30 0.05 0.05"/></geometry>
      <origin xyz="0 0 0"/>
      <material name="green"><color rgba="0 0.8 .8 1"/></material>
    </visual>
    <inertial>
      <mass value="0"/>
      <inertia ixx="1.0" ixy="0.0" ixz="0.0" iyy="1.0" iyz="0.0" izz="1.0"/>
    </inertial>
  </link>
  <link name="cart">
    <visual name="cart_visual">
      <geometry><box size="0.5 0.5 0.2"/></geometry>
      <origin xyz="0 0 0"/>
      <material name="blue"><color rgba="0 0 .8 1"/></material>
    </visual>
    <collision><geometry><box size="0.5 0.5 0.2"/></geometry><origin xyz="0 0 0"/></collision>
    <inertial><mass value="1"/><inertia ixx="1.0" ixy="0.0" ixz="0.0" iyy="1.0" iyz="0.0" izz="1.0"/></inertial>
  </link>
  <joint name="slider_to_cart" type="prismatic">
    <axis xyz="1 0 0"/>
    <origin xyz="0.0 0.0 0.0"/>
    <parent link="slideBar"/>
    <child link="cart"/>
    LIMIT
  </joint>
  <link name="pole">
    <visual name="pole_visual">
      <geometry><box size="0.05 0.05 1.0"/></geometry>
      <origin rpy="0 0 0" xyz="0 0 0.5"/>
      <material name="white"><color rgba="1 1 1 1"/></material>
    </visual>
    <inertial>
      <origin xyz="0 0 0.5"/>
      <mass value="0.1"/>
      <inertia ixx="1" ixy="0.0" ixz="0.0" iyy="1" iyz="0.0" izz="1"/>
    </inertial>
    <collision><geometry><box size="0.05 0.05 1.0"/></geometry><origin rpy="0 0 0" xyz="0 0 0.5"/></collision>
  </link>
  <joint name="cart_to_pole" type="continuous">
    <axis xyz="0 1 0"/>
    <origin xyz="0.0 0.0 0"/>
    <parent link="cart"/>
    <child link="pole"/>
  </joint>
</robot>
"#;

/// The PyBullet cart-pole's own limit, ±15 m.
const PYBULLET_LIMIT: &str = r#"<limit effort="1000.0" lower="-15" upper="15" velocity="5"/>"#;
/// Bullet's free joint: lower above upper (the parser's defaults are lower 0, upper −1).
const BULLET_FREE_LIMIT: &str = r#"<limit effort="1000.0" lower="1" upper="-1" velocity="5"/>"#;

/// A Panda arm with its hand, in franka_description's style: `panda_link0`…`panda_link8`, the
/// seven revolute arm joints with their origins, `panda_joint8` and `panda_hand_joint` fixed,
/// two fingers on prismatic joints (the second mimics the first), every collision a
/// `package://` mesh.
fn panda() -> String {
    let link = |name: &str, mesh: &str, mass: f64| {
        format!(
            r#"  <link name="{name}">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/{mesh}.dae"/></geometry></visual>
    <collision><geometry><mesh filename="package://franka_description/meshes/collision/{mesh}.stl"/></geometry></collision>
    <inertial><mass value="{mass}"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
"#
        )
    };
    // (origin xyz, origin rpy, lower, upper, effort) of panda_joint1..7.
    let arm = [
        ("0 0 0.333", "0 0 0", "-2.8973", "2.8973", "87"),
        (
            "0 0 0",
            "-1.5707963267948966 0 0",
            "-1.7628",
            "1.7628",
            "87",
        ),
        (
            "0 -0.316 0",
            "1.5707963267948966 0 0",
            "-2.8973",
            "2.8973",
            "87",
        ),
        (
            "0.0825 0 0",
            "1.5707963267948966 0 0",
            "-3.0718",
            "-0.0698",
            "87",
        ),
        (
            "-0.0825 0.384 0",
            "-1.5707963267948966 0 0",
            "-2.8973",
            "2.8973",
            "12",
        ),
        ("0 0 0", "1.5707963267948966 0 0", "-0.0175", "3.7525", "12"),
        (
            "0.088 0 0",
            "1.5707963267948966 0 0",
            "-2.8973",
            "2.8973",
            "12",
        ),
    ];
    let mut s = String::from(
        "<?xml version=\"1.0\" ?>\n<!-- generated by xacro from franka_description/robots/panda_arm_hand.urdf.xacro -->\n<robot name=\"panda\">\n  <link name=\"world\"/>\n  <joint name=\"world_to_panda\" type=\"fixed\"><parent link=\"world\"/><child link=\"panda_link0\"/><origin xyz=\"0 0 0\" rpy=\"0 0 0\"/></joint>\n",
    );
    s += &link("panda_link0", "link0", 2.9);
    for (i, (xyz, rpy, lo, hi, effort)) in arm.iter().enumerate() {
        let k = i + 1;
        s += &link(&format!("panda_link{k}"), &format!("link{k}"), 2.5);
        s += &format!(
            r#"  <joint name="panda_joint{k}" type="revolute">
    <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="{lo}" soft_upper_limit="{hi}"/>
    <origin rpy="{rpy}" xyz="{xyz}"/>
    <parent link="panda_link{}"/>
    <child link="panda_link{k}"/>
    <axis xyz="0 0 1"/>
    <limit effort="{effort}" lower="{lo}" upper="{hi}" velocity="2.175"/>
  </joint>
"#,
            k - 1
        );
    }
    s += "  <link name=\"panda_link8\"/>\n  <joint name=\"panda_joint8\" type=\"fixed\"><origin rpy=\"0 0 0\" xyz=\"0 0 0.107\"/><parent link=\"panda_link7\"/><child link=\"panda_link8\"/><axis xyz=\"0 0 0\"/></joint>\n";
    s += "  <joint name=\"panda_hand_joint\" type=\"fixed\"><parent link=\"panda_link8\"/><child link=\"panda_hand\"/><origin rpy=\"0 0 -0.7853981633974483\" xyz=\"0 0 0\"/></joint>\n";
    s += &link("panda_hand", "hand", 0.73);
    s += &link("panda_leftfinger", "finger", 0.1);
    s += &link("panda_rightfinger", "finger", 0.1);
    s += r#"  <joint name="panda_finger_joint1" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_leftfinger"/>
    <origin rpy="0 0 0" xyz="0 0 0.0584"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="5.0"/>
    <limit effort="20" lower="0.0" upper="0.04" velocity="0.2"/>
  </joint>
  <joint name="panda_finger_joint2" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_rightfinger"/>
    <origin rpy="0 0 0" xyz="0 0 0.0584"/>
    <axis xyz="0 -1 0"/>
    <dynamics damping="5.0"/>
    <limit effort="20" lower="0.0" upper="0.04" velocity="0.2"/>
    <mimic joint="panda_finger_joint1"/>
  </joint>
</robot>
"#;
    s
}

/// The seven arm joints a user welds to drive a finger.
const PANDA_ARM_LOCK: &str = "lock = [\"panda_joint1\", \"panda_joint2\", \"panda_joint3\", \"panda_joint4\", \"panda_joint5\", \"panda_joint6\", \"panda_joint7\"]";

/// ROS: a linear axis module carrying a gripper, as vendor description packages write it — a
/// `base_link` rail, a carriage box resting on it, the gripper fixed to the carriage with its
/// collision a `package://` mesh.
const ROS_SLIDE_GRIPPER: &str = r#"<?xml version="1.0"?>
<robot name="linear_axis_with_gripper">
  <link name="world"/>
  <joint name="world_joint" type="fixed"><parent link="world"/><child link="base_link"/><origin xyz="0 0 0.0" rpy="0 0 0"/></joint>
  <link name="base_link">
    <visual><origin xyz="0 0 -0.04"/><geometry><mesh filename="package://linear_axis_description/meshes/visual/axis.dae"/></geometry></visual>
    <collision><origin xyz="0 0 -0.04"/><geometry><box size="1.2 0.12 0.08"/></geometry></collision>
    <inertial><mass value="8.0"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="1.0"/></inertial>
  </link>
  <link name="carriage">
    <visual><origin xyz="0 0 0.02"/><geometry><mesh filename="package://linear_axis_description/meshes/visual/carriage.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0.02"/><geometry><box size="0.16 0.12 0.04"/></geometry></collision>
    <inertial><origin xyz="0 0 0.02"/><mass value="0.8"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
  </link>
  <joint name="axis_joint" type="prismatic">
    <parent link="base_link"/>
    <child link="carriage"/>
    <origin xyz="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="200" velocity="1.0"/>
    <dynamics damping="5.0" friction="0.0"/>
  </joint>
  <link name="gripper_base">
    <visual><geometry><mesh filename="package://robotiq_description/meshes/visual/gripper_base.dae"/></geometry></visual>
    <collision><geometry><mesh filename="package://robotiq_description/meshes/collision/gripper_base.stl"/></geometry></collision>
    <inertial><origin xyz="0 0 0.06"/><mass value="0.2"/><inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0002"/></inertial>
  </link>
  <joint name="carriage_to_gripper" type="fixed">
    <parent link="carriage"/>
    <child link="gripper_base"/>
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
  </joint>
  <transmission name="axis_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="axis_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="axis_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
"#;

/// Writes `urdf` and a scenario on it into `dir`: `[plant]` with `plant` (the paper's spring
/// is added there by the callers that want it), the nominal model of mass `mass_kg` with the
/// paper's values, `pid-predictive`, a step of `amplitude_m`, the given step and duration.
fn write_scenario(
    dir: &Path,
    urdf: &str,
    plant: &str,
    mass_kg: f64,
    amplitude_m: f64,
    step_s: f64,
    duration_s: f64,
) -> PathBuf {
    std::fs::write(dir.join("robot.urdf"), urdf).unwrap();
    let text = format!(
        "name = \"real\"\n\n[plant]\nurdf = \"robot.urdf\"\n{plant}\n\n[model]\nmass_kg = {mass_kg:?}\ndamping_ns_m = 5.0\nf1_n_m = {F1:?}\nf3_n_m3 = {F3:?}\nkt_n_per_u = 1.0\n\n[[controller]]\nkind = \"pid-predictive\"\norder = 3\nhorizon_s = 1.0\np0 = 20.0\n\n[reference]\nkind = \"step\"\namplitude_m = {amplitude_m:?}\ntime_s = 0.0\n\n[timing]\nstep_s = {step_s:?}\ncontrol_period_s = {step_s:?}\nduration_s = {duration_s:?}\n"
    );
    let path = dir.join("s.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// The paper's spring and damping on the plant, beside `extra`.
fn paper_plant(extra: &str) -> String {
    format!("f1_n_m = {F1:?}\nf3_n_m3 = {F3:?}\ndamping_ns_m = 5.0\ncoulomb_n = 0.2\n{extra}")
}

/// The scenario of `urdf` with neither spring nor damping on the plant (for a known push),
/// loaded.
fn push_scenario(dir: &Path, urdf: &str, keys: &str, mass_kg: f64) -> Scenario {
    let plant = format!("f1_n_m = 0.0\nf3_n_m3 = 0.0\ndamping_ns_m = 0.0\ncoulomb_n = 0.2\n{keys}");
    let dir = dir.join("push");
    std::fs::create_dir_all(&dir).unwrap();
    let path = write_scenario(&dir, urdf, &plant, mass_kg, 0.01, 0.001, 1.0);
    Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// `ngpc run` of `scenario` on both plants: the exit code, the summary's rows, stderr.
fn run_both(dir: &Path, scenario: &Path) -> (i32, serde_json::Value, String) {
    let args = ["--plant", "engine", "--plant", "model"];
    let (code, _, err, rows) = crate::common::run_summary(dir, scenario.to_str().unwrap(), &args);
    (code, rows, err)
}

/// The real root of `f1·x + f3·x³ = F` by Cardano's formula (one real root for f1, f3 > 0).
fn cardano(f1: f64, f3: f64, force: f64) -> f64 {
    let (p, q) = (f1 / f3, -force / f3);
    let d = (q * q / 4.0 + p * p * p / 27.0).sqrt();
    (-q / 2.0 + d).cbrt() + (-q / 2.0 - d).cbrt()
}

/// A run that tracked its 10 mm step on both plants: exit 0, every row `ok`, the output within
/// 1 mm of the reference at the end, and the travel well inside the spring's reach.
fn assert_tracks(what: &str, code: i32, rows: &serde_json::Value, err: &str, reach_m: f64) {
    assert_eq!(code, 0, "{what}: {err}");
    let rows = rows.as_array().unwrap_or_else(|| panic!("{what}: {err}"));
    assert_eq!(rows.len(), 2, "{what}: both plants: {rows:?}");
    for r in rows {
        assert_eq!(r["status"], "ok", "{what}: {r}");
        let y = r["final_output"].as_f64().unwrap();
        assert!(
            (y - 0.01).abs() < 1e-3,
            "{what} on the {}: y = {y}",
            r["plant"]
        );
        let peak = r["peak_output"].as_f64().unwrap();
        assert!(
            peak < reach_m,
            "{what}: peak {peak} within the reach {reach_m}"
        );
    }
}

#[test]
fn carts_on_long_rails_with_the_paper_s_spring_run_at_1_ms() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // (ecosystem, file, [plant] keys, lumped mass, rail half-length, effort).
    let carts = [
        (
            "ROS",
            ROS_CARTPOLE.to_owned(),
            "lock = [\"cart_to_pole\"]",
            1.1,
            2.5,
            1000.0,
        ),
        (
            "Isaac",
            ISAAC_CARTPOLE.to_owned(),
            "lock = [\"cart_to_pole\"]\nsupport = \"joint\"",
            1.2,
            4.0,
            1000.0,
        ),
        (
            "PyBullet",
            PYBULLET_CARTPOLE.replace("LIMIT", PYBULLET_LIMIT),
            "lock = [\"cart_to_pole\"]",
            1.1,
            15.0,
            1000.0,
        ),
    ];
    let mut ran = 0;
    for (eco, urdf, keys, mass, rail, effort) in &carts {
        let path = write_scenario(d, urdf, &paper_plant(keys), *mass, 0.01, 0.001, 4.0);
        let sc = Scenario::load(&path).unwrap_or_else(|e| panic!("{eco}: {e}"));
        assert!((sc.slider.mass_kg - mass).abs() < 1e-12, "{eco}");
        // Over the whole rail the step would be refused (the issue's ω·h = 18.4 at ±15 m):
        // ω = √((f1 + 3·f3·x²)/m) at the rail's end.
        let whole = ((F1 + 3.0 * F3 * rail * rail) / mass).sqrt() * 1e-3;
        assert!(whole > 2.0, "{eco}: ω·h over the rail {whole}");
        // The travel the run can reach: where the spring outweighs the 1000 N effort, by
        // Cardano's formula, 0.1255 m; there ω·h = 0.15.
        let reach = cardano(F1, F3, *effort);
        let there = ((F1 + 3.0 * F3 * reach * reach) / mass).sqrt() * 1e-3;
        assert!(there < 0.2, "{eco}: {there}");
        for plant in [PlantKind::Engine, PlantKind::Model] {
            sc.check_step(plant)
                .unwrap_or_else(|e| panic!("{eco} on the {plant}: {e}"));
        }
        let (code, rows, err) = run_both(d, &path);
        assert_tracks(eco, code, &rows, &err, reach);
        ran += 1;
        eprintln!(
            "{eco} cart on a ±{rail} m rail: ω·h = {whole:.2} over the rail, {there:.3} over the \
             reachable |x| <= {reach:.4} m; runs at 1 ms on both plants"
        );
    }
    assert_eq!(ran, 3);
}

#[test]
fn the_guard_refuses_a_reachable_stiff_travel_and_names_what_bounded_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The PyBullet cart at a 2 ms step: with its 1000 N the reachable travel (0.1255 m) is soft
    // enough (ω·h = 0.30) ...
    let urdf = PYBULLET_CARTPOLE.replace("LIMIT", PYBULLET_LIMIT);
    let plant = paper_plant("lock = [\"cart_to_pole\"]");
    let path = write_scenario(d, &urdf, &plant, 1.1, 0.01, 0.002, 0.2);
    Scenario::load(&path)
        .unwrap()
        .check_step(PlantKind::Engine)
        .unwrap();
    // ... but with an actuator of 1e6 N the spring gives way only at 1.26 m, where
    // ω·h = √((100 + 1.5e6·x²)/1.1)·0.002 = 2.94 > 2: refused, naming the forces as the bound.
    let strong = urdf.replace("effort=\"1000.0\"", "effort=\"1000000\"");
    let path = write_scenario(d, &strong, &plant, 1.1, 0.01, 0.002, 0.2);
    let (code, _, err) = ngpc_in(d, &["run", path.to_str().unwrap(), "--no-save"]);
    assert_eq!(code, 2, "{err}");
    let reach = cardano(F1, F3, 1e6);
    let omega = ((F1 + 3.0 * F3 * reach * reach) / 1.1_f64).sqrt();
    let wh = format!("ω·h = {:.3}", omega * 0.002);
    assert!(
        err.contains("`timing.step_s` = 0.002") && err.contains(&wh),
        "{wh}: {err}"
    );
    let x = format!("|x| <= {} m", ngpc_testbed::input::floor_sig(reach, 4));
    assert!(
        err.contains(&x)
            && err.contains("bounded by the forces")
            && err.contains("the effort limit 1000000 N"),
        "{x}: {err}"
    );
    // The step it names holds that slope: ω·h < 2 there, and the file runs at it.
    let h: f64 = err
        .split("use timing.step_s <= ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .expect(&err);
    assert!(omega * h < 2.0 && omega * h > 1.8, "{h}");
    // The joint limits bound it where they are nearer than the spring's reach: the shipped
    // slider's ±0.5 m at 1e6 N and 5 ms.
    let slider = std::fs::read_to_string(crate::common::root().join("models/slider.urdf"))
        .unwrap()
        .replace("effort=\"50\"", "effort=\"1000000\"");
    let path = write_scenario(d, &slider, &paper_plant(""), 1.0, 0.01, 0.005, 0.2);
    let (code, _, err) = ngpc_in(d, &["run", path.to_str().unwrap(), "--no-save"]);
    assert_eq!(code, 2, "{err}");
    let omega = (F1 + 3.0 * F3 * 0.25_f64).sqrt();
    assert!(
        err.contains(&format!("ω·h = {:.3}", omega * 0.005))
            && err.contains("|x| <= 0.5 m (bounded by the joint limits; the spring outweighs"),
        "{err}"
    );
}

/// The ROS cart without its pole (1 kg), its actuator 1950 N and no velocity limit to speak
/// of.
fn thrown_cart() -> String {
    let urdf = ROS_CARTPOLE
        .replace("effort=\"1000\"", "effort=\"1950\"")
        .replace("velocity=\"5\"", "velocity=\"100\"");
    let start = urdf.find("<link name=\"pole\">").unwrap();
    let end = start + urdf[start..].find("</link>").unwrap() + "</link>".len();
    let cut = format!("{}{}", &urdf[..start], &urdf[end..]);
    let js = cut.find("<joint name=\"cart_to_pole\"").unwrap();
    let je = js + cut[js..].find("</joint>").unwrap() + "</joint>".len();
    format!("{}{}", &cut[..js], &cut[je..])
}

/// A scenario on `urdf` with a `pid` of given gains: proportional only, `kp` N/m (u = kp·e).
fn write_p_scenario(dir: &Path, urdf: &str, kp: f64, amplitude_m: f64, step_s: f64) -> PathBuf {
    let path = write_scenario(dir, urdf, &paper_plant(""), 1.0, amplitude_m, step_s, 0.5);
    let text = std::fs::read_to_string(&path).unwrap().replace(
        "kind = \"pid-predictive\"\norder = 3\nhorizon_s = 1.0\np0 = 20.0",
        &format!("kind = \"pid\"\nkp = {kp:?}\nki = 0.0\nkd = 0.0"),
    );
    std::fs::write(&path, text).unwrap();
    path
}

/// The step a fault or a refusal names (`use timing.step_s <= H s`).
fn named_step(msg: &str) -> f64 {
    msg.split("use timing.step_s <= ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no step named: {msg}"))
}

#[test]
fn a_run_that_reaches_a_stiffer_state_than_the_check_assumed_ends_diverged_with_the_step() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The ROS cart without its pole, 1 kg, at a 10 ms step, its actuator 1950 N. The spring
    // outweighs 1950 N at |x| = 0.1569 m, where ω·h = 1.925: below the engine's bound with
    // this damping, √(4 − 2·c·h/m) = 1.975, so the step check passes. A 0.5 m step under a
    // stiff P (kp = 1e5) throws the carriage from rest at the full 1950 N: it overshoots the
    // static reach towards (4·F/f3)^(1/3) ≈ 0.249 m (the exact motion), where ω·h = 3.06.
    // The engine's first step already lands at h²·F/m = 0.195 m, past its bound at 0.161 m.
    let urdf = thrown_cart();
    let path = write_p_scenario(d, &urdf, 1e5, 0.5, 0.01);
    let sc = Scenario::load(&path).unwrap();
    let reach = cardano(F1, F3, 1950.0);
    let k = F1 + 3.0 * F3 * reach * reach;
    assert!(
        (k.sqrt() * 0.01 - 1.925).abs() < 1e-3,
        "{}",
        k.sqrt() * 0.01
    );
    sc.check_step(PlantKind::Engine).unwrap();
    sc.check_step(PlantKind::Model).unwrap();
    // Independent: symplectic Euler's bound w² < 4 − 2γ, γ = c·h/m = 0.05.
    let engine = sc.stiff_guard(PlantKind::Engine).unwrap();
    let k_max = 3.9 / 1e-4;
    assert!(
        (engine.k_max_n_m - k_max).abs() < 1e-6 * k_max,
        "{engine:?}"
    );
    let engine_only = ["--plant", "engine"];
    let (code, _, err, rows) = run_summary(d, path.to_str().unwrap(), &engine_only);
    assert_eq!(code, 1, "diverged: {err}");
    let r = &rows[0];
    assert_eq!(r["status"], "diverged", "{r}");
    let why = r["reason"].as_str().unwrap();
    assert!(
        why.contains("the carriage reached x = 0.19")
            && why.contains("the spring's slope f1 + 3·f3·x²")
            && why.contains("the step is stable only while |x| <= 0.161"),
        "{why}"
    );
    assert!(
        r["steps"].as_u64().unwrap() <= 2,
        "it ended at the step that passed the bound: {r}"
    );
    // The step named holds the slope out to where the carriage can be thrown, with a factor
    // 2 on ω: ω·h <= 1 there.
    let h = named_step(why);
    let thrown = (4.0 * 1950.0 / F3).cbrt();
    let w = (F1 + 3.0 * F3 * thrown * thrown).sqrt();
    assert!(w * h <= 1.0 && w * h > 0.9, "{h}: {why}");
    // At that step the same file runs to its end: the carriage, thrown to and fro between 0
    // and 0.25 m under the saturated P, stays where the step is stable.
    let path = write_p_scenario(d, &urdf, 1e5, 0.5, h);
    let (code, _, err, rows) = run_summary(d, path.to_str().unwrap(), &engine_only);
    assert_eq!(code, 0, "at {h} s: {err}");
    let r = &rows[0];
    assert_eq!(r["status"], "ok", "{r}");
    let peak = r["peak_output"].as_f64().unwrap();
    assert!(
        peak > reach && peak < 1.2 * thrown,
        "thrown past the static reach: {peak}"
    );
}

#[test]
fn on_the_model_plant_a_carriage_struck_past_the_bound_ends_diverged_with_the_step() {
    let dir = tempfile::tempdir().unwrap();
    let sc = Scenario::load(&write_p_scenario(
        dir.path(),
        &thrown_cart(),
        1e5,
        0.5,
        0.01,
    ))
    .unwrap();
    // The model plant's RK4 damps the throw of the test above at this step (it is stable to
    // ω·h = 2.785), so the same start stays inside its bound; a carriage struck to 30 m/s at
    // the start is thrown past it in the first step (RK4 lands at 0.30 m; its bound, where
    // ω·h = 2.7853, is at √(((2.7853/h)² − f1)/(3·f3)) = 0.227 m).
    let model = sc.stiff_guard(PlantKind::Model).unwrap();
    assert!((model.x_limit_m - 0.2273).abs() < 1e-3, "{model:?}");
    let ngpc_testbed::model::ModelSpec::Duffing(m) = sc.true_model.clone() else {
        unreachable!()
    };
    let mut cfg = sc.model_plant_config(m);
    cfg.initial_state[1] = 30.0;
    let mut p = ngpc_testbed::plant::ModelPlant::new(cfg);
    let ctrl = ngpc_testbed::control::build_controller(&sc.controllers[0], &sc.nominal).unwrap();
    let r = ngpc_testbed::sim::run_loop(
        &mut p,
        ctrl,
        &sc.reference,
        ngpc_testbed::sim::LoopOptions::new(sc.period_steps, 0.5),
    );
    match r {
        Err(ngpc_testbed::sim::RunError::Diverged { what, .. }) => {
            assert!(
                what.contains("the spring's slope") && what.contains("|x| <= 0.227"),
                "{what}"
            );
            let h = named_step(&what);
            assert!(h > 0.0 && h < 0.01, "{what}");
        }
        other => panic!("{:?}", other.map(|_| ())),
    }
}

#[test]
fn pybullet_s_free_limit_is_no_limit_with_a_warning_naming_the_convention() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let urdf = PYBULLET_CARTPOLE.replace("LIMIT", BULLET_FREE_LIMIT);
    let path = write_scenario(
        d,
        &urdf,
        &paper_plant("lock = [\"cart_to_pole\"]"),
        1.1,
        0.01,
        0.001,
        4.0,
    );
    let sc = Scenario::load(&path).unwrap();
    let s = &sc.slider;
    assert!(
        !s.has_limit && s.lower_m == f64::NEG_INFINITY && s.upper_m == f64::INFINITY,
        "{s:?}"
    );
    // The effort and velocity limits are kept.
    assert_eq!((s.effort_limit_n, s.velocity_limit_m_s), (1000.0, 5.0));
    let line = urdf[..urdf.find("<joint name=\"slider_to_cart\"").unwrap()]
        .matches('\n')
        .count()
        + 1;
    let at = format!("robot.urdf:{line}: ");
    let w = sc
        .warnings
        .iter()
        .find(|w| w.contains(&at) && w.contains("lower = 1 m is above upper = -1 m"))
        .unwrap_or_else(|| panic!("{at}: {:?}", sc.warnings));
    assert!(
        w.contains("no travel limit") && w.contains("Bullet's convention"),
        "{w}"
    );
    assert!(sc.describe_plant().join("\n").contains("unlimited travel"));
    // Without joint limits the effort bounds the travel: it runs at 1 ms on both plants.
    let (code, rows, err) = run_both(d, &path);
    assert_tracks(
        "PyBullet free limit",
        code,
        &rows,
        &err,
        cardano(F1, F3, 1000.0),
    );
    assert!(
        err.contains("Bullet's convention"),
        "the warning is shown: {err}"
    );
}

#[test]
fn a_panda_finger_runs_with_the_seven_arm_joints_locked() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let urdf = panda();
    let joint = "joint = \"panda_finger_joint1\"";
    // Not locked: refused, naming the moving joints and the lock that welds them.
    let path = write_scenario(d, &urdf, &paper_plant(joint), 0.2, 0.01, 0.001, 2.0);
    let e = Scenario::load(&path).unwrap_err().to_string();
    assert!(
        e.contains("parent link `panda_hand` moves")
            && e.contains("`panda_joint7` (Revolute)")
            && e.contains("lock = [\"panda_joint7\", \"panda_joint6\""),
        "{e}"
    );
    // Locked: the arm is the finger's fixed base.
    let keys = format!("{joint}\n{PANDA_ARM_LOCK}");
    let path = write_scenario(d, &urdf, &paper_plant(&keys), 0.2, 0.01, 0.001, 4.0);
    let sc = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let s = &sc.slider;
    assert_eq!(
        s.base_links.len(),
        11,
        "world, link0..8, hand: {:?}",
        s.base_links
    );
    // The meshes are no contact: the joint carries the finger, every mesh warned.
    assert_eq!(s.support, Support::Joint);
    assert!(s.base_shapes.is_empty() && s.carriage_shapes.is_empty());
    let welded = sc
        .warnings
        .iter()
        .filter(|w| w.contains("welded into the slide's fixed base"))
        .count();
    assert_eq!(welded, 7, "{:?}", sc.warnings);
    let meshes = sc
        .warnings
        .iter()
        .filter(|w| w.contains("left out of the contact") && w.contains("package://"))
        .count();
    // link0..7, the hand and the left finger (the right one mimics the slide: its mass is
    // lumped, its collision is no part of the slide's shapes).
    assert_eq!(meshes, 10, "{:?}", sc.warnings);
    // The right finger mimics the left (k = 1): 0.1 + 1²·0.1 kg.
    assert!((s.mass_kg - 0.2).abs() < 1e-12, "{}", s.mass_kg);
    // The arm at zero: the joints' rotations compose to Rx(π), then the hand's Rz(−π/4), so
    // the finger's y axis is (sin π/4, −cos π/4, 0) in the world: horizontal.
    let a = s.axis_in_base();
    let r = std::f64::consts::FRAC_1_SQRT_2;
    assert!(
        (a[0] - r).abs() < 1e-12 && (a[1] + r).abs() < 1e-12 && a[2].abs() < 1e-12,
        "{a:?}"
    );
    // A known push on the engine (no spring, no damping): a = (F − b0)/m with b0 = 0.2 N of
    // joint friction, 16 ms (below the 0.2 m/s velocity limit).
    let free = push_scenario(d, &urdf, &keys, 0.2);
    let (acc, normal, _) = push(&free, 2.2, 16);
    assert!(
        normal.is_nan() && (acc - 10.0).abs() < 0.2,
        "a = 2/0.2: {acc}"
    );
    let (code, rows, err) = run_both(d, &path);
    assert_tracks("Panda finger", code, &rows, &err, 0.04 + 1e-3);
    // The second finger locked too (PyBullet reads no <mimic>): welded into the base, it no
    // longer moves with the slide, and its mass is not the carriage's.
    let keys = keys.replace(
        "\"panda_joint7\"]",
        "\"panda_joint7\", \"panda_finger_joint2\"]",
    );
    let sc = push_scenario(d, &urdf, &keys, 0.1);
    assert!(sc.slider.mimic_links.is_empty() && (sc.slider.mass_kg - 0.1).abs() < 1e-12);
    assert!(
        sc.slider
            .base_links
            .contains(&"panda_rightfinger".to_owned())
    );
}

#[test]
fn a_gripper_carried_by_the_slide_keeps_its_mass_and_leaves_its_mesh_out_of_the_contact() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let path = write_scenario(
        d,
        ROS_SLIDE_GRIPPER,
        &paper_plant(""),
        1.0,
        0.01,
        0.001,
        4.0,
    );
    let sc = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let s = &sc.slider;
    assert_eq!(s.carriage_links, ["carriage", "gripper_base"]);
    assert!(
        (s.mass_kg - 1.0).abs() < 1e-12,
        "0.8 + 0.2 kg: {}",
        s.mass_kg
    );
    // The carriage's box rests on the rail's: the contact carries both, the gripper's mesh is
    // left out of it (a warning at its <collision>'s line).
    assert_eq!(s.support, Support::Contact);
    assert_eq!(s.carriage_shapes.len(), 1);
    let line = ROS_SLIDE_GRIPPER[..ROS_SLIDE_GRIPPER
        .find("<collision><geometry><mesh filename=\"package://robotiq")
        .unwrap()]
        .matches('\n')
        .count()
        + 1;
    let at = format!("robot.urdf:{line}: <link name=\"gripper_base\">/<collision>");
    assert!(
        sc.warnings.iter().any(|w| w.contains(&at)
            && w.contains("package://robotiq_description/meshes/collision/gripper_base.stl")
            && w.contains("mass and inertia are kept")),
        "{at}: {:?}",
        sc.warnings
    );
    // The centre of mass is the lumped one: (0.8·0.02 + 0.2·(0.04 + 0.06))/1.0 above the
    // carriage's origin.
    assert!(
        (s.com_m[2] - (0.8 * 0.02 + 0.2 * 0.1)).abs() < 1e-12,
        "{:?}",
        s.com_m
    );
    // A push (no spring, no damping): the normal force carries both links' weight, friction
    // is b0 = 0.2 N, and the acceleration is (F − b0)/(0.8 + 0.2).
    let free = push_scenario(d, ROS_SLIDE_GRIPPER, "", 1.0);
    let (acc, normal, friction) = push(&free, 1.2, 400);
    let g = ngpc_testbed::plant::engine::GRAVITY_M_S2;
    assert!((normal - g).abs() < 0.005 * g, "normal {normal}");
    assert!((friction + 0.2).abs() < 0.002, "friction {friction}");
    assert!((acc - 1.0).abs() < 0.01, "a = (1.2 − 0.2)/1 = {acc}");
    let (code, rows, err) = run_both(d, &path);
    assert_tracks("carried mesh gripper", code, &rows, &err, 0.5);
    // A mesh on the contact surface itself (the carriage) is still refused at its line.
    let on_carriage = ROS_SLIDE_GRIPPER.replace(
        "<collision><origin xyz=\"0 0 0.02\"/><geometry><box size=\"0.16 0.12 0.04\"/></geometry></collision>",
        "<collision><origin xyz=\"0 0 0.02\"/><geometry><box size=\"0.16 0.12 0.04\"/></geometry></collision>\n    <collision><geometry><mesh filename=\"package://linear_axis_description/meshes/collision/carriage.stl\"/></geometry></collision>",
    );
    let path = write_scenario(d, &on_carriage, &paper_plant(""), 1.0, 0.01, 0.001, 1.0);
    let e = Scenario::load(&path).unwrap_err().to_string();
    let line = on_carriage[..on_carriage
        .find("<collision><geometry><mesh filename=\"package://linear_axis")
        .unwrap()]
        .matches('\n')
        .count()
        + 1;
    assert!(
        e.contains(&format!(
            "robot.urdf:{line}: <link name=\"carriage\">/<collision>"
        )) && e.contains("cannot be a contact surface"),
        "{e}"
    );
}

#[test]
fn a_duplicate_joint_name_stays_refused_as_urdfdom_refuses_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A second `cart_to_pole` (an xacro macro expanded twice leaves this).
    let twice = ROS_CARTPOLE.replacen(
        "  <ros2_control",
        "  <link name=\"pole2\"/>\n  <joint name=\"cart_to_pole\" type=\"fixed\"><parent link=\"cart\"/><child link=\"pole2\"/></joint>\n  <ros2_control",
        1,
    );
    let path = write_scenario(
        d,
        &twice,
        &paper_plant("lock = [\"cart_to_pole\"]"),
        1.1,
        0.01,
        0.001,
        1.0,
    );
    let (code, _, err) = ngpc_in(d, &["run", path.to_str().unwrap(), "--no-save"]);
    assert_eq!(code, 2, "{err}");
    let first = ROS_CARTPOLE[..ROS_CARTPOLE.find("<joint name=\"cart_to_pole\"").unwrap()]
        .matches('\n')
        .count()
        + 1;
    let second = twice[..twice.rfind("<joint name=\"cart_to_pole\"").unwrap()]
        .matches('\n')
        .count()
        + 1;
    assert!(
        err.contains(&format!("robot.urdf:{second}: "))
            && err.contains(&format!(
                "joint names must be unique (the first is at line {first})"
            )),
        "{err}"
    );
}
