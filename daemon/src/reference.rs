//! References q_d, qd_dot for the controller (link coordinates): hold, periodic (Fig. 7),
//! point-to-point (Fig. 10) and an external setpoint with expiry. Built-in references are offsets
//! from the pose measured at start, so every start is bumpless.
//!
//! ```
//! use frictiond::reference::Reference;
//! use frictiond_shared::config::{Trajectory, TrajectoryKind};
//! use frictiond_shared::dynamics::V7;
//! let mut traj = Trajectory::default();
//! traj.kind = TrajectoryKind::Periodic;
//! let mut r = Reference::new(&traj);
//! let q0 = V7::repeat(0.3);
//! r.start(&q0, 10.0);
//! let (q_d, _) = r.at(10.0, 0);
//! assert_eq!(q_d, q0); // bumpless
//! ```

use frictiond_shared::config::{Joints, Trajectory, TrajectoryKind};
use frictiond_shared::contract::{Setpoint, ABI_VERSION, MAX_JOINTS};
use frictiond_shared::dynamics::V7;

/// Most waypoints of a point-to-point reference (kept inline, no allocation).
pub const MAX_WAYPOINTS: usize = 16;

#[derive(Debug, Clone, Copy)]
struct PointToPoint {
    waypoints: [V7; MAX_WAYPOINTS],
    n: usize,
    move_s: f64,
    dwell_s: f64,
}

/// The configured reference, started at a measured pose.
#[derive(Debug, Clone)]
pub struct Reference {
    kind: TrajectoryKind,
    amplitude: V7,
    omega: V7,
    phase: V7,
    p2p: PointToPoint,
    q0: V7,
    t0: f64,
    setpoint: Option<Active>,
}

/// The newest accepted setpoint.
#[derive(Debug, Clone, Copy)]
struct Active {
    seq: u64,
    q_d: V7,
    qd_dot: V7,
    expires_ns: u64,
}

/// Why a setpoint was not accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum SetpointError {
    /// Wrong `abi_version` or `n_joints`.
    #[error("setpoint abi_version or n_joints differs from the configuration")]
    Mismatch,
    /// NaN or infinite value.
    #[error("setpoint holds a non-finite value")]
    NonFinite,
    /// Not newer than the one in use.
    #[error("setpoint seq does not increase")]
    Stale,
}

fn v7(j: &Joints) -> V7 {
    V7::from_column_slice(&j.0)
}

/// Quintic 10 s^3 - 15 s^4 + 6 s^5 and its derivative: zero velocity and acceleration at both
/// ends.
fn quintic(s: f64) -> (f64, f64) {
    let s = s.clamp(0.0, 1.0);
    let s3 = s * s * s;
    (
        s3 * (10.0 - 15.0 * s + 6.0 * s * s),
        30.0 * s * s * (1.0 - 2.0 * s + s * s),
    )
}

impl Reference {
    /// The reference of the configuration (more than [`MAX_WAYPOINTS`] waypoints are cut).
    pub fn new(t: &Trajectory) -> Self {
        let mut waypoints = [V7::zeros(); MAX_WAYPOINTS];
        let n = t.point_to_point.waypoints.len().min(MAX_WAYPOINTS);
        for (w, j) in waypoints.iter_mut().zip(&t.point_to_point.waypoints) {
            *w = v7(j);
        }
        let period = v7(&t.periodic.period_s);
        Self {
            kind: t.kind,
            amplitude: v7(&t.periodic.amplitude),
            omega: period.map(|p| 2.0 * core::f64::consts::PI / p),
            phase: v7(&t.periodic.phase),
            p2p: PointToPoint {
                waypoints,
                n,
                move_s: t.point_to_point.move_s,
                dwell_s: t.point_to_point.dwell_s,
            },
            q0: V7::zeros(),
            t0: 0.0,
            setpoint: None,
        }
    }

    /// Starts at pose `q0` [rad] at time `t` [s]; forgets any setpoint.
    pub fn start(&mut self, q0: &V7, t: f64) {
        self.q0 = *q0;
        self.t0 = t;
        self.setpoint = None;
    }

    /// Offers an external setpoint (trajectory kind `setpoint`); the newest valid one is used
    /// until it expires.
    pub fn offer_setpoint(&mut self, sp: &Setpoint) -> Result<(), SetpointError> {
        if sp.abi_version != ABI_VERSION || sp.n_joints as usize != MAX_JOINTS {
            return Err(SetpointError::Mismatch);
        }
        if !sp.q_d.iter().chain(&sp.qd_dot).all(|v| v.is_finite()) {
            return Err(SetpointError::NonFinite);
        }
        if self.setpoint.is_some_and(|a| sp.seq <= a.seq) {
            return Err(SetpointError::Stale);
        }
        self.setpoint = Some(Active {
            seq: sp.seq,
            q_d: V7::from_column_slice(&sp.q_d),
            qd_dot: V7::from_column_slice(&sp.qd_dot),
            expires_ns: sp.stamp_ns.saturating_add(sp.valid_for_ns),
        });
        Ok(())
    }

    /// q_d [rad] and qd_dot [rad/s] at time `t` [s]; `now_ns` is the clock setpoints are stamped
    /// with.
    pub fn at(&self, t: f64, now_ns: u64) -> (V7, V7) {
        let tau = (t - self.t0).max(0.0);
        match self.kind {
            TrajectoryKind::Hold => (self.q0, V7::zeros()),
            TrajectoryKind::Periodic => {
                let arg = self.omega * tau + self.phase;
                let q = self.q0
                    + self
                        .amplitude
                        .component_mul(&(arg.map(f64::sin) - self.phase.map(f64::sin)));
                let qd = self
                    .amplitude
                    .component_mul(&self.omega)
                    .component_mul(&arg.map(f64::cos));
                (q, qd)
            }
            TrajectoryKind::PointToPoint => self.point_to_point(tau),
            TrajectoryKind::Setpoint => match self.setpoint {
                // An expired setpoint is held still where it was.
                Some(a) if now_ns <= a.expires_ns => (a.q_d, a.qd_dot),
                Some(a) => (a.q_d, V7::zeros()),
                None => (self.q0, V7::zeros()),
            },
        }
    }

