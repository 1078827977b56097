//! References q_d, q_d_dot, q_d_ddot for the controller (link coordinates): hold, periodic (Fig. 7),
//! point-to-point (Fig. 10) and an external setpoint with expiry. Built-in references are offsets
//! from the pose measured at the first start, so that start is bumpless. After a fault the
//! trajectory [resumes](Reference::resume) where it paused, about the same pose: it blends from
//! the measured pose back onto the paused trajectory, so no number of faults makes the robot
//! wander, and every restart is bumpless too.
//!
//! ```
//! use frictiond::reference::Reference;
//! use frictiond_model::config::{TrajectoryConfig, TrajectoryKind};
//! use frictiond_model::dynamics::V7;
//! let mut traj = TrajectoryConfig::default();
//! traj.kind = TrajectoryKind::Periodic;
//! let mut r = Reference::new(&traj);
//! let q0 = V7::repeat(0.3);
//! r.start(&q0, 10.0);
//! let d = r.at(10.0, 0);
//! assert_eq!(d.q_d, q0); // bumpless
//! assert_eq!(d.q_d_dot, V7::zeros());
//! ```

use frictiond_contract::{Setpoint, SetpointReject, ABI_VERSION};
use frictiond_model::config::{Joints, TrajectoryConfig, TrajectoryKind};
use frictiond_model::dynamics::V7;
use frictiond_model::trig;

pub use frictiond_model::config::MAX_WAYPOINTS;
/// Peak link speed of the blend back onto a resumed trajectory [rad/s]: slow enough for a
/// robot whose brakes held it anywhere within the workspace.
pub const REJOIN_SPEED: f64 = 0.25;
/// Shortest blend back onto a resumed trajectory [s].
pub const REJOIN_MIN_S: f64 = 0.5;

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
    /// sin(phase), constant.
    sin_phase: V7,
    ramp_s: f64,
    p2p: PointToPoint,
    q0: V7,
    t0: f64,
    rejoin: Option<Rejoin>,
    setpoint: Option<Active>,
}

/// A blend from a measured pose onto the built-in trajectory.
#[derive(Debug, Clone, Copy, Default)]
struct Rejoin {
    from: V7,
    /// Trajectory time the blend starts at [s].
    tau: f64,
    duration_s: f64,
}

/// The newest accepted setpoint.
#[derive(Debug, Clone, Copy, Default)]
struct Active {
    seq: u64,
    q_d: V7,
    qd_dot: V7,
    expires_ns: u64,
}

fn v7(j: &Joints) -> V7 {
    V7::from_column_slice(&j.0)
}

/// The reference at one instant, link coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Desired {
    /// q_d [rad].
    pub q_d: V7,
    /// q_d' [rad/s].
    pub q_d_dot: V7,
    /// q_d'' [rad/s^2].
    pub q_d_ddot: V7,
}

impl Desired {
    fn at_rest(q_d: V7) -> Self {
        Self {
            q_d,
            q_d_dot: V7::zeros(),
            q_d_ddot: V7::zeros(),
        }
    }
}

/// Quintic 10 s^3 - 15 s^4 + 6 s^5 and its first two derivatives: zero velocity and
/// acceleration at both ends.
fn quintic(s: f64) -> (f64, f64, f64) {
    let s = s.clamp(0.0, 1.0);
    let s3 = s * s * s;
    (
        s3 * (10.0 - 15.0 * s + 6.0 * s * s),
        30.0 * s * s * (1.0 - 2.0 * s + s * s),
        60.0 * s * (1.0 - 3.0 * s + 2.0 * s * s),
    )
}

