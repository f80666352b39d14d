//! Each malformed-URDF case gets one clear error naming the file and the element.

use std::path::Path;

use ngpc_testbed::plant::urdf::{UrdfError, load_slider, parse_slider};

fn shipped() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/models/slider.urdf")).unwrap()
}

fn err(text: &str) -> String {
    let e = parse_slider(text, Path::new("bad.urdf"), None).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with("bad.urdf"),
        "the message names the file: {msg}"
    );
    msg
}

fn with(from: &str, to: &str) -> String {
    let s = shipped();
    assert!(s.contains(from), "fixture has {from}");
    s.replacen(from, to, 1)
}

#[test]
fn the_shipped_urdfs_load() {
    for (f, m, c, f1) in [
        ("slider.urdf", 1.0, 5.0, 100.0),
        ("slider-plus20.urdf", 1.2, 6.0, 120.0),
    ] {
        let p = crate::common::root().join("models").join(f);
        let s = load_slider(&p, None).unwrap();
        assert_eq!(s.mass_kg, m);
        assert_eq!(s.damping_ns_m, c);
        assert_eq!(s.extension.f1_n_m, Some(f1));
        assert_eq!(s.axis, [1.0, 0.0, 0.0]);
        assert_eq!(s.joint_name, "slide");
        assert_eq!((s.lower_m, s.upper_m, s.effort_limit_n), (-0.5, 0.5, 50.0));
    }
}

#[test]
fn missing_file() {
    let e = load_slider(Path::new("no/such/file.urdf"), None).unwrap_err();
    assert!(matches!(e, UrdfError::Io { .. }));
    assert!(e.to_string().contains("no/such/file.urdf"), "{e}");
}

#[test]
fn not_xml() {
    let m = err("this is not <xml");
    assert!(m.contains("not well-formed XML"), "{m}");
}

#[test]
fn root_is_not_robot() {
    let m = err("<model name='x'/>");
    assert!(m.contains("root element must be <robot>"), "{m}");
}

#[test]
fn no_prismatic_joint() {
    let m = err(&with("type=\"prismatic\"", "type=\"fixed\""));
    assert!(m.contains("no prismatic joint"), "{m}");
}

#[test]
fn two_prismatic_joints() {
    let extra = r#"<link name="second"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="slide2" type="prismatic"><parent link="rail"/><child link="second"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <ngpc_testbed>
"#;
    let text = with("  <ngpc_testbed>\n", extra);
    let m = err(&text);
    assert!(m.contains("2 prismatic joints (slide, slide2)"), "{m}");
    // Naming one resolves it.
    assert!(parse_slider(&text, Path::new("bad.urdf"), Some("slide")).is_ok());
}

#[test]
fn named_joint_missing() {
    let e = parse_slider(&shipped(), Path::new("bad.urdf"), Some("slyde")).unwrap_err();
    assert!(
        e.to_string()
            .contains("<joint name=\"slyde\">: no such joint"),
        "{e}"
    );
}

#[test]
fn missing_parent_link() {
    let m = err(&with("<parent link=\"rail\"/>", "<parent link=\"rial\"/>"));
    assert!(
        m.contains("<joint name=\"slide\">/<parent>: link `rial` does not exist"),
        "{m}"
    );
}

#[test]
fn duplicate_link_names() {
    let m = err(&with("<link name=\"carriage\">", "<link name=\"rail\">"));
    assert!(m.contains("link names must be unique"), "{m}");
}

#[test]
fn mass_zero() {
    let m = err(&with("<mass value=\"1.0\"/>", "<mass value=\"0\"/>"));
    assert!(
        m.contains("<link name=\"carriage\">/<inertial>/<mass>: value = 0 kg"),
        "{m}"
    );
}

#[test]
fn non_finite_inertia() {
    let m = err(&with("izz=\"0.00166667\"", "izz=\"inf\""));
    assert!(m.contains("<inertia>"), "{m}");
}

#[test]
fn zero_axis() {
    let m = err(&with("<axis xyz=\"1 0 0\"/>", "<axis xyz=\"0 0 0\"/>"));
    assert!(
        m.contains("<joint name=\"slide\">/<axis>: xyz = [0.0, 0.0, 0.0]"),
        "{m}"
    );
}

#[test]
fn a_vertical_axis_is_carried_by_the_joint_with_gravity_along_it() {
    let s = parse_slider(
        &with("<axis xyz=\"1 0 0\"/>", "<axis xyz=\"0 0 1\"/>"),
        Path::new("v.urdf"),
        None,
    )
    .unwrap();
    assert_eq!(s.support, ngpc_testbed::plant::urdf::Support::Joint);
    assert_eq!(s.gravity_along_axis_m_s2(9.81), -9.81);
}

