//! E4, the link side with the real processes: hal-sim pushes a link (its scenario's `[[force]]`
//! events) while frictiond runs the E1 or E2 reference, and a [`Recording`] of the run tells how
//! the momentum observer, detection, isolation and the reaction did (a [`Contact`]). Used by the
//! CI test (`tests/tests/collision.rs`) and by the report (`scripts/experiments.sh --only e4`).

// Per-joint arrays side by side.
#![allow(clippy::needless_range_loop)]

use std::collections::HashMap;

use frictiond_contract::{
    SimTruth, Telemetry, REACTION_GRAVITY, REACTION_NONE, REACTION_RECOVERING, REACTION_REFLEX,
    REACTION_STOP, SIM_BRAKED, STATE_ACTIVE,
};
use frictiond_model::config::CollisionReaction;

use crate::experiment::{Recording, Scenario, J7};

/// The push the acceptance names: 20 N down on link 4, 0.3 m out along the forearm (link 4 of
/// the DLR arm's DH table carries joint 5's axis, along the forearm), through a hand of
/// 2000 N/m, ramped in over 1 ms and held `hold_s`.
pub fn push_on_link_4(at: f64, hold_s: f64) -> String {
    push(4, [0.0, -0.3, 0.0], [0.0, 0.0, -1.0], 20.0, at, hold_s)
}

/// A 20 N push on the flange (link 7), sideways.
pub fn push_on_link_7(at: f64, hold_s: f64) -> String {
    push(7, [0.05, 0.0, 0.05], [0.0, -1.0, 0.0], 20.0, at, hold_s)
}

/// A `[[force]]` push of `force_n` on `point` of `link` along `direction` (base coordinates).
pub fn push(
    link: usize,
    point: [f64; 3],
    direction: [f64; 3],
    force_n: f64,
    at: f64,
    hold_s: f64,
) -> String {
    format!(
        "[[force]]\nkind = \"push\"\nlink = {link}\npoint = {point:?}\ndirection = {direction:?}\n\
         force_n = {force_n:?}\nstiffness = 2000.0\nat = {at:?}\nduration = {hold_s:?}\nrise_s = 0.001\n"
    )
}

/// A wall of 5000 N/m that a tool point on the flange meets halfway through E2's first move: the
/// plane through the midpoint of the point's path, facing back along it.
pub fn wall_in_the_first_move(config: &frictiond_model::config::Config) -> String {
    let valid = frictiond_model::config::validate(config.clone()).expect("a valid configuration");
    let arm = valid.model.arm;
    let q0 = frictiond_model::dynamics::V7::from_column_slice(&config.plant.initial_q.0);
    let wp = &config.trajectory.point_to_point.waypoints;
    let q1 = q0 + frictiond_model::dynamics::V7::from_column_slice(&wp[1].0);
    let q0 = q0 + frictiond_model::dynamics::V7::from_column_slice(&wp[0].0);
    // A tool point 0.1 m out along the flange: a force through the wrist centre (the flange
    // origin of this DH table) turns none of joints 5-7, and names link 4.
    let tip = nalgebra::Vector3::new(0.0, 0.0, 0.1);
    let (p0, p1) = (arm.link_point(&q0, 7, &tip), arm.link_point(&q1, 7, &tip));
    let mid = (p0 + p1) * 0.5;
    let normal = (p0 - p1).normalize();
    format!(
        "[[force]]\nkind = \"wall\"\nlink = 7\npoint = [0.0, 0.0, 0.1]\norigin = {:?}\n\
         direction = {:?}\nstiffness = 5000.0\nat = 0.0\n",
        [mid.x, mid.y, mid.z],
        [normal.x, normal.y, normal.z]
    )
}

/// How a run with a contact went.
#[derive(Debug, Clone)]
pub struct Contact {
    /// The scenario's name.
    pub name: String,
    /// The reaction configured.
    pub reaction: CollisionReaction,
    /// From the force's start to the first contact flag [s]; none if never flagged.
    pub detection_s: Option<f64>,
    /// From the force's start to the first collision flag [s].
    pub collision_s: Option<f64>,
    /// The most distal link named while in contact (the largest `contact_link` seen).
    pub link: u32,
    /// Largest |F| on the link [N].
    pub peak_force_n: f64,
    /// From the first contact flag to |F| below half its nominal value [s]; none if it never
    /// fell while the force acted.
    pub release_s: Option<f64>,
    /// Whether hal-sim's brakes held after the detection.
    pub braked: bool,
    /// REACTION_* codes in the order they appeared.
    pub reactions: Vec<u32>,
    /// Largest |q_d - q| in the first 100 ms of the way back (RECOVERING), the jump a recovery
    /// would command [rad].
    pub recovery_jump_rad: f64,
    /// Times [s] contact flags rose before the force started (false detections), with the
    /// joint bits.
    pub false_detections: Vec<(f64, u32)>,
    /// Largest change of the motor command per sample period per motor (between two commanded
    /// samples, divided by the periods between them), from 2 ms before the collision flag to
    /// 50 ms after it (the reaction's entry) [Nm].
    pub entry_step_nm: J7,
    /// Largest |tau_ext_hat - truth through the observer's transfer| per joint while the force
    /// acts [Nm] ([`through_observer`]), and the largest true external torque per joint [Nm].
    pub estimate_error: (J7, J7),
}

