use std::path::PathBuf;

use super::*;
use crate::plant::urdf::Geometry;

const I3: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

fn model(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models")
        .join(name)
}

fn panda_locked() -> ArmOptions {
    ArmOptions {
        locked: vec![
            ("panda_finger_joint1".into(), 0.02),
            ("panda_finger_joint2".into(), 0.02),
        ],
        ..Default::default()
    }
}

fn parse(text: &str, opts: &ArmOptions) -> Result<(ArmSpec, Vec<String>), UrdfError> {
    parse_arm(text, Path::new("t.urdf"), opts)
}

/// M, C q̇ and g of the textbook planar two-link arm (Spong, Hutchinson and Vidyasagar, §7.3;
/// the formulas of `rigid.rs`'s test): links along x, joints about z, gravity `g` along −y.
#[allow(clippy::type_complexity)]
fn spong(
    m: [f64; 2],
    l1: f64,
    lc: [f64; 2],
    i: [f64; 2],
    g: f64,
    q: [f64; 2],
    qd: [f64; 2],
) -> ([[f64; 2]; 2], [f64; 2], [f64; 2]) {
    let ([m1, m2], [lc1, lc2], [i1, i2]) = (m, lc, i);
    let c2 = q[1].cos();
    let m11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i1 + i2;
    let m12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
    let m22 = m2 * lc2 * lc2 + i2;
    let h = -m2 * l1 * lc2 * q[1].sin();
    let cqd = [
        h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]),
        -h * qd[0] * qd[0],
    ];
    let (c1, c12) = (q[0].cos(), (q[0] + q[1]).cos());
    let gv = [
        (m1 * lc1 + m2 * l1) * g * c1 + m2 * lc2 * g * c12,
        m2 * lc2 * g * c12,
    ];
    ([[m11, m12], [m12, m22]], cqd, gv)
}

/// The shipped two-link arm turns about +y with its links along x: in the plane (X, Y) =
/// (x, −z) its links point at angle q as the textbook's do, about Z = y, and URDF's gravity
/// (0, 0, −9.81) is +9.81 along Y, the textbook's with g = −9.81.
#[test]
fn the_two_link_urdf_is_the_textbook_closed_form_to_1e_12() {
    let (spec, warnings) = load_arm(&model("two-link-arm.urdf"), &ArmOptions::default()).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(spec.dof(), 2);
    assert_eq!(spec.joints[0].name, "shoulder");
    assert_eq!(spec.joints[1].name, "elbow");
    let (m, l1, lc, i) = ([1.0, 0.8], 0.5, [0.25, 0.2], [0.021041667, 0.010773333]);
    let poses = [
        ([0.0, 0.0], [0.0, 0.0]),
        ([0.3, -1.1], [0.7, -2.0]),
        ([-2.4, 2.9], [-1.5, 0.4]),
        ([1.57, 0.01], [3.0, 3.0]),
    ];
    for (q, qd) in poses {
        let (mm, cqd, g) = spong(m, l1, lc, i, -9.81, q, qd);
        let got_m = spec.chain.mass_matrix(&q);
        let bias = spec.chain.bias(&q, &qd);
        let grav = spec.chain.bias(&q, &[0.0, 0.0]);
        for r in 0..2 {
            for c in 0..2 {
                assert!(
                    (got_m[r][c] - mm[r][c]).abs() < 1e-12,
                    "M[{r}][{c}] at {q:?}"
                );
            }
            assert!((grav[r] - g[r]).abs() < 1e-12, "g[{r}] at {q:?}");
            assert!(
                ((bias[r] - grav[r]) - cqd[r]).abs() < 1e-12,
                "Cq̇[{r}] at {q:?}"
            );
        }
    }
    let j = &spec.joints[0];
    assert_eq!(
        (j.limits, j.effort, j.velocity),
        (Some([-3.1, 3.1]), 100.0, 10.0)
    );
    assert_eq!((j.damping, j.friction), (0.1, 0.2));
}