#[test]
fn non_unit_axis_is_normalised() {
    let s = parse_slider(
        &with("<axis xyz=\"1 0 0\"/>", "<axis xyz=\"0 3 0\"/>"),
        Path::new("ok.urdf"),
        None,
    )
    .unwrap();
    assert_eq!(s.axis, [0.0, 1.0, 0.0]);
}

#[test]
fn lower_above_upper_is_bullet_s_free_joint_with_a_warning() {
    let s = parse_slider(
        &with(
            "lower=\"-0.5\" upper=\"0.5\"",
            "lower=\"0.5\" upper=\"-0.5\"",
        ),
        Path::new("ok.urdf"),
        None,
    )
    .unwrap();
    assert!(!s.has_limit && s.lower_m == f64::NEG_INFINITY && s.upper_m == f64::INFINITY);
    assert!(
        s.warnings.iter().any(|w| w
            .contains("<limit> lower = 0.5 m is above upper = -0.5 m: read as no travel limit")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn a_missing_limit_is_unlimited_travel_with_a_warning() {
    let s = parse_slider(
        &with(
            "<limit lower=\"-0.5\" upper=\"0.5\" effort=\"50\" velocity=\"2\"/>",
            "",
        ),
        Path::new("l.urdf"),
        None,
    )
    .unwrap();
    assert!(!s.has_limit && s.lower_m == f64::NEG_INFINITY && s.upper_m == f64::INFINITY);
    assert!(
        s.warnings.iter().any(|w| w.contains("no <limit>")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn zero_effort() {
    let m = err(&with("effort=\"50\"", "effort=\"0\""));
    assert!(m.contains("effort = 0 N"), "{m}");
}

#[test]
fn negative_damping() {
    let m = err(&with(
        "<dynamics damping=\"5\"/>",
        "<dynamics damping=\"-5\"/>",
    ));
    assert!(m.contains("<dynamics>: damping = -5"), "{m}");
}

#[test]
fn a_mesh_contact_surface_is_refused_with_a_primitive_suggested() {
    let text = with(
        "<collision>\n      <geometry><box size=\"0.1 0.1 0.05\"/></geometry>",
        "<collision>\n      <geometry><mesh filename=\"package://cart/cart.stl\"/></geometry>",
    );
    // Its only collision a mesh, the carriage has no contact surface: the joint carries it and
    // the mesh is left out, warned (issue 29).
    let s = parse_slider(&text, Path::new("bad.urdf"), None).unwrap();
    assert_eq!(s.support, ngpc_testbed::plant::urdf::Support::Joint);
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("package://cart/cart.stl") && w.contains("left out")),
        "{:?}",
        s.warnings
    );
    // Asked to rest on the rail, the mesh would be the contact surface: refused.
    let m = ngpc_testbed::plant::urdf::parse_slider_with(
        &text,
        Path::new("bad.urdf"),
        &ngpc_testbed::plant::urdf::SliderOptions {
            support: Some(ngpc_testbed::plant::urdf::Support::Contact),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        m.contains(
            "<link name=\"carriage\">/<collision>: a <mesh filename=\"package://cart/cart.stl\">"
        ) && m.contains("<box>, <cylinder> or <sphere>"),
        "{m}"
    );
}

#[test]
fn a_carriage_without_collision_is_carried_by_its_joint() {
    let s = parse_slider(
        &with(
            "<collision>\n      <geometry><box size=\"0.1 0.1 0.05\"/></geometry>\n    </collision>",
            "",
        ),
        Path::new("c.urdf"),
        None,
    )
    .unwrap();
    assert_eq!(s.support, ngpc_testbed::plant::urdf::Support::Joint);
    // Asking for a contact names what is missing.
    let m = ngpc_testbed::plant::urdf::parse_slider_with(
        &with(
            "<collision>\n      <geometry><box size=\"0.1 0.1 0.05\"/></geometry>\n    </collision>",
            "",
        ),
        Path::new("c.urdf"),
        &ngpc_testbed::plant::urdf::SliderOptions {
            support: Some(ngpc_testbed::plant::urdf::Support::Contact),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        m.contains("<link name=\"carriage\">/<collision>: missing"),
        "{m}"
    );
}

#[test]
fn unknown_extension_element() {
    let m = err(&with(
        "<coulomb_friction level=\"0.2\"/>",
        "<colomb_friction level=\"0.2\"/>",
    ));
    assert!(
        m.contains("unknown element <colomb_friction> inside <ngpc_testbed>"),
        "{m}"
    );
    assert!(
        m.contains("<coulomb_friction>"),
        "lists what is allowed: {m}"
    );
    assert!(m.starts_with("bad.urdf:"), "names the line: {m}");
}

#[test]
fn misspelt_extension_block() {
    let m = err(&with("  <ngpc_testbed>\n", "  <ngpc_testbd>\n").replacen(
        "</ngpc_testbed>",
        "</ngpc_testbd>",
        1,
    ));
    assert!(
        m.contains("unknown element <ngpc_testbd> inside <robot>"),
        "{m}"
    );
}

#[test]
fn unknown_extension_attribute() {
    let m = err(&with("f3=\"500000\"", "f5=\"500000\""));
    assert!(
        m.contains("unknown attribute `f5` on <cubic_spring>: allowed are joint, f1, f3"),
        "{m}"
    );
}

#[test]
fn extension_value_not_a_number() {
    let m = err(&with("level=\"0.2\"", "level=\"lots\""));
    assert!(m.contains("level = \"lots\" is not a number"), "{m}");
}

#[test]
fn extension_names_another_joint() {
    let m = err(&with(
        "<actuator joint=\"slide\"",
        "<actuator joint=\"elbow\"",
    ));
    assert!(
        m.contains("joint = \"elbow\" but the slider joint is `slide`"),
        "{m}"
    );
}

#[test]
fn misspelt_joint_child() {
    let m = err(&with(
        "<dynamics damping=\"5\"/>",
        "<dynamic damping=\"5\"/>",
    ));
    assert!(
        m.contains("unknown element <dynamic> inside <joint>"),
        "{m}"
    );
}

#[test]
fn an_effort_beyond_what_the_engine_can_integrate_is_refused() {
    // With 1e300 N the engine integrated nothing and left the carriage at 0 with exit 0.
    let m = err(&with("effort=\"50\"", "effort=\"1e300\""));
    assert!(
        m.contains("effort = 1e300 N") && m.contains("<= 1e6 N"),
        "{m}"
    );
}

#[test]
fn a_typo_in_an_attribute_or_a_nested_element_of_urdf_s_own_is_an_error_with_its_line() {
    // A near miss of a missing required attribute loses a value: an error.
    let m = err(&with("effort=\"50\"", "efort=\"50\""));
    assert!(
        m.contains(
            "<limit> attribute `efort`: not an attribute of <limit>, and `effort` is missing"
        ),
        "{m}"
    );
    assert!(m.starts_with("bad.urdf:"), "{m}");
    // Of an optional one (urdfdom reads `upper` as 0 then): a warning that names the line and
    // the attribute it may have meant.
    let s = parse_slider(
        &with(
            "<limit lower=\"-0.5\" upper=\"0.5\"",
            "<limit lower=\"-0.5\" uppr=\"0.5\"",
        ),
        Path::new("w.urdf"),
        None,
    )
    .unwrap();
    assert!(
        s.warnings.iter().any(|w| w.starts_with("w.urdf:")
            && w.contains("attribute `uppr`")
            && w.contains("did you mean `upper`")),
        "{:?}",
        s.warnings
    );
    let m = err(&with(
        "<origin xyz=\"0 0 0\"/>\n      <mass",
        "<orgin xyz=\"0 0 0\"/>\n      <mass",
    ));
    assert!(
        m.contains("unknown element <orgin> inside <inertial>"),
        "{m}"
    );
}

#[test]
fn links_that_do_not_form_a_tree_are_refused_not_walked_forever() {
    // A second parent for the carriage.
    let m = err(&with(
        "</robot>",
        "<link name=\"extra\"/><joint name=\"again\" type=\"fixed\"><parent link=\"extra\"/><child link=\"carriage\"/></joint></robot>",
    ));
    assert!(m.contains("already the child of joint `slide`"), "{m}");
    // A cycle of joints beside the root.
    let m = err(&with(
        "</robot>",
        "<link name=\"a\"/><link name=\"b\"/><joint name=\"ab\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint><joint name=\"ba\" type=\"fixed\"><parent link=\"b\"/><child link=\"a\"/></joint></robot>",
    ));
    assert!(
        m.contains("do not hang from the root") || m.contains("form one tree"),
        "{m}"
    );
}
