//! URDF's elements read into urdf-rs's types, from the checked XML: each reader checks its
//! element's attributes and children first (`Doc::attrs`, `Doc::children`), so the values it
//! parses are well formed, and what it defaults is warned.

use super::error::UrdfError;
use super::joint::MAX_EFFORT_N;
use super::xml::{Doc, XmlFacts};

type Node<'a, 'i> = roxmltree::Node<'a, 'i>;

/// The child of `kids` named `name` (each is there at most once: `Doc::children` checks it).
fn child<'a, 'i>(kids: &[Node<'a, 'i>], name: &str) -> Option<Node<'a, 'i>> {
    kids.iter().copied().find(|k| k.tag_name().name() == name)
}

/// The numbers of `n`'s attribute `attr` (checked well formed), if given.
fn numbers<const N: usize>(n: Node, attr: &str) -> Option<[f64; N]> {
    let v: Vec<f64> = n
        .attribute(attr)?
        .split_whitespace()
        .filter_map(|s| s.parse().ok())
        .collect();
    v.try_into().ok()
}

/// The number of `n`'s attribute `attr`, if given.
fn number(n: Node, attr: &str) -> Option<f64> {
    numbers::<1>(n, attr).map(|[v]| v)
}

/// Roll, pitch, yaw of the quaternion `(x, y, z, w)`, as urdfdom's `Rotation::getRPY` (and
/// urdf-rs) compute them.
fn quaternion_to_rpy([x, y, z, w]: [f64; 4]) -> [f64; 3] {
    let norm = (x * x + y * y + z * z + w * w).sqrt();
    let [x, y, z, w] = if norm > 0.0 {
        [x / norm, y / norm, z / norm, w / norm]
    } else {
        [0.0, 0.0, 0.0, 1.0]
    };
    let sin_pitch = -2.0 * (x * z - w * y);
    if sin_pitch <= -0.99999 {
        [0.0, -std::f64::consts::FRAC_PI_2, 2.0 * x.atan2(-y)]
    } else if sin_pitch >= 0.99999 {
        [0.0, std::f64::consts::FRAC_PI_2, 2.0 * (-x).atan2(y)]
    } else {
        let (sqx, sqy, sqz, sqw) = (x * x, y * y, z * z, w * w);
        [
            (2.0 * (y * z + w * x)).atan2(sqw - sqx - sqy + sqz),
            sin_pitch.asin(),
            (2.0 * (x * y + w * z)).atan2(sqw + sqx - sqy - sqz),
        ]
    }
}

impl<'a, 'i> Doc<'a, 'i> {
    /// An `<origin>` (the identity where there is none); `quat_xyzw` is read from URDF 1.1 on
    /// and ignored before, as urdfdom does.
    fn pose(
        &self,
        o: Option<Node<'a, 'i>>,
        facts: &mut XmlFacts,
    ) -> Result<urdf_rs::Pose, UrdfError> {
        let Some(o) = o else {
            return Ok(urdf_rs::Pose::default());
        };
        self.leaf(o, facts)?;
        let mut rpy = numbers::<3>(o, "rpy").unwrap_or_default();
        if let Some(q) = numbers::<4>(o, "quat_xyzw") {
            if self.version < (1, 1) {
                self.warn(o, facts, "<origin> attribute `quat_xyzw` ignored: URDF reads it from version 1.1 on (<robot version=\"1.1\">)");
            } else if o.attribute("rpy").is_some() {
                return Err(self.invalid(
                    o,
                    "<origin>".into(),
                    "both rpy and quat_xyzw are given; give one".into(),
                ));
            } else {
                rpy = quaternion_to_rpy(q);
            }
        }
        Ok(urdf_rs::Pose {
            xyz: urdf_rs::Vec3(numbers::<3>(o, "xyz").unwrap_or_default()),
            rpy: urdf_rs::Vec3(rpy),
        })
    }