/// `(mass, com, inertia)` of parts given in one frame, lumped about their centre of mass by
/// the parallel-axis theorem (written out here, apart from the loader's).
type Body = (f64, [f64; 3], [[f64; 3]; 3]);

fn lump(parts: &[Body]) -> Body {
    let m: f64 = parts.iter().map(|p| p.0).sum();
    let c = [0, 1, 2].map(|k| parts.iter().map(|p| p.0 * p.1[k]).sum::<f64>() / m);
    let mut i = [[0.0; 3]; 3];
    for (pm, pc, pi) in parts {
        let d = [pc[0] - c[0], pc[1] - c[1], pc[2] - c[2]];
        let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        for r in 0..3 {
            for k in 0..3 {
                let delta = if r == k { 1.0 } else { 0.0 };
                i[r][k] += pi[r][k] + pm * (dd * delta - d[r] * d[k]);
            }
        }
    }
    (m, c, i)
}

fn diag(a: f64, b: f64, c: f64) -> [[f64; 3]; 3] {
    [[a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, c]]
}

/// Two moving joints with a fixed joint between them, a side branch (rotated a quarter turn)
/// on the first body, and a locked prismatic joint under the second.
const FOLDED: &str = r#"<robot name="folded">
  <link name="base"/>
  <joint name="j1" type="revolute"><origin xyz="0 0 0.1"/><parent link="base"/><child link="a"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="a"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <joint name="weld" type="fixed"><origin xyz="0.2 0 0"/><parent link="a"/><child link="b"/></joint>
  <link name="b"><inertial><origin xyz="0.05 0 0"/><mass value="0.5"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.003"/></inertial></link>
  <joint name="sensor" type="fixed"><origin xyz="0 0.1 0" rpy="0 0 1.5707963267948966"/>
    <parent link="a"/><child link="e"/></joint>
  <link name="e"><inertial><origin xyz="0.01 0 0"/><mass value="0.2"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.002"/></inertial></link>
  <joint name="j2" type="revolute"><origin xyz="0.1 0 0"/><parent link="b"/><child link="c"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="c"><inertial><origin xyz="0 0 -0.1"/><mass value="0.7"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.006"/></inertial></link>
  <joint name="slide" type="prismatic"><origin xyz="0 0 -0.2"/><parent link="c"/><child link="d"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="0.1" effort="10" velocity="1"/></joint>
  <link name="d"><inertial><mass value="0.3"/>
    <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0003"/></inertial></link>
</robot>"#;

#[test]
fn fixed_and_locked_links_are_folded_by_the_parallel_axis_theorem() {
    let opts = ArmOptions {
        locked: vec![("slide".into(), 0.05)],
        ..Default::default()
    };
    let (spec, warnings) = parse(FOLDED, &opts).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(spec.dof(), 2);
    // Body 1: a, b (0.2 m out), e (0.1 m aside, turned a quarter turn about z: its x and y
    // inertias swap, its centre of mass (0.01, 0, 0) is (0, 0.01, 0) in a's frame).
    let (m1, c1, i1) = lump(&[
        (1.0, [0.1, 0.0, 0.0], diag(0.01, 0.02, 0.03)),
        (0.5, [0.25, 0.0, 0.0], diag(0.001, 0.002, 0.003)),
        (0.2, [0.0, 0.11, 0.0], diag(0.003, 0.001, 0.002)),
    ]);
    // Body 2: c, and d slid 0.05 m along x below it.
    let (m2, c2, i2) = lump(&[
        (0.7, [0.0, 0.0, -0.1], diag(0.004, 0.005, 0.006)),
        (0.3, [0.05, 0.0, -0.2], diag(0.0001, 0.0002, 0.0003)),
    ]);
    let hand = Chain::new(
        &[
            Joint {
                kind: JointKind::Revolute,
                origin_xyz: [0.0, 0.0, 0.1],
                origin_rot: I3,
                axis: [0.0, 0.0, 1.0],
                mass: m1,
                com: c1,
                inertia: i1,
            },
            Joint {
                kind: JointKind::Revolute,
                origin_xyz: [0.3, 0.0, 0.0],
                origin_rot: I3,
                axis: [0.0, 1.0, 0.0],
                mass: m2,
                com: c2,
                inertia: i2,
            },
        ],
        [0.0, 0.0, -9.81],
    )
    .unwrap();
    for (q, qd) in [
        ([0.0, 0.0], [0.0, 0.0]),
        ([0.4, -1.2], [1.5, -0.7]),
        ([-2.0, 2.5], [-3.0, 2.0]),
    ] {
        let (a, b) = (spec.chain.mass_matrix(&q), hand.mass_matrix(&q));
        let (ba, bb) = (spec.chain.bias(&q, &qd), hand.bias(&q, &qd));
        for r in 0..2 {
            for c in 0..2 {
                assert!((a[r][c] - b[r][c]).abs() < 1e-12, "M[{r}][{c}] at {q:?}");
            }
            assert!((ba[r] - bb[r]).abs() < 1e-12, "bias[{r}] at {q:?}, {qd:?}");
        }
    }
    assert_eq!(spec.locked, vec![("slide".to_owned(), 0.05)]);
}