/// The true external torque through the observer's transfer, exactly discretised: the
/// second-order low-pass of q' and the known torques at `collision.velocity_cutoff_hz`, then
/// 1/(s/K_O + 1). One call per sample.
#[derive(Debug, Clone)]
pub struct ThroughObserver {
    a: f64,
    phi: J7,
    stages: [J7; 3],
}

impl ThroughObserver {
    /// For the configuration `c`.
    pub fn new(c: &frictiond_model::config::Config) -> Self {
        let dt = 1.0 / c.timing.rate_hz;
        let k = &c.collision;
        Self {
            a: 1.0 - (-2.0 * std::f64::consts::PI * k.velocity_cutoff_hz * dt).exp(),
            phi: k.k_o.0.map(|k_o| (-k_o * dt).exp()),
            stages: [[0.0; 7]; 3],
        }
    }

    /// The next sample of the truth; returns it through the transfer.
    pub fn update(&mut self, truth: &J7) -> J7 {
        let [s0, s1, s2] = &mut self.stages;
        for i in 0..7 {
            s0[i] += self.a * (truth[i] - s0[i]);
            s1[i] += self.a * (s0[i] - s1[i]);
            s2[i] = self.phi[i] * s2[i] + (1.0 - self.phi[i]) * s1[i];
        }
        *s2
    }
}

/// The ACTIVE telemetry by seq, and the truth in seq order.
fn by_seq(rec: &Recording) -> (HashMap<u64, &Telemetry>, Vec<&SimTruth>) {
    let tel = rec
        .telemetry
        .iter()
        .filter(|t| t.state == STATE_ACTIVE)
        .map(|t| (t.seq, t))
        .collect();
    let mut truth: Vec<_> = rec.truth.iter().collect();
    truth.sort_by_key(|s| s.seq);
    (tel, truth)
}