    /// A `<link>`: its inertial, visuals, collisions and PyBullet's `<contact>`.
    pub(super) fn link(
        &self,
        n: Node<'a, 'i>,
        facts: &mut XmlFacts,
    ) -> Result<urdf_rs::Link, UrdfError> {
        self.attrs(n, facts)?;
        let name = n.attribute("name").unwrap_or_default().to_owned();
        let el = format!("<link name=\"{name}\">");
        let kids = self.children(n, facts)?;
        let inertial = match child(&kids, "inertial") {
            Some(i) => self.inertial(i, &el, facts)?,
            None => urdf_rs::Inertial::default(),
        };
        let mut link = urdf_rs::Link {
            name: name.clone(),
            inertial,
            visual: Vec::new(),
            collision: Vec::new(),
        };
        for k in kids {
            match k.tag_name().name() {
                "visual" => {
                    self.attrs(k, facts)?;
                    let v = self.children(k, facts)?;
                    link.visual.push(urdf_rs::Visual {
                        name: k.attribute("name").map(str::to_owned),
                        origin: self.pose(child(&v, "origin"), facts)?,
                        geometry: self.geometry(k, &v, &el, facts)?,
                        material: match child(&v, "material") {
                            Some(m) => Some(self.material(m, facts)?),
                            None => None,
                        },
                    });
                }
                "collision" => {
                    self.attrs(k, facts)?;
                    let c = self.children(k, facts)?;
                    facts
                        .collision_lines
                        .entry(name.clone())
                        .or_default()
                        .push(self.line(k));
                    link.collision.push(urdf_rs::Collision {
                        name: k.attribute("name").map(str::to_owned),
                        origin: self.pose(child(&c, "origin"), facts)?,
                        geometry: self.geometry(k, &c, &el, facts)?,
                    });
                }
                "contact" => self.contact(k, &name, facts)?,
                _ => {}
            }
        }
        Ok(link)
    }

    /// An `<inertial>`: `<mass>` required, `<inertia>` read as zero where it or any of its
    /// values is missing (with a warning).
    fn inertial(
        &self,
        n: Node<'a, 'i>,
        el: &str,
        facts: &mut XmlFacts,
    ) -> Result<urdf_rs::Inertial, UrdfError> {
        self.attrs(n, facts)?;
        let kids = self.children(n, facts)?;
        let Some(mass) = child(&kids, "mass") else {
            return Err(self.invalid(n, format!("{el}/<inertial>"), "missing <mass value=\"…\"> (URDF requires it; leave <inertial> out for a massless link)".into()));
        };
        self.leaf(mass, facts)?;
        let inertia = match child(&kids, "inertia") {
            Some(i) => {
                self.leaf(i, facts)?;
                let v = |k| number(i, k).unwrap_or(0.0);
                urdf_rs::Inertia {
                    ixx: v("ixx"),
                    ixy: v("ixy"),
                    ixz: v("ixz"),
                    iyy: v("iyy"),
                    iyz: v("iyz"),
                    izz: v("izz"),
                }
            }
            None => {
                self.warn(n, facts, format!("{el}/<inertial> has no <inertia>: read as zero, as Drake and PyBullet do (harmless for the slider, whose rotations are locked)"));
                urdf_rs::Inertia::default()
            }
        };
        Ok(urdf_rs::Inertial {
            origin: self.pose(child(&kids, "origin"), facts)?,
            mass: urdf_rs::Mass {
                value: number(mass, "value").unwrap_or(0.0),
            },
            inertia,
        })
    }

    /// The one shape of the `<geometry>` among `kids` of `owner` (a `<visual>` or `<collision>`).
    fn geometry(
        &self,
        owner: Node<'a, 'i>,
        kids: &[Node<'a, 'i>],
        el: &str,
        facts: &mut XmlFacts,
    ) -> Result<urdf_rs::Geometry, UrdfError> {
        let what = format!("{el}/<{}>", owner.tag_name().name());
        let Some(g) = child(kids, "geometry") else {
            return Err(self.invalid(owner, what, "missing <geometry> (URDF requires it)".into()));
        };
        self.attrs(g, facts)?;
        let shapes = self.children(g, facts)?;
        let [s] = shapes.as_slice() else {
            return Err(self.invalid(g, format!("{what}/<geometry>"), format!("has {} shapes: URDF needs exactly one of <box>, <cylinder>, <sphere>, <mesh>, <capsule>", shapes.len())));
        };
        self.leaf(*s, facts)?;
        let n1 = |k| number(*s, k).unwrap_or(0.0);
        Ok(match s.tag_name().name() {
            "box" => urdf_rs::Geometry::Box {
                size: urdf_rs::Vec3(numbers::<3>(*s, "size").unwrap_or_default()),
            },
            "cylinder" => urdf_rs::Geometry::Cylinder {
                radius: n1("radius"),
                length: n1("length"),
            },
            "capsule" => urdf_rs::Geometry::Capsule {
                radius: n1("radius"),
                length: n1("length"),
            },
            "sphere" => urdf_rs::Geometry::Sphere {
                radius: n1("radius"),
            },
            _ => urdf_rs::Geometry::Mesh {
                filename: s.attribute("filename").unwrap_or_default().to_owned(),
                scale: numbers::<3>(*s, "scale").map(urdf_rs::Vec3),
            },
        })
    }

