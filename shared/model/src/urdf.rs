//! A URDF robot as a [`Chain`]: the serial chain from a base link to a tip link.
//!
//! Parsing is urdf-rs's; this module picks the chain and checks it. On the path from base to
//! tip every moving joint must be `revolute` (or `continuous`, a revolute joint without
//! limits); any other type there is refused by name. Fixed joints merge their child into the
//! moving body before them. Everything else below the base (a gripper's fingers past the tip,
//! a side branch) is merged at its zero position into the body it hangs on, as Pinocchio's
//! reduced models do. Links above the base, or fixed to it, do not move and do not count.
//! A moving body with no mass and no inertia (a link on the chain without `<inertial>` and with
//! nothing massive fixed to it) is refused: its dynamics would be undefined.
//!
//! ```
//! let urdf = r#"<robot name="pendulum">
//!   <link name="base"/>
//!   <link name="arm"><inertial><mass value="2"/><origin xyz="0 0 -0.5"/>
//!     <inertia ixx="0.1" iyy="0.1" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
//!   <joint name="swing" type="revolute"><parent link="base"/><child link="arm"/>
//!     <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="20" velocity="3"/></joint>
//! </robot>"#;
//! let robot = frictiond_model::urdf::parse(urdf, "base", "arm").unwrap();
//! assert_eq!(robot.joints[0].name, "swing");
//! assert_eq!(robot.chain.n(), 1);
//! assert_eq!(robot.joints[0].effort, Some(20.0));
//! ```

use std::collections::HashMap;

use nalgebra::{Matrix3, Vector3};

use crate::chain::{rpy, Chain, ChainError, ChainJoint};
use crate::inertial::{Inertial, InertialError};
use crate::vector::N;

/// A joint of the chain as the URDF names and limits it (a limit of 0 counts as none).
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfJoint {
    /// The joint's `name`.
    pub name: String,
    /// `limit lower` and `upper` [rad]; `None` for a continuous joint.
    pub position: Option<(f64, f64)>,
    /// `limit effort` \[Nm\].
    pub effort: Option<f64>,
    /// `limit velocity` [rad/s].
    pub velocity: Option<f64>,
}

/// The chain read from a URDF, with what the summary tells about it.
#[derive(Debug, Clone)]
pub struct UrdfRobot {
    /// The robot's `name`.
    pub name: String,
    /// The dynamics' chain.
    pub chain: Chain,
    /// Its joints, base to tip.
    pub joints: Vec<UrdfJoint>,
    /// Links merged into a moving body other than their own (fixed or locked), by name.
    pub merged: Vec<String>,
}

/// Why a URDF gives no chain. Every variant names the element and the rule.
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    /// The file could not be read.
    #[error("cannot read: {0}")]
    Read(#[from] std::io::Error),
    /// Not URDF (XML or schema), as urdf-rs reports it.
    #[error("not a valid URDF: {0}")]
    Parse(String),
    /// The base or the tip link is not in the file.
    #[error("<link name=\"{name}\"> not found (the {role} link; the file has: {known})")]
    LinkNotFound {
        /// `base` or `tip`.
        role: &'static str,
        /// The name asked for.
        name: String,
        /// The links the file has.
        known: String,
    },
    /// The tip is not below the base.
    #[error("<link name=\"{tip}\"> is not below <link name=\"{base}\">: no chain joins them")]
    NotBelow {
        /// Base link.
        base: String,
        /// Tip link.
        tip: String,
    },
    /// A link is the child of two joints, or the parents go round in a circle.
    #[error("<link name=\"{link}\">: {rule} (a URDF is a tree: every link has at most one parent joint)")]
    Loop {
        /// The link.
        link: String,
        /// What was found.
        rule: String,
    },
    /// A joint on the chain is neither revolute nor continuous nor fixed.
    #[error("<joint name=\"{joint}\" type=\"{kind}\">: the chain from base to tip may hold only revolute, continuous and fixed joints")]
    JointType {
        /// The joint.
        joint: String,
        /// Its type.
        kind: String,
    },
    /// Fewer than 1 or more than 7 moving joints on the chain.
    #[error("the chain from <link name=\"{base}\"> to <link name=\"{tip}\"> has {count} revolute joints; frictiond takes 1 to {N}")]
    JointCount {
        /// Base link.
        base: String,
        /// Tip link.
        tip: String,
        /// Revolute joints found.
        count: usize,
    },
    /// A number is not finite or an axis is zero.
    #[error("<{element} name=\"{name}\">: {rule}")]
    Geometry {
        /// `joint` or `link`.
        element: &'static str,
        /// Its name.
        name: String,
        /// The rule broken.
        rule: String,
    },
    /// A link's `<inertial>` is not that of a physical body.
    #[error("<link name=\"{link}\"><inertial>: {source}")]
    Inertial {
        /// The link.
        link: String,
        /// The rule broken.
        source: InertialError,
    },
    /// A moving body has neither mass nor inertia.
    #[error("<link name=\"{link}\"> (moved by <joint name=\"{joint}\">): no <inertial>, and nothing fixed to it has mass or inertia")]
    MissingInertial {
        /// The link.
        link: String,
        /// The joint that moves it.
        joint: String,
    },
}

