//! The link tree, built once from urdf-rs's flat lists: each link's parent joint and child
//! joints, the root, and the closures over fixed (or locked) joints that make the base and the
//! carriage.

use std::collections::{HashMap, HashSet};

use super::context::Context;
use super::error::UrdfError;
use super::frame::{Frame, pose};

/// A link and its pose in the frame of the closure's first link (`None`: it is that link).
pub(super) type Placed = (String, Option<Frame>);

/// The links of a robot as one tree (checked: one parent per link, one root, every link
/// reached from it).
pub(super) struct LinkTree<'r> {
    robot: &'r urdf_rs::Robot,
    /// The joint each link hangs from, by the link's name (the root has none).
    parent: HashMap<&'r str, &'r urdf_rs::Joint>,
    /// Each link's child joints in file order, by the link's name.
    children: HashMap<&'r str, Vec<&'r urdf_rs::Joint>>,
    root: &'r str,
}

impl<'r> LinkTree<'r> {
    /// The tree of `robot`, whose link names are unique and whose joints name existing links.
    pub(super) fn new(robot: &'r urdf_rs::Robot, cx: &Context<'_>) -> Result<Self, UrdfError> {
        let mut parent: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
        let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        for jt in &robot.joints {
            if let Some(first) = parent.insert(jt.child.link.as_str(), jt) {
                return Err(cx.invalid(
                    format!("<joint name=\"{}\">", jt.name),
                    format!(
                        "link `{}` is already the child of joint `{}`: the links must form a tree",
                        jt.child.link, first.name
                    ),
                ));
            }
            children
                .entry(jt.parent.link.as_str())
                .or_default()
                .push(jt);
        }
        let roots: Vec<&str> = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|n| !parent.contains_key(n))
            .collect();
        let root = match roots.as_slice() {
            [r] => *r,
            _ => {
                return Err(cx.invalid(
                    "<robot>".into(),
                    if roots.is_empty() {
                        "the links must form one tree; here every link has a parent, so the \
                         joints close a loop (URDF describes trees: drop one joint of the loop)"
                            .to_owned()
                    } else {
                        format!(
                            "the links must form one tree; its roots are {}",
                            roots.join(", ")
                        )
                    },
                ));
            }
        };
        let tree = Self {
            robot,
            parent,
            children,
            root,
        };
        tree.check_reached(cx)?;
        Ok(tree)
    }

    /// Every link hangs from the root (one parent each and one root still allow a cycle of
    /// joints beside the tree).
    fn check_reached(&self, cx: &Context<'_>) -> Result<(), UrdfError> {
        let mut reached: HashSet<&str> = HashSet::from([self.root]);
        let mut todo = vec![self.root];
        while let Some(l) = todo.pop() {
            for c in self.children(l) {
                if reached.insert(c.child.link.as_str()) {
                    todo.push(c.child.link.as_str());
                }
            }
        }
        let lost: Vec<&str> = self
            .robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|n| !reached.contains(n))
            .collect();
        if lost.is_empty() {
            return Ok(());
        }
        Err(cx.invalid(
            "<robot>".into(),
            format!(
                "links {} do not hang from the root `{}` (a cycle of joints): the links must \
                 form a tree",
                lost.join(", "),
                self.root
            ),
        ))
    }

    /// The root link's name.
    pub(super) fn root(&self) -> &'r str {
        self.root
    }

    /// The link named `name` (every name a joint or a closure gives exists).
    pub(super) fn link(&self, name: &str) -> &'r urdf_rs::Link {
        self.robot
            .links
            .iter()
            .find(|l| l.name == name)
            .expect("checked above")
    }

    /// The joint `link` hangs from (`None` for the root).
    pub(super) fn parent_joint(&self, link: &str) -> Option<&'r urdf_rs::Joint> {
        self.parent.get(link).copied()
    }

    /// The joints whose parent is `link`, in file order.
    pub(super) fn children(&self, link: &str) -> &[&'r urdf_rs::Joint] {
        self.children.get(link).map_or(&[], Vec::as_slice)
    }

    /// The moving joints between `link` and the root that are not in `lock`, nearest first,
    /// as `` `name` (Type) ``.
    pub(super) fn moving_above(&self, link: &str, lock: &[String]) -> Vec<String> {
        let mut moving = Vec::new();
        let mut at = link;
        while let Some(pj) = self.parent.get(at) {
            if pj.joint_type != urdf_rs::JointType::Fixed && !lock.contains(&pj.name) {
                moving.push(format!("`{}` ({:?})", pj.name, pj.joint_type));
            }
            at = pj.parent.link.as_str();
        }
        moving
    }

    /// `start` and every link below it through joints `follow` accepts (asked once per joint,
    /// breadth first, in file order), each with its pose in `start`'s frame.
    pub(super) fn closure(
        &self,
        start: &str,
        mut follow: impl FnMut(&urdf_rs::Joint) -> bool,
    ) -> Vec<Placed> {
        let mut out: Vec<Placed> = vec![(start.to_owned(), None)];
        let mut k = 0;
        while k < out.len() {
            let (link, frame) = out[k].clone();
            for c in self.children(&link) {
                if follow(c) {
                    out.push((
                        c.child.link.clone(),
                        Frame::compose(frame, &pose(&c.origin)),
                    ));
                }
            }
            k += 1;
        }
        out
    }
}