    /// A `<material>` (under `<robot>` or a `<visual>`).
    pub(super) fn material(
        &self,
        n: Node<'a, 'i>,
        facts: &mut XmlFacts,
    ) -> Result<urdf_rs::Material, UrdfError> {
        self.attrs(n, facts)?;
        let kids = self.children(n, facts)?;
        for k in &kids {
            self.leaf(*k, facts)?;
        }
        Ok(urdf_rs::Material {
            name: n.attribute("name").unwrap_or_default().to_owned(),
            color: child(&kids, "color").map(|c| urdf_rs::Color {
                rgba: urdf_rs::Vec4(numbers::<4>(c, "rgba").unwrap_or_default()),
            }),
            texture: child(&kids, "texture").map(|t| urdf_rs::Texture {
                filename: t.attribute("filename").unwrap_or_default().to_owned(),
            }),
        })
    }

    /// PyBullet's `<contact>` inside `<link name>`: its `<lateral_friction value>` is read (the
    /// contact's friction coefficient), the rest warned.
    fn contact(&self, n: Node<'a, 'i>, link: &str, facts: &mut XmlFacts) -> Result<(), UrdfError> {
        self.attrs(n, facts)?;
        for k in self.children(n, facts)? {
            let name = k.tag_name().name();
            if name != "lateral_friction" {
                self.warn(k, facts, format!("<link name=\"{link}\">/<contact>/<{name}> ignored: the testbed's contact has one friction coefficient (<lateral_friction>)"));
                continue;
            }
            self.leaf(k, facts)?;
            let mu = number(k, "value").unwrap_or(0.0);
            if !(mu.is_finite() && mu >= 0.0) {
                return Err(self.invalid(
                    k,
                    format!("<link name=\"{link}\">/<contact>/<lateral_friction>"),
                    format!(
                        "value = {} must be a finite friction coefficient >= 0",
                        crate::input::Num(mu)
                    ),
                ));
            }
            facts
                .lateral_friction
                .push((link.to_owned(), mu, self.line(k)));
        }
        Ok(())
    }