/// A link still to visit: its name, the moving body it belongs to (`None`: fixed to the base)
/// and its pose in that body's frame.
type Pending<'a> = (&'a str, Option<usize>, Matrix3<f64>, Vector3<f64>);

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Reads and converts `path` (see [`parse`]).
pub fn load(path: &std::path::Path, base: &str, tip: &str) -> Result<UrdfRobot, UrdfError> {
    parse(&std::fs::read_to_string(path)?, base, tip)
}

/// Converts the URDF text `text` to the chain from link `base` to link `tip`.
pub fn parse(text: &str, base: &str, tip: &str) -> Result<UrdfRobot, UrdfError> {
    let robot = urdf_rs::read_from_string(text).map_err(|e| UrdfError::Parse(e.to_string()))?;
    let links: HashMap<&str, &urdf_rs::Link> =
        robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let known = || {
        let mut names: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        names.sort_unstable();
        names.join(", ")
    };
    for (role, name) in [("base", base), ("tip", tip)] {
        if !links.contains_key(name) {
            return Err(UrdfError::LinkNotFound {
                role,
                name: name.into(),
                known: known(),
            });
        }
    }
    let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    for j in &robot.joints {
        check_joint(j)?;
        for end in [&j.parent.link, &j.child.link] {
            if !links.contains_key(end.as_str()) {
                return Err(UrdfError::Geometry {
                    element: "joint",
                    name: j.name.clone(),
                    rule: format!("names <link name=\"{end}\">, which the file does not have"),
                });
            }
        }
        if let Some(other) = parent_joint.insert(&j.child.link, j) {
            return Err(UrdfError::Loop {
                link: j.child.link.clone(),
                rule: format!(
                    "child of both <joint name=\"{}\"> and <joint name=\"{}\">",
                    other.name, j.name
                ),
            });
        }
        children.entry(&j.parent.link).or_default().push(j);
    }
    // The path from the tip up to the base.
    let mut path: Vec<&urdf_rs::Joint> = Vec::new();
    let mut at = tip;
    while at != base {
        let Some(j) = parent_joint.get(at) else {
            return Err(UrdfError::NotBelow {
                base: base.into(),
                tip: tip.into(),
            });
        };
        if path.len() > robot.joints.len() {
            return Err(UrdfError::Loop {
                link: at.into(),
                rule: "its parent joints go round in a circle".into(),
            });
        }
        path.push(j);
        at = &j.parent.link;
    }
    path.reverse();
    let on_path: Vec<&str> = path.iter().map(|j| j.name.as_str()).collect();
    let moving: Vec<&urdf_rs::Joint> = path
        .iter()
        .copied()
        .filter(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed))
        .collect();
    for j in &moving {
        if !matches!(
            j.joint_type,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous
        ) {
            return Err(UrdfError::JointType {
                joint: j.name.clone(),
                kind: format!("{:?}", j.joint_type).to_lowercase(),
            });
        }
    }
    if !(1..=N).contains(&moving.len()) {
        return Err(UrdfError::JointCount {
            base: base.into(),
            tip: tip.into(),
            count: moving.len(),
        });
    }
    // Walk the tree below the base: each link gets its body (None: fixed to the base) and its
    // pose in that body's frame.
    let mut joints = [ChainJoint::PADDING; N];
    let mut bodies = [Inertial::ZERO; N];
    let mut merged = Vec::new();
    let mut tip_frame = (Matrix3::identity(), Vector3::zeros());
    let mut stack: Vec<Pending> = vec![(base, None, Matrix3::identity(), Vector3::zeros())];
    let mut next_body = 0;
    let mut visited = 0;
    while let Some((name, body, rot, xyz)) = stack.pop() {
        visited += 1;
        if visited > robot.links.len() {
            return Err(UrdfError::Loop {
                link: name.into(),
                rule: "reached again below the base".into(),
            });
        }
        if name == tip {
            tip_frame = (rot, xyz);
        }
        if let Some(b) = body {
            let link = links[name];
            let inertial = link_inertial(link)?;
            bodies[b] = bodies[b].merge(&inertial.transformed(&rot, &xyz));
        }
        for j in children.get(name).map(Vec::as_slice).unwrap_or_default() {
            let o_rot = rpy(j.origin.rpy[0], j.origin.rpy[1], j.origin.rpy[2]);
            let o_xyz = Vector3::from(*j.origin.xyz);
            let starts_body = on_path.contains(&j.name.as_str())
                && !matches!(j.joint_type, urdf_rs::JointType::Fixed);
            if starts_body {
                joints[next_body] = ChainJoint::new(
                    rot * o_rot,
                    rot * o_xyz + xyz,
                    Vector3::from(*j.axis.xyz),
                    Inertial::ZERO,
                );
                stack.push((
                    &j.child.link,
                    Some(next_body),
                    Matrix3::identity(),
                    Vector3::zeros(),
                ));
                next_body += 1;
            } else {
                if body.is_some() {
                    merged.push(j.child.link.clone());
                }
                stack.push((&j.child.link, body, rot * o_rot, rot * o_xyz + xyz));
            }
        }
    }
    // Depth-first order may visit branches before the path: the bodies were numbered as their
    // joints were met, and joints on one path are met in order, so numbering is base to tip.
    for (i, j) in moving.iter().enumerate() {
        if bodies[i].mass == 0.0 && bodies[i].inertia.norm() == 0.0 {
            return Err(UrdfError::MissingInertial {
                link: j.child.link.clone(),
                joint: j.name.clone(),
            });
        }
        joints[i].body = bodies[i];
    }
    let n = moving.len();
    let chain = Chain::new(&joints[..n], tip_frame.0, tip_frame.1).map_err(|e| match e {
        ChainError::Body { joint, source } => UrdfError::Inertial {
            link: moving[joint - 1].child.link.clone(),
            source,
        },
        other => UrdfError::Geometry {
            element: "joint",
            name: moving.first().map(|j| j.name.clone()).unwrap_or_default(),
            rule: other.to_string(),
        },
    })?;
    let positive = |v: f64| (v > 0.0).then_some(v);
    Ok(UrdfRobot {
        name: robot.name.clone(),
        chain,
        joints: moving
            .iter()
            .map(|j| UrdfJoint {
                name: j.name.clone(),
                position: matches!(j.joint_type, urdf_rs::JointType::Revolute)
                    .then_some((j.limit.lower, j.limit.upper)),
                effort: positive(j.limit.effort),
                velocity: positive(j.limit.velocity),
            })
            .collect(),
        merged,
    })
}