impl Reference {
    /// The reference of the configuration (validated: at most [`MAX_WAYPOINTS`] waypoints).
    pub fn new(t: &TrajectoryConfig) -> Self {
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
            sin_phase: v7(&t.periodic.phase).map(f64::sin),
            ramp_s: t.periodic.ramp_s,
            p2p: PointToPoint {
                waypoints,
                n,
                move_s: t.point_to_point.move_s,
                dwell_s: t.point_to_point.dwell_s,
            },
            q0: V7::zeros(),
            t0: 0.0,
            rejoin: None,
            setpoint: None,
        }
    }

    /// Starts at pose `q0` [rad] at time `t` [s]; forgets any setpoint.
    pub fn start(&mut self, q0: &V7, t: f64) {
        self.q0 = *q0;
        self.t0 = t;
        self.rejoin = None;
        self.setpoint = None;
    }

    /// Resumes at time `t` [s], from the measured pose `q` [rad], a reference last evaluated at
    /// `paused_at` [s] (on the clock of its start; the two clocks may differ, e.g. after a
    /// bridge restart). A built-in trajectory continues from where it paused about the pose of
    /// the first start, blended in from `q` with a quintic over at least [`REJOIN_MIN_S`] and
    /// at a peak speed of at most [`REJOIN_SPEED`]; a setpoint reference holds `q` until the
    /// next setpoint.
    pub fn resume(&mut self, q: &V7, t: f64, paused_at: f64) {
        if self.kind == TrajectoryKind::Setpoint {
            return self.start(q, t);
        }
        let tau = (paused_at - self.t0).max(0.0);
        self.t0 = t - tau;
        let gap = (self.built_in(tau).q_d - q).amax();
        self.rejoin = Some(Rejoin {
            from: *q,
            tau,
            // The quintic's peak speed is 1.875 times its mean.
            duration_s: (1.875 * gap / REJOIN_SPEED).max(REJOIN_MIN_S),
        });
        self.setpoint = None;
    }

    /// Offers an external setpoint; with trajectory kind `setpoint` the newest valid one is
    /// used until it expires, otherwise it is not taken (`Unused`).
    pub fn offer_setpoint(&mut self, sp: &Setpoint) -> Result<(), SetpointReject> {
        if sp.abi_version != ABI_VERSION {
            return Err(SetpointReject::Mismatch);
        }
        if !sp.q_d.iter().chain(&sp.qd_dot).all(|v| v.is_finite()) {
            return Err(SetpointReject::NonFinite);
        }
        if self.setpoint.is_some_and(|a| sp.seq <= a.seq) {
            return Err(SetpointReject::Stale);
        }
        if self.kind != TrajectoryKind::Setpoint {
            return Err(SetpointReject::Unused);
        }
        self.setpoint = Some(Active {
            seq: sp.seq,
            q_d: V7::from_column_slice(&sp.q_d),
            qd_dot: V7::from_column_slice(&sp.qd_dot),
            expires_ns: sp.stamp_ns.saturating_add(sp.valid_for_ns),
        });
        Ok(())
    }

    /// The reference at time `t` [s]; `now_ns` is the clock setpoints are stamped with.
    pub fn at(&self, t: f64, now_ns: u64) -> Desired {
        let tau = (t - self.t0).max(0.0);
        match self.kind {
            TrajectoryKind::Setpoint => match self.setpoint {
                Some(a) if now_ns <= a.expires_ns => Desired {
                    q_d: a.q_d,
                    q_d_dot: a.qd_dot,
                    q_d_ddot: V7::zeros(),
                },
                // An expired setpoint is held still where it was.
                Some(a) => Desired::at_rest(a.q_d),
                None => Desired::at_rest(self.q0),
            },
            _ => {
                let d = self.built_in(tau);
                match self.rejoin {
                    Some(j) if tau < j.tau + j.duration_s => {
                        // from + s (d - from): at rest at the start, d at the end, smooth.
                        let (s, ds, dds) = quintic((tau - j.tau) / j.duration_s);
                        let (ds, dds) = (ds / j.duration_s, dds / (j.duration_s * j.duration_s));
                        let gap = d.q_d - j.from;
                        Desired {
                            q_d: j.from + gap * s,
                            q_d_dot: gap * ds + d.q_d_dot * s,
                            q_d_ddot: gap * dds + d.q_d_dot * (2.0 * ds) + d.q_d_ddot * s,
                        }
                    }
                    _ => d,
                }
            }
        }
    }

    /// The built-in trajectory at trajectory time `tau` [s].
    fn built_in(&self, tau: f64) -> Desired {
        match self.kind {
            TrajectoryKind::Periodic => self.periodic(tau),
            TrajectoryKind::PointToPoint => self.point_to_point(tau),
            TrajectoryKind::Hold | TrajectoryKind::Setpoint => Desired::at_rest(self.q0),
        }
    }

    /// q0 + r(tau) a (sin(w tau + phase) - sin(phase)) with the fade-in r.
    fn periodic(&self, tau: f64) -> Desired {
        let (r, dr, ddr) = if self.ramp_s > 0.0 {
            let (r, dr, ddr) = quintic(tau / self.ramp_s);
            (r, dr / self.ramp_s, ddr / (self.ramp_s * self.ramp_s))
        } else {
            (1.0, 0.0, 0.0)
        };
        let arg = self.omega * tau + self.phase;
        let (sin, cos) = trig::sin_cos(&arg);
        let a = &self.amplitude;
        let wave = a.component_mul(&(sin - self.sin_phase));
        let wave_d = a.component_mul(&self.omega.component_mul(&cos));
        let wave_dd = -a.component_mul(&self.omega.component_mul(&self.omega).component_mul(&sin));
        Desired {
            q_d: self.q0 + wave * r,
            q_d_dot: wave * dr + wave_d * r,
            q_d_ddot: wave * ddr + wave_d * (2.0 * dr) + wave_dd * r,
        }
    }

    /// Segment j >= 1 moves from point j-1 to point j, then dwells; point 0 is the start pose and
    /// point j the waypoint (j - 1) mod n, so the cycle repeats through all waypoints.
    fn point_to_point(&self, tau: f64) -> Desired {
        let p = &self.p2p;
        if p.n == 0 {
            return Desired::at_rest(self.q0);
        }
        let seg_len = p.move_s + p.dwell_s;
        let j = (tau / seg_len).floor() as usize + 1;
        let from = if j == 1 {
            V7::zeros()
        } else {
            p.waypoints[(j - 2) % p.n]
        };
        let to = p.waypoints[(j - 1) % p.n];
        let local = tau - (j - 1) as f64 * seg_len;
        let (s, ds, dds) = quintic(local / p.move_s);
        let moving = local < p.move_s;
        let delta = to - from;
        Desired {
            q_d: self.q0 + from + delta * s,
            q_d_dot: if moving {
                delta * (ds / p.move_s)
            } else {
                V7::zeros()
            },
            q_d_ddot: if moving {
                delta * (dds / (p.move_s * p.move_s))
            } else {
                V7::zeros()
            },
        }
    }
}