    /// A `<joint>`: its kind, frames, links, axis, limits and dynamics; `<mimic>` is read,
    /// `<calibration>` and `<safety_controller>` read and warned as ignored.
    pub(super) fn joint(
        &self,
        n: Node<'a, 'i>,
        facts: &mut XmlFacts,
    ) -> Result<urdf_rs::Joint, UrdfError> {
        self.attrs(n, facts)?;
        let name = n.attribute("name").unwrap_or_default().to_owned();
        let el = format!("<joint name=\"{name}\">");
        let kids = self.children(n, facts)?;
        for k in &kids {
            if k.tag_name().name() != "origin" {
                self.leaf(*k, facts)?;
            }
        }
        let link_of = |role: &str| -> Result<urdf_rs::LinkName, UrdfError> {
            let k = child(&kids, role).ok_or_else(|| {
                self.invalid(
                    n,
                    el.clone(),
                    format!("missing <{role} link=\"…\"> (URDF requires it)"),
                )
            })?;
            Ok(urdf_rs::LinkName {
                link: k.attribute("link").unwrap_or_default().to_owned(),
            })
        };
        let joint_type = match n.attribute("type").unwrap_or_default() {
            "revolute" => urdf_rs::JointType::Revolute,
            "continuous" => urdf_rs::JointType::Continuous,
            "prismatic" => urdf_rs::JointType::Prismatic,
            "floating" => urdf_rs::JointType::Floating,
            "planar" => urdf_rs::JointType::Planar,
            "spherical" => urdf_rs::JointType::Spherical,
            _ => urdf_rs::JointType::Fixed,
        };
        let (parent, child_link) = (link_of("parent")?, link_of("child")?);
        let limit = match child(&kids, "limit") {
            Some(l) => {
                facts.joints_with_limit.insert(name.clone());
                if l.attribute("effort").is_none() {
                    facts.joints_without_effort.insert(name.clone());
                }
                let v = |k, d| number(l, k).unwrap_or(d);
                let acceleration = v("acceleration", f64::INFINITY);
                urdf_rs::JointLimit {
                    lower: v("lower", 0.0),
                    upper: v("upper", 0.0),
                    effort: v("effort", MAX_EFFORT_N),
                    velocity: v("velocity", f64::INFINITY),
                    acceleration,
                    deceleration: v("deceleration", acceleration),
                    jerk: v("jerk", f64::INFINITY),
                }
            }
            None => urdf_rs::JointLimit::default(),
        };
        for (k, what) in [
            (
                "calibration",
                "the testbed has no encoder reference to calibrate",
            ),
            (
                "safety_controller",
                "the testbed's limits are <limit>'s, not the safety controller's soft ones",
            ),
        ] {
            if let Some(c) = child(&kids, k) {
                self.warn(c, facts, format!("{el}/<{k}> read but ignored: {what}"));
            }
        }
        Ok(urdf_rs::Joint {
            name: name.clone(),
            joint_type,
            origin: self.pose(child(&kids, "origin"), facts)?,
            parent,
            child: child_link,
            axis: child(&kids, "axis").map_or_else(urdf_rs::Axis::default, |a| urdf_rs::Axis {
                xyz: urdf_rs::Vec3(numbers::<3>(a, "xyz").unwrap_or([1.0, 0.0, 0.0])),
            }),
            limit,
            calibration: child(&kids, "calibration").map(|c| urdf_rs::Calibration {
                rising: number(c, "rising"),
                falling: number(c, "falling"),
            }),
            dynamics: child(&kids, "dynamics").map(|d| urdf_rs::Dynamics {
                damping: number(d, "damping").unwrap_or(0.0),
                friction: number(d, "friction").unwrap_or(0.0),
            }),
            mimic: child(&kids, "mimic").map(|m| urdf_rs::Mimic {
                joint: m.attribute("joint").unwrap_or_default().to_owned(),
                multiplier: number(m, "multiplier"),
                offset: number(m, "offset"),
            }),
            safety_controller: child(&kids, "safety_controller").map(|s| {
                let v = |k| number(s, k).unwrap_or(0.0);
                urdf_rs::SafetyController {
                    soft_lower_limit: v("soft_lower_limit"),
                    soft_upper_limit: v("soft_upper_limit"),
                    k_position: v("k_position"),
                    k_velocity: v("k_velocity"),
                }
            }),
        })
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    /// A second formulation: where urdf-rs reads a file (no namespaces, every attribute given),
    /// it reads the same robot, field for field.
    #[test]
    fn the_robot_read_is_urdf_rs_s_reading_where_urdf_rs_reads_it() {
        let gripper = r#"<robot name="g"><material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <link name="palm"><visual><origin xyz="0 0 0.01" rpy="0.1 0 0"/><geometry><mesh filename="p.stl" scale="1 1 2"/></geometry><material name="grey"/></visual>
    <collision name="c"><geometry><cylinder radius="0.02" length="0.1"/></geometry></collision></link>
  <link name="f"><inertial><origin xyz="0 0 0.02"/><mass value="0.05"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="2e-6" iyz="0" izz="3e-6"/></inertial>
    <collision><geometry><sphere radius="0.01"/></geometry></collision></link>
  <link name="g2"><inertial><mass value="0.05"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="j" type="prismatic"><parent link="palm"/><child link="f"/><axis xyz="0 1 0"/><limit lower="-0.1" upper="0.2" effort="10" velocity="0.5"/><dynamics damping="0.5" friction="0.05"/><calibration rising="0.1"/><safety_controller soft_lower_limit="-0.05" soft_upper_limit="0.1" k_position="10" k_velocity="1"/></joint>
  <joint name="m" type="prismatic"><parent link="palm"/><child link="g2"/><limit effort="1" velocity="1"/><mimic joint="j" multiplier="-2" offset="0.1"/></joint>
</robot>"#;
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
        let mut texts = vec![gripper.to_owned()];
        for f in ["slider.urdf", "slider-plus20.urdf", "vertical-stage.urdf"] {
            texts.push(std::fs::read_to_string(format!("{root}{f}")).unwrap());
        }
        for text in texts {
            let ours = super::super::xml::check_xml(&text, Path::new("t.urdf"))
                .unwrap()
                .robot
                .unwrap();
            let theirs = urdf_rs::read_from_string(&text).unwrap();
            assert_eq!(format!("{ours:?}"), format!("{theirs:?}"));
        }
    }
}