fn check_joint(j: &urdf_rs::Joint) -> Result<(), UrdfError> {
    let bad = |rule: &str| UrdfError::Geometry {
        element: "joint",
        name: j.name.clone(),
        rule: rule.into(),
    };
    if !finite(&*j.origin.xyz) || !finite(&*j.origin.rpy) {
        return Err(bad("<origin> xyz and rpy must be finite"));
    }
    let axis = Vector3::from(*j.axis.xyz);
    if !finite(&*j.axis.xyz) || axis.norm() < 1e-9 {
        return Err(bad("<axis xyz> must be a finite, non-zero vector"));
    }
    let l = &j.limit;
    if !finite(&[l.lower, l.upper, l.effort, l.velocity]) {
        return Err(bad(
            "<limit> lower, upper, effort and velocity must be finite",
        ));
    }
    Ok(())
}

/// A link's `<inertial>` moved into the link frame, checked.
fn link_inertial(link: &urdf_rs::Link) -> Result<Inertial, UrdfError> {
    let i = &link.inertial;
    let t = &i.inertia;
    let origin = &i.origin;
    let err = |source| UrdfError::Inertial {
        link: link.name.clone(),
        source,
    };
    if !finite(&*origin.xyz) || !finite(&*origin.rpy) {
        return Err(err(InertialError::NotFinite));
    }
    let body = Inertial::from_elements(
        i.mass.value,
        [0.0; 3],
        [t.ixx, t.iyy, t.izz, t.ixy, t.ixz, t.iyz],
    );
    body.physical().map_err(err)?;
    Ok(body.transformed(
        &rpy(origin.rpy[0], origin.rpy[1], origin.rpy[2]),
        &Vector3::from(*origin.xyz),
    ))
}