#[test]
fn every_shipped_arm_loads_without_a_warning() {
    for (file, opts, dof) in [
        ("two-link-arm.urdf", ArmOptions::default(), 2),
        ("scara-rrp.urdf", ArmOptions::default(), 3),
        ("panda-like.urdf", panda_locked(), 7),
    ] {
        let (spec, warnings) = load_arm(&model(file), &opts).unwrap();
        assert!(warnings.is_empty(), "{file}: {warnings:?}");
        assert_eq!(spec.dof(), dof, "{file}");
        assert!(!spec.visuals.is_empty(), "{file}");
    }
    let (panda, _) = load_arm(&model("panda-like.urdf"), &panda_locked()).unwrap();
    let names: Vec<&str> = panda.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        (1..=7)
            .map(|k| format!("panda_joint{k}"))
            .collect::<Vec<_>>()
    );
    // The hand and both fingers ride on the last body: 0.54 + 0.73 + 2 × 0.015 kg.
    let last = panda.chain_joints[6];
    assert!((last.mass - 1.30).abs() < 1e-12, "{}", last.mass);
    let (scara, _) = load_arm(&model("scara-rrp.urdf"), &ArmOptions::default()).unwrap();
    assert_eq!(scara.joints[2].kind, JointKind::Prismatic);
    assert_eq!(scara.joints[2].limits, Some([0.0, 0.2]));
}

fn err(text: &str, opts: &ArmOptions) -> String {
    parse(text, opts).map(|_| ()).unwrap_err().to_string()
}

fn panda_text() -> String {
    std::fs::read_to_string(model("panda-like.urdf")).unwrap()
}

#[test]
fn a_moving_joint_neither_controlled_nor_locked_is_refused_by_name() {
    let arm: Vec<String> = (1..=7).map(|k| format!("panda_joint{k}")).collect();
    let e = err(
        &panda_text(),
        &ArmOptions {
            joints: Some(arm),
            ..Default::default()
        },
    );
    assert!(e.starts_with("t.urdf:"), "{e}");
    assert!(
        e.contains("joint `panda_finger_joint1` (prismatic, child `panda_leftfinger`) would move: control it"),
        "{e}"
    );
    // Without a list the deepest path runs through the first finger: the second is refused.
    let e = err(&panda_text(), &ArmOptions::default());
    assert!(
        e.contains("`panda_finger_joint2`") && e.contains("would move"),
        "{e}"
    );
}

