//! A serial chain of 1 to 7 revolute joints with arbitrary origins and axes: the one kinematic
//! description the dynamics work on, whatever it was read from (a URDF, [`crate::urdf`], or a
//! DH table, [`crate::dh`]).
//!
//! Conventions are URDF's. Joint i's frame sits at `origin` (rotation and translation) in the
//! frame of link i-1 (the base for joint 1), and link i is attached to joint i's frame turned by
//! q_i about `axis`. Link i's inertial parameters are in joint i's frame. The tip (flange) frame,
//! where a payload is attached, is fixed in the last link's frame.
//!
//! Joints past `n` are padding so that every joint-space vector stays 7 wide and on the stack:
//! each is a unit inertia decoupled from the chain (M = I, g = 0, C = 0 on its row and column),
//! which keeps M invertible; nothing ever drives it, so it stays at rest.
//!
//! ```
//! use frictiond_model::chain::{Chain, ChainJoint};
//! use frictiond_model::inertial::Inertial;
//! use nalgebra::{Matrix3, Vector3};
//! let link = Inertial::from_elements(1.0, [0.0, 0.0, 0.25], [0.01, 0.01, 0.002, 0.0, 0.0, 0.0]);
//! let shoulder = ChainJoint::new(Matrix3::identity(), Vector3::zeros(), Vector3::z(), link);
//! let elbow = ChainJoint::new(Matrix3::identity(), Vector3::new(0.0, 0.0, 0.5), Vector3::y(), link);
//! let chain = Chain::new(&[shoulder, elbow], Matrix3::identity(), Vector3::new(0.0, 0.0, 0.5)).unwrap();
//! assert_eq!(chain.n(), 2);
//! assert_eq!(chain.total_mass(), 2.0);
//! ```

use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::inertial::{Inertial, InertialError};
use crate::vector::N;

/// One revolute joint and the link it moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainJoint {
    /// Orientation of the joint frame at q = 0 in the parent link's frame.
    pub origin_rot: Matrix3<f64>,
    /// Origin of the joint frame in the parent link's frame \[m\].
    pub origin_xyz: Vector3<f64>,
    /// Unit axis of rotation in the joint frame.
    pub axis: Vector3<f64>,
    /// The link this joint moves, with everything rigidly attached to it, in the joint frame.
    pub body: Inertial,
}

impl ChainJoint {
    /// A joint from its origin, axis (normalised here) and link.
    pub fn new(
        origin_rot: Matrix3<f64>,
        origin_xyz: Vector3<f64>,
        axis: Vector3<f64>,
        body: Inertial,
    ) -> Self {
        Self {
            origin_rot,
            origin_xyz,
            axis: axis / axis.norm(),
            body,
        }
    }

    /// The padding joint past `n`: no origin offset, axis z, no body.
    pub const PADDING: Self = Self {
        origin_rot: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        origin_xyz: Vector3::new(0.0, 0.0, 0.0),
        axis: Vector3::new(0.0, 0.0, 1.0),
        body: Inertial::ZERO,
    };
}

/// URDF's `rpy`: fixed-axis roll about x, then pitch about y, then yaw about z, R = Rz Ry Rx.
pub fn rpy(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    Rotation3::from_euler_angles(roll, pitch, yaw).into_inner()
}

/// Why joints do not make a chain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ChainError {
    /// Fewer than 1 or more than 7 joints.
    #[error("a chain has 1 to {N} revolute joints, got {0}")]
    JointCount(usize),
    /// An origin, axis or the tip frame is not finite, an axis is zero, or a rotation is not one.
    #[error("joint {joint}: {rule}")]
    Geometry {
        /// 1-based joint (0 for the tip frame).
        joint: usize,
        /// The rule broken.
        rule: &'static str,
    },
    /// A link's inertial parameters are not physical.
    #[error("joint {joint}'s link: {source}")]
    Body {
        /// 1-based joint.
        joint: usize,
        /// The rule broken.
        source: InertialError,
    },
}

/// A checked chain of `n` joints, padded to 7.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chain {
    joints: [ChainJoint; N],
    n: usize,
    tip_rot: Matrix3<f64>,
    tip_xyz: Vector3<f64>,
}

fn is_rotation(r: &Matrix3<f64>) -> bool {
    r.iter().all(|v| v.is_finite())
        && (r.transpose() * r - Matrix3::identity()).norm() < 1e-9
        && (r.determinant() - 1.0).abs() < 1e-9
}

impl Chain {
    /// The chain of `joints` (base to tip) with the tip frame at `tip_rot`, `tip_xyz` in the
    /// last link's frame.
    pub fn new(
        joints: &[ChainJoint],
        tip_rot: Matrix3<f64>,
        tip_xyz: Vector3<f64>,
    ) -> Result<Self, ChainError> {
        let n = joints.len();
        if !(1..=N).contains(&n) {
            return Err(ChainError::JointCount(n));
        }
        let geometry = |joint, rule| ChainError::Geometry { joint, rule };
        for (i, j) in joints.iter().enumerate() {
            if !is_rotation(&j.origin_rot) {
                return Err(geometry(
                    i + 1,
                    "the origin's rotation must be a finite rotation",
                ));
            }
            if !j.origin_xyz.iter().all(|v| v.is_finite()) {
                return Err(geometry(i + 1, "the origin's xyz must be finite"));
            }
            if !j.axis.iter().all(|v| v.is_finite()) || (j.axis.norm() - 1.0).abs() > 1e-9 {
                return Err(geometry(i + 1, "the axis must be a finite non-zero vector"));
            }
            j.body.physical().map_err(|source| ChainError::Body {
                joint: i + 1,
                source,
            })?;
        }
        if !is_rotation(&tip_rot) || !tip_xyz.iter().all(|v| v.is_finite()) {
            return Err(geometry(
                0,
                "the tip frame must be a finite rotation and origin",
            ));
        }
        let mut padded = [ChainJoint::PADDING; N];
        padded[..n].copy_from_slice(joints);
        Ok(Self {
            joints: padded,
            n,
            tip_rot,
            tip_xyz,
        })
    }

    /// Number of joints, 1 to 7.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The joints, base to tip; entries from `n` on are [`ChainJoint::PADDING`].
    pub fn joints(&self) -> &[ChainJoint; N] {
        &self.joints
    }

    /// Orientation and origin \[m\] of the tip frame in the last link's frame.
    pub fn tip(&self) -> (Matrix3<f64>, Vector3<f64>) {
        (self.tip_rot, self.tip_xyz)
    }

    /// Sum of the link masses \[kg\].
    pub fn total_mass(&self) -> f64 {
        self.joints[..self.n].iter().map(|j| j.body.mass).sum()
    }

    /// The same chain with `payload` (in the tip frame) rigidly added to the last link.
    pub fn with_payload(&self, payload: &Inertial) -> Self {
        let mut out = *self;
        let last = &mut out.joints[self.n - 1];
        last.body = last
            .body
            .merge(&payload.transformed(&self.tip_rot, &self.tip_xyz));
        out
    }
}