    /// Segment j >= 1 moves from point j-1 to point j, then dwells; point 0 is the start pose and
    /// point j the waypoint (j - 1) mod n, so the cycle repeats through all waypoints.
    fn point_to_point(&self, tau: f64) -> (V7, V7) {
        let p = &self.p2p;
        if p.n == 0 {
            return (self.q0, V7::zeros());
        }
        let seg_len = p.move_s + p.dwell_s;
        let j = (tau / seg_len).floor() as usize + 1;
        let from = if j == 1 {
            V7::zeros()
        } else {
            p.waypoints[(j - 2) % p.n]
        };
        let to = p.waypoints[(j - 1) % p.n];
        let (s, ds) = quintic((tau - (j - 1) as f64 * seg_len) / p.move_s);
        let inside = (tau - (j - 1) as f64 * seg_len) < p.move_s;
        let qd = if inside {
            (to - from) * (ds / p.move_s)
        } else {
            V7::zeros()
        };
        (self.q0 + from + (to - from) * s, qd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use frictiond_shared::config::{Periodic, PointToPoint as P2p};

    fn traj(kind: TrajectoryKind) -> Trajectory {
        Trajectory {
            kind,
            periodic: Periodic {
                amplitude: Joints::splat(0.2),
                period_s: Joints::splat(2.0),
                phase: Joints([0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]),
            },
            point_to_point: P2p {
                waypoints: vec![Joints::splat(0.1), Joints::splat(-0.1)],
                move_s: 1.0,
                dwell_s: 0.5,
            },
        }
    }

    /// q_d' matches the numeric derivative of q_d.
    fn check_velocity(r: &Reference, t0: f64, t1: f64) {
        let h = 1e-6;
        let mut t = t0;
        while t < t1 {
            let (_, qd) = r.at(t, 0);
            let num = (r.at(t + h, 0).0 - r.at(t - h, 0).0) / (2.0 * h);
            assert!((qd - num).norm() < 1e-5, "t = {t}: {qd} vs {num}");
            t += 0.0137;
        }
    }

    #[test]
    fn periodic_starts_at_the_measured_pose_and_is_periodic() {
        let mut r = Reference::new(&traj(TrajectoryKind::Periodic));
        let q0 = V7::from_column_slice(&[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]);
        r.start(&q0, 5.0);
        assert!((r.at(5.0, 0).0 - q0).norm() < 1e-15);
        assert!((r.at(7.0, 0).0 - q0).norm() < 1e-12, "period 2 s");
        let amp = (r.at(5.5, 0).0 - q0)[0];
        assert!(
            (amp - 0.2).abs() < 1e-12,
            "quarter period at phase 0 is the amplitude"
        );
        check_velocity(&r, 5.001, 9.0);
    }

    #[test]
    fn point_to_point_moves_smoothly_and_dwells_at_each_waypoint() {
        let mut r = Reference::new(&traj(TrajectoryKind::PointToPoint));
        let q0 = V7::repeat(1.0);
        r.start(&q0, 0.0);
        assert_eq!(r.at(0.0, 0).0, q0);
        for (t, off) in [(1.0, 0.1), (1.4, 0.1), (2.5, -0.1), (2.9, -0.1), (4.0, 0.1)] {
            let (q, qd) = r.at(t, 0);
            assert!((q - q0 - V7::repeat(off)).norm() < 1e-12, "t = {t}");
            assert!(qd.norm() < 1e-12, "at rest at t = {t}");
        }
        let mid = r.at(0.5, 0).0 - q0;
        assert!((mid[0] - 0.05).abs() < 1e-12, "quintic midpoint");
        check_velocity(&r, 0.001, 5.9);
    }

    #[test]
    fn setpoints_are_validated_and_expire_into_a_hold() {
        let mut r = Reference::new(&traj(TrajectoryKind::Setpoint));
        let q0 = V7::repeat(0.5);
        r.start(&q0, 0.0);
        assert_eq!(
            r.at(1.0, 0),
            (q0, V7::zeros()),
            "hold until a setpoint arrives"
        );
        let mut sp = Setpoint::zeroed();
        sp.n_joints = 7;
        sp.seq = 3;
        sp.stamp_ns = 1_000;
        sp.valid_for_ns = 500;
        sp.q_d = [0.7; 7];
        sp.qd_dot = [0.1; 7];
        r.offer_setpoint(&sp).unwrap();
        assert_eq!(r.at(1.0, 1_200).1, V7::repeat(0.1));
        let (q, qd) = r.at(1.0, 2_000);
        assert_eq!(
            (q, qd),
            (V7::repeat(0.7), V7::zeros()),
            "expired: hold still"
        );
        assert_eq!(r.offer_setpoint(&sp), Err(SetpointError::Stale));
        sp.seq = 4;
        sp.q_d[2] = f64::NAN;
        assert_eq!(r.offer_setpoint(&sp), Err(SetpointError::NonFinite));
        sp.q_d[2] = 0.0;
        sp.abi_version = 9;
        assert_eq!(r.offer_setpoint(&sp), Err(SetpointError::Mismatch));
    }
}