crate::snapshot!(Rejoin {
    from,
    tau,
    duration_s
});
crate::snapshot!(Active {
    seq,
    q_d,
    qd_dot,
    expires_ns
});
crate::snapshot!(Reference {
    q0,
    t0,
    rejoin,
    setpoint
});

#[cfg(test)]
mod tests {
    use super::*;
    use frictiond_model::config::{PeriodicConfig, PointToPointConfig as P2p};

    fn traj(kind: TrajectoryKind) -> TrajectoryConfig {
        TrajectoryConfig {
            kind,
            periodic: PeriodicConfig {
                ramp_s: 0.5,
                amplitude: Joints::splat(0.2),
                period_s: Joints::splat(2.0),
                phase: Joints::all([0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]),
            },
            point_to_point: P2p {
                waypoints: vec![Joints::splat(0.1), Joints::splat(-0.1)],
                move_s: 1.0,
                dwell_s: 0.5,
            },
        }
    }

    /// q_d' and q_d'' match the numeric derivatives of q_d and q_d'.
    fn check_velocity(r: &Reference, t0: f64, t1: f64) {
        let h = 1e-6;
        let mut t = t0;
        while t < t1 {
            let d = r.at(t, 0);
            let (after, before) = (r.at(t + h, 0), r.at(t - h, 0));
            let num = (after.q_d - before.q_d) / (2.0 * h);
            assert!(
                (d.q_d_dot - num).norm() < 1e-5,
                "t = {t}: {} vs {num}",
                d.q_d_dot
            );
            let num = (after.q_d_dot - before.q_d_dot) / (2.0 * h);
            assert!(
                (d.q_d_ddot - num).norm() < 1e-4,
                "t = {t}: {} vs {num}",
                d.q_d_ddot
            );
            t += 0.0137;
        }
    }

    #[test]
    fn periodic_starts_at_the_measured_pose_and_is_periodic() {
        let mut r = Reference::new(&traj(TrajectoryKind::Periodic));
        let q0 = V7::from_column_slice(&[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]);
        r.start(&q0, 5.0);
        assert!((r.at(5.0, 0).q_d - q0).norm() < 1e-15);
        assert!(
            r.at(5.0, 0).q_d_dot.norm() < 1e-15,
            "starts at rest (fade-in)"
        );
        assert!((r.at(7.0, 0).q_d - q0).norm() < 1e-12, "period 2 s");
        let amp = (r.at(7.5, 0).q_d - q0)[0];
        assert!(
            (amp - 0.2).abs() < 1e-12,
            "quarter period at phase 0 is the amplitude"
        );
        check_velocity(&r, 5.0001, 9.0);
    }

    #[test]
    fn point_to_point_moves_smoothly_and_dwells_at_each_waypoint() {
        let mut r = Reference::new(&traj(TrajectoryKind::PointToPoint));
        let q0 = V7::repeat(1.0);
        r.start(&q0, 0.0);
        assert_eq!(r.at(0.0, 0).q_d, q0);
        for (t, off) in [(1.0, 0.1), (1.4, 0.1), (2.5, -0.1), (2.9, -0.1), (4.0, 0.1)] {
            let d = r.at(t, 0);
            assert!((d.q_d - q0 - V7::repeat(off)).norm() < 1e-12, "t = {t}");
            assert!(d.q_d_dot.norm() < 1e-12, "at rest at t = {t}");
        }
        let mid = r.at(0.5, 0).q_d - q0;
        assert!((mid[0] - 0.05).abs() < 1e-12, "quintic midpoint");
        check_velocity(&r, 0.001, 5.9);
    }