#[test]
fn a_branch_is_refused_naming_the_joint_off_the_path() {
    let e = err(
        &panda_text(),
        &ArmOptions {
            joints: Some(vec![
                "panda_joint1".into(),
                "panda_finger_joint1".into(),
                "panda_finger_joint2".into(),
            ]),
            ..Default::default()
        },
    );
    assert!(e.starts_with("t.urdf:"), "{e}");
    assert!(
        e.contains("<joint name=\"panda_finger_joint2\">: is not on the path from the root `panda_link0` through `panda_finger_joint1` (a branch)"),
        "{e}"
    );
    let e = err(
        &panda_text(),
        &ArmOptions {
            joints: Some(vec!["panda_joint2".into(), "panda_joint1".into()]),
            ..Default::default()
        },
    );
    assert!(
        e.contains("panda_joint2") && e.contains("base to tip"),
        "{e}"
    );
}

#[test]
fn an_effort_of_zero_or_none_is_refused_naming_the_joint() {
    let two = std::fs::read_to_string(model("two-link-arm.urdf")).unwrap();
    let zero = two.replace("effort=\"50\"", "effort=\"0\"");
    let e = err(&zero, &ArmOptions::default());
    assert!(e.starts_with("t.urdf:"), "{e}");
    assert!(
        e.contains("<joint name=\"elbow\">/<limit>: effort = 0: the input is clamped"),
        "{e}"
    );
    let none = two.replace(" effort=\"50\"", "");
    let e = err(&none, &ArmOptions::default());
    assert!(
        e.contains("<joint name=\"elbow\">/<limit>: effort missing"),
        "{e}"
    );
    let start = two.find("<limit lower=\"-2.8\"").unwrap();
    let end = start + two[start..].find("/>").unwrap() + 2;
    let no_limit = format!("{}{}", &two[..start], &two[end..]);
    let e = err(&no_limit, &ArmOptions::default());
    assert!(e.contains("<joint name=\"elbow\">/<limit>: missing"), "{e}");
}

#[test]
fn a_joint_or_link_that_does_not_exist_is_refused_with_the_nearest_name() {
    let two = std::fs::read_to_string(model("two-link-arm.urdf")).unwrap();
    let e = err(
        &two,
        &ArmOptions {
            joints: Some(vec!["shoulder".into(), "elbw".into()]),
            ..Default::default()
        },
    );
    assert!(e.starts_with("t.urdf:"), "{e}");
    assert!(
        e.contains("<joint name=\"elbw\">: no such joint (did you mean `elbow`?)"),
        "{e}"
    );
    let e = err(
        &two,
        &ArmOptions {
            locked: vec![("shouldr".into(), 0.0)],
            ..Default::default()
        },
    );
    assert!(e.contains("did you mean `shoulder`?"), "{e}");
    let e = err(
        &two,
        &ArmOptions {
            tip: Some("forarm".into()),
            ..Default::default()
        },
    );
    assert!(
        e.contains("<link name=\"forarm\">: no such link (did you mean `forearm`?)"),
        "{e}"
    );
    // A locked position outside the joint's limits.
    let e = err(
        &two,
        &ArmOptions {
            locked: vec![("elbow".into(), 3.0)],
            ..Default::default()
        },
    );
    assert!(
        e.contains("<joint name=\"elbow\">: position 3 is outside"),
        "{e}"
    );
}

#[test]
fn the_tip_ends_the_chain() {
    // With the elbow locked the chain is the shoulder alone; with the tip at the upper arm the
    // elbow is below the tip and must still be locked or controlled.
    let two = std::fs::read_to_string(model("two-link-arm.urdf")).unwrap();
    let opts = ArmOptions {
        tip: Some("upper_arm".into()),
        locked: vec![("elbow".into(), 0.5)],
        ..Default::default()
    };
    let (spec, _) = parse(&two, &opts).unwrap();
    assert_eq!(spec.dof(), 1);
    let e = err(
        &two,
        &ArmOptions {
            tip: Some("upper_arm".into()),
            ..Default::default()
        },
    );
    assert!(e.contains("`elbow`") && e.contains("would move"), "{e}");
}