/// `chain` written as URDF: links `base`, `link1` ... `linkN` and `tip`, joints `joint1` ...
/// `jointN` (revolute, with `limits[i]` as effort and velocity) and the fixed `tip_joint`, every
/// number in Rust's shortest round-trip form. What [`parse`] reads back from it (base `base`,
/// tip `tip`) has the same dynamics, which lets other tools (Pinocchio, MoveIt, MuJoCo) load a
/// robot given here as a DH table.
pub fn to_urdf(name: &str, chain: &Chain, limits: &[(f64, f64)]) -> String {
    use std::fmt::Write;
    let mut out =
        format!("<?xml version=\"1.0\"?>\n<robot name=\"{name}\">\n  <link name=\"base\"/>\n");
    let pose = |rot: &Matrix3<f64>, xyz: &Vector3<f64>| {
        let (r, p, y) = nalgebra::Rotation3::from_matrix_unchecked(*rot).euler_angles();
        format!(
            "<origin xyz=\"{:?} {:?} {:?}\" rpy=\"{r:?} {p:?} {y:?}\"/>",
            xyz.x, xyz.y, xyz.z
        )
    };
    let mut parent = "base".to_string();
    for (i, j) in chain.joints()[..chain.n()].iter().enumerate() {
        let link = format!("link{}", i + 1);
        let b = &j.body;
        let [ixx, iyy, izz, ixy, ixz, iyz] = b.elements();
        let (effort, velocity) = limits.get(i).copied().unwrap_or((0.0, 0.0));
        let _ = write!(
            out,
            "  <link name=\"{link}\">\n    <inertial>\n      {}\n      <mass value=\"{:?}\"/>\n      \
             <inertia ixx=\"{ixx:?}\" iyy=\"{iyy:?}\" izz=\"{izz:?}\" ixy=\"{ixy:?}\" ixz=\"{ixz:?}\" iyz=\"{iyz:?}\"/>\n    \
             </inertial>\n  </link>\n  <joint name=\"joint{}\" type=\"continuous\">\n    <parent link=\"{parent}\"/>\n    \
             <child link=\"{link}\"/>\n    {}\n    <axis xyz=\"{:?} {:?} {:?}\"/>\n    \
             <limit effort=\"{effort:?}\" velocity=\"{velocity:?}\"/>\n  </joint>\n",
            pose(&Matrix3::identity(), &b.com),
            b.mass,
            i + 1,
            pose(&j.origin_rot, &j.origin_xyz),
            j.axis.x,
            j.axis.y,
            j.axis.z,
        );
        parent = link;
    }
    let (tip_rot, tip_xyz) = chain.tip();
    let _ = write!(
        out,
        "  <link name=\"tip\"/>\n  <joint name=\"tip_joint\" type=\"fixed\">\n    <parent link=\"{parent}\"/>\n    \
         <child link=\"tip\"/>\n    {}\n  </joint>\n</robot>\n",
        pose(&tip_rot, &tip_xyz)
    );
    out
}