/// |F| of the scenario's forces on a sample [N].
fn force_norm(s: &SimTruth) -> f64 {
    s.f_ext.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Time series of one joint around a contact: (t, true tau_ext, truth through the observer,
/// tau_ext_hat), and (t, |F|), from `from` to `to` [s].
pub fn series(
    rec: &Recording,
    joint: usize,
    from: f64,
    to: f64,
) -> (Vec<[f64; 4]>, Vec<(f64, f64)>) {
    let (tel, truth) = by_seq(rec);
    let mut f = ThroughObserver::new(&rec.config);
    let (mut torque, mut force) = (Vec::new(), Vec::new());
    for s in truth {
        let t = s.stamp_ns as f64 * 1e-9;
        let filtered = f.update(&s.tau_ext);
        if !(from..=to).contains(&t) {
            continue;
        }
        force.push((t, force_norm(s)));
        if let Some(tel) = tel.get(&s.seq) {
            torque.push([t, s.tau_ext[joint], filtered[joint], tel.tau_ext_hat[joint]]);
        }
    }
    (torque, force)
}

/// Judges a recording whose force started at `at` [s] with nominal magnitude `force_n` [N],
/// without the cycles machine stalls spoiled ([`Recording::stall_windows`]).
pub fn judge(rec: &Recording, at: f64, force_n: f64) -> Contact {
    let (tel, truth) = by_seq(rec);
    let c = &rec.config.collision;
    let mut out = Contact {
        name: rec.name.clone(),
        reaction: c.reaction,
        detection_s: None,
        collision_s: None,
        link: 0,
        peak_force_n: 0.0,
        release_s: None,
        braked: false,
        reactions: Vec::new(),
        recovery_jump_rad: 0.0,
        false_detections: Vec::new(),
        entry_step_nm: [0.0; 7],
        estimate_error: ([0.0; 7], [0.0; 7]),
    };
    let mut through = ThroughObserver::new(&rec.config);
    let mut recovering_since: Option<f64> = None;
    let mut prev_contact = 0;
    let mut prev_u: Option<(u64, J7)> = None;
    let spoiled = rec.stall_windows();
    for s in truth {
        let t = s.stamp_ns as f64 * 1e-9;
        let filtered = through.update(&s.tau_ext);
        let f = force_norm(s);
        out.peak_force_n = out.peak_force_n.max(f);
        let Some(tel) = tel.get(&s.seq) else { continue };
        // A machine stall holds the motors (hal-sim's watchdog) or FAULTs frictiond: the torque
        // applied is not the one commanded, a real external torque to the observer.
        if spoiled.contain(t) {
            prev_u = None;
            continue;
        }
        if let (Some(c), Some((seq, u))) = (out.collision_s, prev_u) {
            if (t - at - c) >= -0.002 && (t - at - c) <= 0.05 {
                // Per sample period: in real time frictiond skips a sample now and then, and
                // its blend moves with the time that passed (`dt`).
                let periods = s.seq.saturating_sub(seq).max(1) as f64;
                for i in 0..7 {
                    let step = (tel.u_m[i] - u[i]).abs() / periods;
                    out.entry_step_nm[i] = out.entry_step_nm[i].max(step);
                }
            }
        }
        prev_u = Some((s.seq, tel.u_m));
        if out.reactions.last() != Some(&tel.reaction) {
            out.reactions.push(tel.reaction);
        }
        if tel.contact != 0 && prev_contact == 0 && t < at {
            out.false_detections.push((t, tel.contact));
        }
        prev_contact = tel.contact;
        if t >= at {
            if tel.contact != 0 && out.detection_s.is_none() {
                out.detection_s = Some(t - at);
            }
            if tel.collision != 0 && out.collision_s.is_none() {
                out.collision_s = Some(t - at);
            }
            out.link = out.link.max(tel.contact_link);
            if let Some(d) = out.detection_s {
                if out.release_s.is_none() && f < 0.5 * force_n && f > 0.0 {
                    out.release_s = Some(t - at - d);
                }
                out.braked |= s.status & SIM_BRAKED != 0;
            }
            if f > 0.0 {
                for i in 0..7 {
                    let e = &mut out.estimate_error;
                    e.0[i] = e.0[i].max((tel.tau_ext_hat[i] - filtered[i]).abs());
                    e.1[i] = e.1[i].max(s.tau_ext[i].abs());
                }
            }
        }
        if tel.reaction == REACTION_RECOVERING
            || (tel.reaction == REACTION_NONE && recovering_since.is_some())
        {
            let since = *recovering_since.get_or_insert(t);
            if t - since <= 0.1 {
                let jump = tel.q_err.iter().fold(0.0f64, |m, e| m.max(e.abs()));
                out.recovery_jump_rad = out.recovery_jump_rad.max(jump);
            }
        }
    }
    out
}

/// The REACTION_* code a reaction shows while it holds.
pub fn engaged_code(r: CollisionReaction) -> u32 {
    match r {
        CollisionReaction::Report => REACTION_NONE,
        CollisionReaction::Stop => REACTION_STOP,
        CollisionReaction::Gravity => REACTION_GRAVITY,
        CollisionReaction::Reflex => REACTION_REFLEX,
    }
}

/// E1 on the DLR arm with `force` from hal-sim and `reaction` configured, `seconds` long.
pub fn scenario(name: &str, reaction: CollisionReaction, seconds: f64, force: &str) -> Scenario {
    on_dlr(name, reaction, seconds, crate::experiment::e1, force)
}

/// E2's point-to-point moves on the DLR arm with a wall of 5000 N/m halfway through the first
/// ([`wall_in_the_first_move`]) and `reaction` configured.
pub fn wall_scenario(name: &str, reaction: CollisionReaction, seconds: f64) -> Scenario {
    let mut c = frictiond_model::config::read(&crate::config("dlr-medical.toml"))
        .expect("shipped configuration");
    crate::experiment::e2(&mut c);
    let wall = wall_in_the_first_move(&c);
    on_dlr(name, reaction, seconds, crate::experiment::e2, &wall)
}

/// The observer on the DLR arm with the reference of `experiment`, `reaction` and hal-sim's
/// `force` scenario.
fn on_dlr(
    name: &str,
    reaction: CollisionReaction,
    seconds: f64,
    experiment: fn(&mut frictiond_model::config::Config),
    force: &str,
) -> Scenario {
    Scenario::new(
        name,
        frictiond_model::config::CompensationMode::Observer,
        seconds,
        move |c| {
            experiment(c);
            c.collision.reaction = reaction;
        },
    )
    .with_scenario(force)
}