/// A mesh is looked up as ROS tools do; one found keeps its path, one missing is warned and
/// drawn as the link's collision primitive.
#[test]
fn meshes_are_resolved_against_the_package_and_warned_when_missing() {
    let dir = tempfile::tempdir().unwrap();
    let pkg = dir.path().join("my_arm");
    std::fs::create_dir_all(pkg.join("urdf")).unwrap();
    std::fs::create_dir_all(pkg.join("meshes")).unwrap();
    std::fs::write(pkg.join("meshes/link1.stl"), "solid x\nendsolid x\n").unwrap();
    let urdf = pkg.join("urdf/arm.urdf");
    let text = r#"<robot name="m">
  <link name="base"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit effort="5" velocity="1"/></joint>
  <link name="l1"><inertial><mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><geometry><mesh filename="package://my_arm/meshes/link1.stl"/></geometry></visual>
    <visual><geometry><mesh filename="package://my_arm/meshes/gone.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.05" length="0.2"/></geometry></collision>
  </link>
</robot>"#;
    std::fs::write(&urdf, text).unwrap();
    let (spec, warnings) = load_arm(&urdf, &ArmOptions::default()).unwrap();
    assert_eq!(spec.joints[0].limits, None);
    let v = &spec.visuals;
    assert_eq!(v.len(), 2);
    assert_eq!(v[0].body, 1);
    assert_eq!(
        v[0].mesh.as_deref().map(Path::new),
        Some(pkg.join("meshes/link1.stl").as_path())
    );
    let bound = Geometry::Cylinder {
        radius_m: 0.05,
        length_m: 0.2,
    };
    assert_eq!((v[0].geometry, v[0].origin.xyz), (bound, [0.0, 0.0, 0.1]));
    assert_eq!(
        v[1].mesh.as_deref(),
        Some("package://my_arm/meshes/gone.dae")
    );
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].contains("mesh `package://my_arm/meshes/gone.dae` not found")
            && warnings[0].contains("drawn as the link's collision primitive"),
        "{warnings:?}"
    );
}

