//! Standard (distal) Denavit-Hartenberg tables as an input: each [`Link`] becomes a
//! [`ChainJoint`] of the general chain, so a DH arm and a URDF arm run the same dynamics.
//!
//! DH frame i-1 carries joint i's axis z_{i-1}; A_i = Rot_z(q_i + theta_offset) Trans_z(d)
//! Trans_x(a) Rot_x(alpha) leads to frame i, in which link i's inertial parameters are given.
//! As a chain: joint i's frame is frame i-1 turned by theta_offset about z (its origin is
//! F_{i-1} Rot_z(theta_offset) with F = Trans_z(d) Trans_x(a) Rot_x(alpha) of the link before),
//! the axis is z, and link i's body is moved from frame i into the joint frame through F_i.
//! The tip frame is the last DH frame.
//!
//! ```
//! use frictiond_model::dh::{lwr_default_links, to_chain};
//! let chain = to_chain(&lwr_default_links()).unwrap();
//! assert_eq!(chain.n(), 7);
//! assert!((chain.total_mass() - 17.5).abs() < 1e-12);
//! ```

use core::f64::consts::FRAC_PI_2;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::chain::{Chain, ChainError, ChainJoint};
use crate::inertial::Inertial;

/// Parameters of one joint and the link it moves, standard DH.
///
/// Kinematics: the transform from frame i-1 to frame i is
/// A_i = Rot_z(q_i + theta_offset) Trans_z(d) Trans_x(a) Rot_x(alpha). Inertial parameters are
/// those of link i, expressed in frame i (the frame at the distal end of the link).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// DH link length a, along x_i \[m\].
    pub a: f64,
    /// DH link twist alpha, about x_i \[rad\].
    pub alpha: f64,
    /// DH link offset d, along z_{i-1} \[m\].
    pub d: f64,
    /// Constant added to the joint angle: theta = q + theta_offset \[rad\].
    pub theta_offset: f64,
    /// Link mass \[kg\].
    pub mass: f64,
    /// Centre of mass of the link in frame i \[m\].
    pub com: [f64; 3],
    /// Inertia tensor about the centre of mass, frame i axes, as
    /// [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] [kg m^2]. These are tensor elements (Ixy = -integral of x y dm),
    /// so the tensor is [[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]].
    pub inertia: [f64; 6],
}

impl Link {
    /// F = Trans_z(d) Trans_x(a) Rot_x(alpha): frame i in the frame joint i turns.
    fn distal(&self) -> (Matrix3<f64>, Vector3<f64>) {
        let (sa, ca) = self.alpha.sin_cos();
        (
            Matrix3::new(1.0, 0.0, 0.0, 0.0, ca, -sa, 0.0, sa, ca),
            Vector3::new(self.a, 0.0, self.d),
        )
    }
}