    #[test]
    fn a_resumed_trajectory_blends_from_the_measured_pose_back_to_where_it_paused() {
        for kind in [
            TrajectoryKind::Periodic,
            TrajectoryKind::PointToPoint,
            TrajectoryKind::Hold,
        ] {
            let q0 = V7::from_column_slice(&[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]);
            let mut never_paused = Reference::new(&traj(kind));
            never_paused.start(&q0, 5.0);
            let mut r = never_paused.clone();
            // Paused at 6.3 s; resumed at 100 s on another clock (a restarted bridge), braked
            // 0.1 rad away from where the trajectory was.
            let q = never_paused.at(6.3, 0).q_d + V7::repeat(0.1);
            r.resume(&q, 100.0, 6.3);
            let d = r.at(100.0, 0);
            assert_eq!((d.q_d, d.q_d_dot), (q, V7::zeros()), "{kind:?}: bumpless");
            check_velocity(&r, 100.0001, 104.0);
            let duration = 1.875 * 0.1 / REJOIN_SPEED;
            let mut peak = 0.0f64;
            for k in 0..=400 {
                let t = 100.0 + 4.0 * f64::from(k) / 400.0;
                let on_track = never_paused.at(t - 100.0 + 6.3, 0);
                let d = r.at(t, 0);
                peak = peak.max((d.q_d_dot - on_track.q_d_dot).amax());
                if t >= 100.0 + duration {
                    assert!(
                        (d.q_d - on_track.q_d).norm() < 1e-12,
                        "{kind:?}: back on track at {t}"
                    );
                }
            }
            assert!(
                peak <= REJOIN_SPEED * (1.0 + 1e-9) + 0.2 * core::f64::consts::PI,
                "{kind:?}: blend speed {peak}"
            );
        }
    }

    #[test]
    fn no_number_of_faults_moves_the_trajectory() {
        // Without resuming, each restart re-centred the trajectory on the pose where it paused
        // and the robot random-walked out of its range over a long run.
        let q0 = V7::repeat(0.3);
        let mut never_paused = Reference::new(&traj(TrajectoryKind::Periodic));
        never_paused.start(&q0, 0.0);
        let mut r = never_paused.clone();
        let (mut clock, mut tau) = (0.0, 0.0);
        for k in 0..50 {
            let run = 0.3 + 0.37 * f64::from(k % 5);
            tau += run;
            let paused_at = clock + run;
            let q = never_paused.at(tau, 0).q_d + V7::repeat(0.01 * f64::from(k % 3) - 0.01);
            clock = 1000.0 * f64::from(k + 1);
            r.resume(&q, clock, paused_at);
        }
        let later = r.at(clock + 10.0, 0).q_d;
        assert!((later - never_paused.at(tau + 10.0, 0).q_d).norm() < 1e-9);
    }

    #[test]
    fn a_resumed_setpoint_reference_holds_the_measured_pose() {
        let mut r = Reference::new(&traj(TrajectoryKind::Setpoint));
        r.start(&V7::zeros(), 0.0);
        let q = V7::repeat(0.4);
        r.resume(&q, 50.0, 3.0);
        assert_eq!(r.at(51.0, 0), Desired::at_rest(q));
    }

    #[test]
    fn setpoints_are_validated_and_expire_into_a_hold() {
        let mut r = Reference::new(&traj(TrajectoryKind::Setpoint));
        let q0 = V7::repeat(0.5);
        r.start(&q0, 0.0);
        assert_eq!(r.at(1.0, 0), Desired::at_rest(q0), "hold until a setpoint");
        let mut sp = Setpoint::zeroed();
        sp.n_joints = 7;
        sp.seq = 3;
        sp.stamp_ns = 1_000;
        sp.valid_for_ns = 500;
        sp.q_d = [0.7; 7];
        sp.qd_dot = [0.1; 7];
        r.offer_setpoint(&sp).unwrap();
        assert_eq!(r.at(1.0, 1_200).q_d_dot, V7::repeat(0.1));
        let held = Desired::at_rest(V7::repeat(0.7));
        assert_eq!(r.at(1.0, 2_000), held, "expired: hold still");
        assert_eq!(r.offer_setpoint(&sp), Err(SetpointReject::Stale));
        sp.seq = 4;
        sp.q_d[2] = f64::NAN;
        assert_eq!(r.offer_setpoint(&sp), Err(SetpointReject::NonFinite));
        sp.q_d[2] = 0.0;
        sp.abi_version = frictiond_contract::ABI_VERSION + 1;
        assert_eq!(r.offer_setpoint(&sp), Err(SetpointReject::Mismatch));
    }
}