/// A massless link between two joints (a two-axis wrist written as two joints) is a body of
/// mass 0; a joint that carries no mass at all is refused.
#[test]
fn a_massless_link_between_joints_is_allowed_but_a_joint_carrying_nothing_is_not() {
    let text = r#"<robot name="wrist">
  <link name="base"/>
  <joint name="pitch" type="revolute"><parent link="base"/><child link="mid"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="5" velocity="1"/></joint>
  <link name="mid"/>
  <joint name="roll" type="revolute"><origin xyz="0 0 0.05"/><parent link="mid"/><child link="tool"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint>
  <link name="tool"><inertial><origin xyz="0.02 0 0.1"/><mass value="0.5"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0005"/></inertial></link>
</robot>"#;
    let (spec, _) = parse(text, &ArmOptions::default()).unwrap();
    assert_eq!(spec.dof(), 2);
    assert_eq!(spec.chain_joints[0].mass, 0.0);
    let empty = text
        .replace(r#"<mass value="0.5"/>"#, r#"<mass value="0"/>"#)
        .replace(
            r#"ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0005""#,
            r#"ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0""#,
        );
    let e = err(&empty, &ArmOptions::default());
    assert!(
        e.contains("<joint name=\"pitch\">: moves nothing: the links it carries (from `mid` on)"),
        "{e}"
    );
}

/// A mesh with neither a primitive collision nor a scale is drawn as a box with its link's mass
/// and inertia, kept small where the inertia is a placeholder (0.3 kg·m² on 10 g).
#[test]
fn a_mesh_without_a_bound_is_a_small_inertia_box() {
    let text = r#"<robot name="m">
  <link name="base"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit effort="5" velocity="1"/></joint>
  <link name="l1"><inertial><origin xyz="0 0 0.05"/><mass value="2.0"/>
      <inertia ixx="0.0027333333" ixy="0" ixz="0" iyy="0.0027333333" iyz="0" izz="0.0021333333"/></inertial>
    <visual><geometry><mesh filename="meshes/l1.dae"/></geometry></visual></link>
  <joint name="f" type="fixed"><parent link="l1"/><child link="finger"/></joint>
  <link name="finger"><inertial><mass value="0.01"/>
      <inertia ixx="0.3" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.3"/></inertial>
    <visual><geometry><mesh filename="meshes/finger.dae" scale="0.01 0.02 0.03"/></geometry></visual>
    <visual><geometry><mesh filename="meshes/finger.dae"/></geometry></visual></link>
</robot>"#;
    let (spec, warnings) = parse(text, &ArmOptions::default()).unwrap();
    let v = &spec.visuals;
    // A solid box of 2 kg with these inertias is 0.08 × 0.08 × 0.1 m, at the centre of mass.
    let Geometry::Box(s) = v[0].geometry else {
        panic!("{v:?}")
    };
    for (got, want) in s.iter().zip([0.08, 0.08, 0.1]) {
        assert!((got - want).abs() < 1e-4, "{s:?}");
    }
    assert_eq!(v[0].origin.xyz, [0.0, 0.0, 0.05]);
    assert_eq!(v[1].geometry, Geometry::Box([0.01, 0.02, 0.03]));
    assert_eq!(v[2].geometry, Geometry::Box([MAX_BOX_M; 3]));
    assert_eq!(warnings.len(), 3, "{warnings:?}");
    assert!(
        warnings.iter().all(|w| w.contains("not found")),
        "{warnings:?}"
    );
}

/// A finger that mimics a locked finger is held where the mimic puts it, as published Panda
/// files write the second finger.
#[test]
fn a_joint_mimicking_a_locked_joint_is_held_with_it() {
    let text = panda_text().replace(
        "<child link=\"panda_rightfinger\"/>",
        "<child link=\"panda_rightfinger\"/>\n    <mimic joint=\"panda_finger_joint1\"/>",
    );
    let one = ArmOptions {
        locked: vec![("panda_finger_joint1".into(), 0.03)],
        ..Default::default()
    };
    let (a, _) = parse(&text, &one).unwrap();
    let both = ArmOptions {
        locked: vec![
            ("panda_finger_joint1".into(), 0.03),
            ("panda_finger_joint2".into(), 0.03),
        ],
        ..Default::default()
    };
    let (b, _) = parse(&text, &both).unwrap();
    assert_eq!(a.dof(), 7);
    assert_eq!(a.chain_joints, b.chain_joints);
    // Without the lead locked the mimic would move: refused.
    let e = err(
        &text,
        &ArmOptions {
            joints: Some((1..=7).map(|k| format!("panda_joint{k}")).collect()),
            ..Default::default()
        },
    );
    assert!(e.contains("would move"), "{e}");
}

/// A moving link's inertia that no rigid body has is told by name and line: one that breaks
/// the triangle inequality, one with a negative principal moment; a physical one (the shipped
/// file's) is not.
#[test]
fn an_unphysical_link_inertia_is_warned_of_by_name() {
    let two = std::fs::read_to_string(model("two-link-arm.urdf")).unwrap();
    let good = r#"ixx="0.000213333" ixy="0" ixz="0" iyy="0.010773333" iyz="0" izz="0.010773333""#;
    assert!(two.contains(good));
    let (_, w) = parse(&two, &ArmOptions::default()).unwrap();
    assert!(w.is_empty(), "{w:?}");
    for (bad, says) in [
        (
            r#"ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.01""#,
            "triangle inequality",
        ),
        (
            r#"ixx="0.01" ixy="0.02" ixz="0" iyy="0.01" iyz="0" izz="0.01""#,
            "not positive semi-definite",
        ),
    ] {
        let (spec, w) = parse(&two.replace(good, bad), &ArmOptions::default()).unwrap();
        assert_eq!(spec.dof(), 2);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].starts_with("t.urdf:")
                && w[0].contains("<link name=\"forearm\">")
                && w[0].contains(says),
            "{}",
            w[0]
        );
    }
}