fn rot_z(t: f64) -> Matrix3<f64> {
    let (s, c) = t.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// The chain of a DH table (1 to 7 links).
pub fn to_chain(links: &[Link]) -> Result<Chain, ChainError> {
    if links.len() > crate::vector::N {
        return Err(ChainError::JointCount(links.len()));
    }
    let mut joints = [ChainJoint::PADDING; crate::vector::N];
    let mut before = (Matrix3::identity(), Vector3::zeros());
    for (l, j) in links.iter().zip(joints.iter_mut()) {
        let (f_rot, f_xyz) = l.distal();
        let body = Inertial::from_elements(l.mass, l.com, l.inertia);
        *j = ChainJoint {
            origin_rot: before.0 * rot_z(l.theta_offset),
            origin_xyz: before.1,
            axis: Vector3::z(),
            body: body.transformed(&f_rot, &f_xyz),
        };
        before = (f_rot, f_xyz);
    }
    Chain::new(&joints[..links.len()], before.0, before.1)
}

/// Inertia [Ixx, Iyy, Izz, 0, 0, 0] about the centre of a uniform solid cylinder of mass `m` \[kg\],
/// radius `r` \[m\] and length `l` \[m\] whose axis is frame axis `axis` (0 = x, 1 = y, 2 = z).
fn cylinder_inertia(m: f64, r: f64, l: f64, axis: usize) -> [f64; 6] {
    let along = 0.5 * m * r * r;
    let across = m * (3.0 * r * r + l * l) / 12.0;
    let mut i = [across, across, across, 0.0, 0.0, 0.0];
    i[axis] = along;
    i
}

/// Links of a KUKA LWR4+-class arm.
///
/// Public numbers: the DH table (alpha = [pi/2, -pi/2, -pi/2, pi/2, pi/2, -pi/2, 0] rad,
/// d = [0.3105, 0, 0.4, 0, 0.39, 0, 0.078] m, a = 0, no offsets: KUKA LWR4+ public description)
/// and the link masses 4, 4, 3, 2.7, 1.7, 1.8, 0.3 kg (Corke's Robotics Toolbox LWR model,
/// after Gaz, Flacco, De Luca, "Identifying the dynamic model used by the KUKA LWR: a reverse
/// engineering approach", ICRA 2014).
///
/// Derived by us, not published values: the centres of mass and the inertias. The COMs are put
/// on the link's own centre line, so with q = 0 (arm upright) every COM lies on the base z
/// axis: link 1 0.1 m below the shoulder; links 2 and 3 0.1 m above the shoulder and below the
/// elbow (the two halves of the 0.4 m upper arm); links 4 and 5 0.0975 m above the elbow and
/// below the wrist (the two halves of the 0.39 m forearm); link 6 at the wrist centre; link 7
/// 0.02 m below the flange. Inertias are those of uniform solid cylinders of the link's mass
/// along that centre line (radii 0.06, 0.06, 0.06, 0.055, 0.05, 0.05, 0.04 m; lengths 0.2, 0.2,
/// 0.2, 0.195, 0.195, 0.1, 0.04 m). Replace them with identified values for a real robot.
pub fn lwr_default_links() -> [Link; 7] {
    const ALPHA: [f64; 7] = [
        FRAC_PI_2, -FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, 0.0,
    ];
    const D: [f64; 7] = [0.3105, 0.0, 0.4, 0.0, 0.39, 0.0, 0.078];
    const MASS: [f64; 7] = [4.0, 4.0, 3.0, 2.7, 1.7, 1.8, 0.3];
    // At q = 0 the y axis of frames 1 and 5 points up, that of frame 3 down, and the z axis of
    // frames 2, 4, 6, 7 up: hence the signs.
    const COM: [[f64; 3]; 7] = [
        [0.0, -0.1, 0.0],
        [0.0, 0.0, 0.1],
        [0.0, 0.1, 0.0],
        [0.0, 0.0, 0.0975],
        [0.0, -0.0975, 0.0],
        [0.0, 0.0, 0.0],
        [0.0, 0.0, -0.02],
    ];
    // (radius [m], length [m], axis of the cylinder in the link frame)
    const CYL: [(f64, f64, usize); 7] = [
        (0.06, 0.2, 1),
        (0.06, 0.2, 2),
        (0.06, 0.2, 1),
        (0.055, 0.195, 2),
        (0.05, 0.195, 1),
        (0.05, 0.1, 2),
        (0.04, 0.04, 2),
    ];
    core::array::from_fn(|i| Link {
        a: 0.0,
        alpha: ALPHA[i],
        d: D[i],
        theta_offset: 0.0,
        mass: MASS[i],
        com: COM[i],
        inertia: cylinder_inertia(MASS[i], CYL[i].0, CYL[i].1, CYL[i].2),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Forward kinematics of the DH table itself, the textbook way, against the chain's.
    #[test]
    fn chain_of_a_dh_table_has_the_dh_frames() {
        let links: Vec<Link> = (0..5)
            .map(|i| {
                let f = i as f64;
                Link {
                    a: 0.1 * f - 0.2,
                    alpha: 0.7 * f - 1.0,
                    d: 0.05 * f + 0.1,
                    theta_offset: 0.3 - 0.2 * f,
                    mass: 1.0,
                    com: [0.01 * f, -0.02, 0.03],
                    inertia: [0.01, 0.02, 0.025, 0.0, 0.0, 0.0],
                }
            })
            .collect();
        let chain = to_chain(&links).unwrap();
        let q = [0.4, -1.2, 2.0, 0.1, -0.6];
        let (mut r_dh, mut p_dh) = (Matrix3::identity(), Vector3::zeros());
        let (mut r_ch, mut p_ch) = (Matrix3::identity(), Vector3::zeros());
        for i in 0..5 {
            let (fr, fp) = links[i].distal();
            let rz = rot_z(q[i] + links[i].theta_offset);
            p_dh += r_dh * rz * fp;
            r_dh = r_dh * rz * fr;
            let j = &chain.joints()[i];
            p_ch += r_ch * j.origin_xyz;
            r_ch = r_ch * j.origin_rot * rot_z(q[i]);
            // The COM of link i, both ways.
            let c_dh = p_dh + r_dh * Vector3::from(links[i].com);
            let c_ch = p_ch + r_ch * j.body.com;
            assert!((c_dh - c_ch).norm() < 1e-14, "link {i}");
        }
        let (tr, tp) = chain.tip();
        assert!((p_ch + r_ch * tp - p_dh).norm() < 1e-14);
        assert!((r_ch * tr - r_dh).norm() < 1e-14);
    }

    #[test]
    fn more_than_seven_links_are_refused() {
        let links = [lwr_default_links()[0]; 8];
        assert_eq!(to_chain(&links), Err(ChainError::JointCount(8)));
        assert_eq!(to_chain(&[]), Err(ChainError::JointCount(0)));
    }

    #[test]
    fn link_round_trips_through_toml_and_rejects_unknown_fields() {
        let link = lwr_default_links()[2];
        let text = toml::to_string(&link).unwrap();
        assert_eq!(toml::from_str::<Link>(&text).unwrap(), link);
        let bad = text + "\nlength = 1.0\n";
        assert!(toml::from_str::<Link>(&bad).is_err());
    }
}
