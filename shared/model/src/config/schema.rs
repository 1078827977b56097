//! The schema: one struct per TOML table, unknown keys rejected, defaults for what may be
//! left out.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::dh::Link;
use frictiond_contract::MAX_JOINTS;

/// One value per joint (or motor), written as one number per joint or as one number for all.
///
/// `.0` holds 7 values; `.1` says how many were written (0: one number for all). A robot with
/// n < 7 joints writes n numbers; validation pads the rest ([`Joints::pad`]) so that every
/// joint-space vector stays 7 wide, and writes back only what was given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joints(pub [f64; MAX_JOINTS], pub u8);

/// What the padding past the robot's n joints repeats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pad {
    /// The last joint's value: parameters (positive where they must be).
    Last,
    /// Zero: positions and motion, so a padding joint never moves.
    Zero,
}

impl Joints {
    /// The same value for every joint.
    pub const fn splat(v: f64) -> Self {
        Self([v; MAX_JOINTS], 0)
    }

    /// Not written (NaN): a value another source may fill in (a URDF's limits).
    pub const fn unset() -> Self {
        Self([f64::NAN; MAX_JOINTS], 0)
    }

    /// Whether this is [`Joints::unset`].
    pub fn is_unset(&self) -> bool {
        self.1 == 0 && self.0[0].is_nan()
    }

    /// One value per joint, all 7 given.
    pub const fn all(v: [f64; MAX_JOINTS]) -> Self {
        Self(v, MAX_JOINTS as u8)
    }

    /// How many numbers were written: `None` for one number for all joints.
    pub fn given(&self) -> Option<usize> {
        (self.1 > 0).then_some(self.1 as usize)
    }

    /// Fills the entries past the robot's `n` joints as `pad` says: zero for motion (even after
    /// one number for all), else the last given value.
    pub fn pad(&mut self, n: usize, pad: Pad) {
        let n = n.min(MAX_JOINTS);
        let fill = match pad {
            Pad::Zero => 0.0,
            Pad::Last => self.0[self.given().unwrap_or(n).clamp(1, MAX_JOINTS) - 1],
        };
        self.0[n..].fill(fill);
    }
}

impl Serialize for Joints {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.given() {
            None => s.serialize_f64(self.0[0]),
            Some(m) => self.0[..m].serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Joints {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Joints;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(f, "1 to {MAX_JOINTS} numbers (one per joint) or one number")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Joints, E> {
                Ok(Joints::splat(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Joints, E> {
                Ok(Joints::splat(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Joints, E> {
                Ok(Joints::splat(v as f64))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Joints, A::Error> {
                let mut out = [0.0; MAX_JOINTS];
                let mut n = 0;
                while let Some(v) = seq.next_element::<f64>()? {
                    if n < MAX_JOINTS {
                        out[n] = v;
                    }
                    n += 1;
                }
                if !(1..=MAX_JOINTS).contains(&n) {
                    return Err(serde::de::Error::custom(format!(
                        "expected 1 to {MAX_JOINTS} numbers (one per joint) or one number, got {n}"
                    )));
                }
                Ok(Joints(out, n as u8))
            }
        }
        d.deserialize_any(V)
    }
}

/// A link-coordinate gain matrix: 7 diagonal values or a full 7x7 matrix (rows).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Gain {
    /// Diagonal entries.
    Diagonal(Joints),
    /// Full matrix, row by row.
    Full(Box<[[f64; MAX_JOINTS]; MAX_JOINTS]>),
}

/// The whole configuration file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The robot: joints, coupling, motors, limits, rigid-body model.
    pub robot: RobotConfig,
    /// Gains of the controller of eq. (35).
    pub controller: ControllerConfig,
    /// Friction observer, eqs. (5)-(7), and signal conditioning.
    pub observer: ObserverConfig,
    /// Friction energy monitor, eq. (19).
    #[serde(default)]
    pub energy: EnergyConfig,
    /// Link-side external torque observer, collision detection and reaction.
    #[serde(default)]
    pub collision: CollisionConfig,
    /// Friction compensation mode.
    #[serde(default)]
    pub compensation: CompensationConfig,
    /// Online friction identification and the drift alert.
    #[serde(default)]
    pub identification: IdentificationConfig,
    /// Built-in reference or external setpoint.
    #[serde(default)]
    pub trajectory: TrajectoryConfig,
    /// Loop timing and real-time setup.
    #[serde(default)]
    pub timing: TimingConfig,
    /// Sample acceptance and fault handling.
    #[serde(default)]
    pub safety: SafetyConfig,
    /// The simulated plant (hal-sim only).
    #[serde(default)]
    pub plant: PlantConfig,
}

/// `[robot]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Robot name; every service name is `frictiond/<name>/...`.
    #[serde(default = "default_robot_name")]
    pub name: String,
    /// Number of joints, 1 to 7. Optional: the URDF chain or the DH table gives it, and a value
    /// written here must agree. Filled in by validation.
    #[serde(default)]
    pub joints: u32,
    /// URDF file of the arm, relative to the configuration file; the chain runs from
    /// `base_link` to `tip_link`. Give this or `links`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urdf: Option<std::path::PathBuf>,
    /// The URDF link the chain starts from (fixed to the world).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_link: Option<String>,
    /// The URDF link the chain ends at (the flange); a payload sits in its frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip_link: Option<String>,
    /// Differentially coupled joint pairs, 1-based (eq. (26)).
    #[serde(default)]
    pub coupled_pairs: Vec<[usize; 2]>,
    /// Motor inertia J_m per motor, reflected through the gear [kg m^2] (Table I).
    pub j_m: Joints,
    /// Stiffness of each motor's elastic element, motor coordinates [Nm/rad]; K = T^-T K_m T^-1.
    pub k_m: Joints,
    /// Damping of each motor's elastic element, motor coordinates [Nm s/rad]; D = T^-T D_m T^-1.
    pub d_m: Joints,
    /// Nominal Coulomb friction f_c per motor [Nm] (Table I).
    pub f_c: Joints,
    /// Nominal viscous friction f_v per motor [Nm s/rad] (Table I).
    pub f_v: Joints,
    /// Motor torque limit per motor [Nm]. With a URDF, defaults to its `<limit effort>`.
    #[serde(default = "Joints::unset")]
    pub tau_max: Joints,
    /// Motor speed limit per motor [rad/s]. With a URDF, defaults to its `<limit velocity>`.
    #[serde(default = "Joints::unset")]
    pub speed_max: Joints,
    /// Gravity in the base frame [m/s^2].
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// The payload on the tip frame the controller's model includes (libfranka's `setLoad`);
    /// at run time the `load` service replaces it. Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload: Option<PayloadConfig>,
    /// How long a new payload takes to blend in [s] (no torque step).
    #[serde(default = "default_payload_blend_s")]
    pub payload_blend_s: f64,
    /// Rigid-body model as a DH table, one entry per link (1 to 7). Give this or `urdf`; with
    /// neither, the LWR-class arm of [`crate::dh::lwr_default_links`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub links: Option<Vec<Link>>,
}

/// A payload rigidly on the tip frame: what libfranka's `setLoad` takes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadConfig {
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass in the tip frame \[m\].
    #[serde(default)]
    pub com: [f64; 3],
    /// Inertia about the centre of mass, tip-frame axes, [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] [kg m^2].
    #[serde(default)]
    pub inertia: [f64; 6],
}

impl PayloadConfig {
    /// As inertial parameters in the tip frame.
    pub fn inertial(&self) -> crate::inertial::Inertial {
        crate::inertial::Inertial::from_elements(self.mass, self.com, self.inertia)
    }
}

fn default_payload_blend_s() -> f64 {
    0.5
}

/// `[controller]`: gains of eq. (35), link coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// Position gain K_P, diagonal [Nm/rad].
    pub k_p: Joints,
    /// Velocity gain K_D, diagonal [Nm s/rad].
    pub k_d: Joints,
    /// Torque feedback K_T = beta K (eq. (45)) [-]. Give this or `k_t`.
    pub beta: Option<f64>,
    /// Explicit torque feedback gain K_T; refused unless it equals beta K with beta > 0.
    pub k_t: Option<Gain>,
    /// Torque-derivative gain K_S, diagonal [Nm s/rad].
    pub k_s: Joints,
    /// Reference torque: g(q_d) as in eq. (35), or the full link dynamics of the reference.
    #[serde(default)]
    pub feedforward: Feedforward,
}

/// What the controller feeds forward for the reference.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Feedforward {
    /// g(q_d), the paper's eq. (35).
    #[default]
    Gravity,
    /// M(q_d) q_d'' + C(q_d, q_d') q_d' + g(q_d) and the motor inertia J q_d''.
    Dynamics,
}

impl Feedforward {
    /// The spelling used in files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Gravity => "gravity",
            Self::Dynamics => "dynamics",
        }
    }
}

/// `[observer]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObserverConfig {
    /// Observer gain L per motor [1/s] (Table I); bandwidth of eq. (7).
    pub l: Joints,
    /// Cutoff of the low-pass on the differentiated motor position [Hz].
    pub velocity_cutoff_hz: f64,
    /// Cutoff of the filtered derivative of the measured joint torque [Hz].
    pub torque_derivative_cutoff_hz: f64,
}

/// Reaction of the energy monitor when E_fric exceeds its threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Reaction {
    /// rho -> 0 for that motor.
    SwitchOff,
    /// rho reduced in proportion to the excess energy.
    ScaleDown,
}

impl Reaction {
    /// The spelling used in files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::SwitchOff => "switch-off",
            Self::ScaleDown => "scale-down",
        }
    }
}

/// `[energy]`: eq. (19) over a sliding window, per motor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnergyConfig {
    /// Monitor on or off.
    pub enabled: bool,
    /// Length of the sliding window t - t0 [s].
    pub window_s: f64,
    /// Positive threshold of E_fric per motor [J].
    pub threshold_j: Joints,
    /// What to do above the threshold.
    pub reaction: Reaction,
    /// Recovery starts once E_fric falls below hysteresis * threshold [-], in (0, 1).
    pub hysteresis: f64,
    /// Largest rate at which rho falls towards its target above the threshold [1/s].
    pub fall_rate: f64,
    /// Rate at which rho recovers towards 1 [1/s].
    pub recovery_rate: f64,
    /// A motor's reference counts as at rest once commanded slower than this... [rad/s]
    pub rest_speed: f64,
    /// ...for this long [s].
    pub rest_after_s: f64,
    /// At rest, a motor also trips when the energy generated since the rest began (within the
    /// window) exceeds this per motor [J]: a stick-slip at rest is a limit cycle.
    pub rest_threshold_j: Joints,
    /// Each trip within one rest lowers the ceiling rho recovers to by this factor, in (0, 1]
    /// (1: no lowering); the ceiling returns to 1 when the reference moves.
    pub retrip_factor: f64,
}

impl Default for EnergyConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            window_s: 2.0,
            // The shipped robot's (the rule: config/dlr-medical.toml).
            threshold_j: Joints::all([1.9e-3, 1.5e-3, 9.6e-3, 1.0e-2, 2.2e-3, 7.8e-4, 2.7e-3]),
            reaction: Reaction::SwitchOff,
            hysteresis: 0.5,
            fall_rate: 50.0,
            recovery_rate: 2.0,
            rest_speed: 3e-4,
            rest_after_s: 0.2,
            rest_threshold_j: Joints::splat(1e-4),
            retrip_factor: 0.5,
        }
    }
}

/// What frictiond does when a joint's external torque estimate passes its collision threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CollisionReaction {
    /// Flags and counters only; the reference goes on.
    Report,
    /// HOLD: the brakes hold the motors.
    Stop,
    /// Gravity compensation only: the arm yields to the contact.
    Gravity,
    /// tau_d = g(q) + K_R tau_ext_hat: the arm backs away from the contact.
    Reflex,
}

impl CollisionReaction {
    /// The spelling used in files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Report => "report",
            Self::Stop => "stop",
            Self::Gravity => "gravity",
            Self::Reflex => "reflex",
        }
    }
}

/// How a reaction ends once the contact is gone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Recovery {
    /// By itself, once every joint's estimate has stayed below its contact threshold for
    /// `release_s`.
    Auto,
    /// The same, and then only after an explicit acknowledge (`frictiond::Ack`); refused by
    /// validation until frictiond serves the ack service (docs/CONTRACT.md).
    Acknowledge,
}

/// `[collision]`: the link-side momentum observer (the paper's ref. [10]), detection with two
/// thresholds per joint, isolation and reaction (daemon/src/collision/).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollisionConfig {
    /// Observer and detection on or off (off: tau_ext_hat is 0 and nothing reacts).
    pub enabled: bool,
    /// Observer gain K_O per joint [1/s]: tau_ext_hat follows tau_ext through 1/(s/K_O + 1).
    pub k_o: Joints,
    /// Cutoff of the second-order low-pass on the link velocity q' (and on the known torques
    /// with it) [Hz].
    pub velocity_cutoff_hz: f64,
    /// Contact threshold per joint, the lower one [Nm].
    pub contact_nm: Joints,
    /// Collision threshold per joint, the upper one; it starts the reaction [Nm].
    pub collision_nm: Joints,
    /// A flag clears once |tau_ext_hat| falls below hysteresis * its threshold [-], in (0, 1).
    pub hysteresis: f64,
    /// A flag rises after |tau_ext_hat| has stayed above its threshold this long [s].
    pub min_duration_s: f64,
    /// What a collision does.
    pub reaction: CollisionReaction,
    /// Reflex gain K_R per joint [-]: tau_d = g(q) + K_R tau_ext_hat.
    pub k_r: Joints,
    /// The reaction's torque blends in over this time, from the command before it [s].
    pub entry_s: f64,
    /// How a reaction ends.
    pub recovery: Recovery,
    /// Every estimate below its contact threshold this long ends the reaction [s].
    pub release_s: f64,
}

impl Default for CollisionConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            k_o: Joints::splat(300.0),
            velocity_cutoff_hz: 30.0,
            // Generic; the shipped configurations set theirs by the rule (config/*.toml).
            contact_nm: Joints::splat(2.0),
            collision_nm: Joints::splat(4.0),
            hysteresis: 0.5,
            min_duration_s: 0.0005,
            // Flags only until the model is commissioned on the robot (config/dlr-medical.toml).
            reaction: CollisionReaction::Report,
            k_r: Joints::splat(1.0),
            entry_s: 0.01,
            recovery: Recovery::Auto,
            release_s: 1.0,
        }
    }
}

/// Friction compensation mode (Sec. VI compares all three).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CompensationMode {
    /// No compensation.
    None,
    /// f_c sgn(theta_m') + f_v theta_m' with the nominal values.
    Model,
    /// The friction observer, eq. (8).
    Observer,
    /// The online-identified model on the commanded velocity as feedforward, the observer on
    /// the residual (daemon/src/hybrid.rs).
    Hybrid,
}

impl CompensationMode {
    /// Parses the command-line spelling.
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "none" => Some(Self::None),
            "model" => Some(Self::Model),
            "observer" => Some(Self::Observer),
            "hybrid" => Some(Self::Hybrid),
            _ => None,
        }
    }

    /// The contract code (`COMPENSATION_*`).
    pub const fn code(self) -> u32 {
        match self {
            Self::None => frictiond_contract::COMPENSATION_NONE,
            Self::Model => frictiond_contract::COMPENSATION_MODEL,
            Self::Observer => frictiond_contract::COMPENSATION_OBSERVER,
            Self::Hybrid => frictiond_contract::COMPENSATION_HYBRID,
        }
    }

    /// The spelling used in files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Model => "model",
            Self::Observer => "observer",
            Self::Hybrid => "hybrid",
        }
    }
}

/// `[compensation]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CompensationConfig {
    /// The mode.
    pub mode: CompensationMode,
    /// Velocity below which the model's sgn(theta_m') is taken as 0 [rad/s].
    pub model_deadband: f64,
    /// Hybrid: the feedforward's sgn(theta_d') is the ramp clamp(theta_d' / band, -1, 1) of this
    /// commanded motor velocity [rad/s].
    pub hybrid_band: f64,
}

impl Default for CompensationConfig {
    fn default() -> Self {
        Self {
            mode: CompensationMode::Observer,
            model_deadband: 1e-3,
            hybrid_band: 5e-4,
        }
    }
}

/// `[identification]`: the friction model of eq. (4) identified online from the observer's
/// estimate (daemon/src/online_friction.rs), the hybrid feedforward's values and the drift
/// alert.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IdentificationConfig {
    /// Forgetting time constant of the recursive least squares: older observations weigh
    /// e^{-age / forgetting_s} [s].
    pub forgetting_s: f64,
    /// Observations only while |theta_m'| is above this (outside the Stribeck and pre-sliding
    /// region the model of eq. (4) does not describe) [rad/s].
    pub min_speed: f64,
    /// The alert: f_c or f_v beyond this fraction of its calibrated value [-].
    pub drift_alert: f64,
    /// ...for this long [s].
    pub drift_hold_s: f64,
}

impl Default for IdentificationConfig {
    fn default() -> Self {
        Self {
            forgetting_s: 3.0,
            min_speed: 0.04,
            drift_alert: 0.2,
            drift_hold_s: 1.0,
        }
    }
}

/// Which reference the controller follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TrajectoryKind {
    /// Hold the measured start pose.
    Hold,
    /// Sinusoid per joint about the start pose (Fig. 7).
    Periodic,
    /// Smooth moves between waypoints with dwell (Fig. 10).
    PointToPoint,
    /// The external setpoint service, holding the last one when it expires.
    Setpoint,
}

impl TrajectoryKind {
    /// The spelling used in files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Hold => "hold",
            Self::Periodic => "periodic",
            Self::PointToPoint => "point-to-point",
            Self::Setpoint => "setpoint",
        }
    }
}

/// `[trajectory]`; all built-in references are relative to the measured start pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrajectoryConfig {
    /// The reference.
    pub kind: TrajectoryKind,
    /// Parameters of `periodic`.
    pub periodic: PeriodicConfig,
    /// Parameters of `point-to-point`.
    pub point_to_point: PointToPointConfig,
}

impl Default for TrajectoryConfig {
    fn default() -> Self {
        Self {
            kind: TrajectoryKind::Hold,
            periodic: PeriodicConfig::default(),
            point_to_point: PointToPointConfig::default(),
        }
    }
}

/// `[trajectory.periodic]`: q_d = q_0 + r(t) a (sin(2 pi t / period + phase) - sin(phase)),
/// with r a quintic ramp from 0 to 1 over `ramp_s`, so q_d' starts at 0 (bumpless).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PeriodicConfig {
    /// Fade-in time of the amplitude [s]; 0: none.
    pub ramp_s: f64,
    /// Amplitude per joint [rad].
    pub amplitude: Joints,
    /// Period per joint [s].
    pub period_s: Joints,
    /// Phase per joint [rad].
    pub phase: Joints,
}

impl Default for PeriodicConfig {
    fn default() -> Self {
        Self {
            ramp_s: 1.0,
            amplitude: Joints::splat(0.2),
            period_s: Joints::splat(4.0),
            phase: Joints::splat(0.0),
        }
    }
}

/// Most waypoints of a point-to-point trajectory (the daemon keeps them inline, allocation-free).
pub const MAX_WAYPOINTS: usize = 16;

/// `[trajectory.point_to_point]`: quintic moves through waypoints (offsets from the start pose).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PointToPointConfig {
    /// Waypoints as offsets from the start pose [rad]; the cycle returns to the first.
    pub waypoints: Vec<Joints>,
    /// Duration of each move [s].
    pub move_s: f64,
    /// Rest at each waypoint [s].
    pub dwell_s: f64,
}

impl Default for PointToPointConfig {
    fn default() -> Self {
        Self {
            waypoints: vec![Joints::splat(0.0), Joints::splat(0.3)],
            move_s: 2.0,
            dwell_s: 2.0,
        }
    }
}

/// How the loop is clocked (docs/DESIGN.md, "Timing modes").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TimingMode {
    /// Fixed absolute-time grid, newest sample.
    Period,
    /// Wait on the sensor event with a 1.5-period deadline.
    Sample,
    /// One command per sample, time from sample stamps (simulation).
    Lockstep,
}

impl TimingMode {
    /// Parses the command-line spelling.
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "period" => Some(Self::Period),
            "sample" => Some(Self::Sample),
            "lockstep" => Some(Self::Lockstep),
            _ => None,
        }
    }

    /// The spelling used in files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Period => "period",
            Self::Sample => "sample",
            Self::Lockstep => "lockstep",
        }
    }
}

/// `[timing]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimingConfig {
    /// Control rate [Hz].
    pub rate_hz: f64,
    /// Clocking mode.
    pub mode: TimingMode,
    /// CPU to pin the loop to; none: do not pin.
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority, 1..=99.
    pub priority: u8,
    /// Refuse to run without SCHED_FIFO, mlockall and pinning.
    pub require_rt: bool,
    /// `sample` mode: poll this long before the expected sample instead of waiting; `lockstep`:
    /// frictiond and hal-sim each poll this long for the other's message before waiting on the
    /// event (on two CPUs; on one, a poll only delays the other) [us]; 0: off.
    pub spin_us: u32,
    /// `period` mode: lock the grid's phase to the bridge's sample stamps (falls back to a
    /// free-running grid while the stream is irregular).
    pub phase_lock: bool,
    /// `period` mode with `phase_lock`: wake this long after the sample's stamp, so the sample
    /// has been published [us].
    pub phase_lead_us: f64,
    /// `period` mode with `phase_lock`: the most the grid moves per cycle [us].
    pub phase_slew_us: f64,
    /// `lockstep` mode: a bridge silent this long is dead [s].
    pub lockstep_timeout_s: f64,
    /// LoopStats publish rate [Hz], at least 10.
    pub stats_hz: f64,
    /// Keyframe publish rate [Hz], at least 1: a recording replays from its first keyframe
    /// (docs/DESIGN.md, "Replay").
    pub keyframe_hz: f64,
}

impl Default for TimingConfig {
    fn default() -> Self {
        Self {
            rate_hz: 3000.0,
            mode: TimingMode::Period,
            cpu: None,
            priority: 80,
            require_rt: false,
            spin_us: 0,
            phase_lock: true,
            phase_lead_us: 10.0,
            phase_slew_us: 2.0,
            lockstep_timeout_s: 1.0,
            stats_hz: 20.0,
            keyframe_hz: 4.0,
        }
    }
}

/// `[safety]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SafetyConfig {
    /// FAULT after this many cycles without a new sample.
    pub stale_cycles: u32,
    /// FAULT after this many rejected samples in a row.
    pub reject_limit: u32,
    /// Leave FAULT for INIT by itself when valid samples return.
    pub auto_recovery: bool,
    /// Valid samples needed in INIT before ACTIVE.
    pub init_cycles: u32,
    /// Largest accepted |theta_m| per motor [rad].
    pub max_abs_theta_m: Joints,
    /// Largest accepted |tau| per joint, the sensor range [Nm].
    pub max_abs_tau: Joints,
    /// Time to ramp compensation out on SIGINT, SIGTERM, SIGHUP or SIGQUIT [s].
    pub shutdown_ramp_s: f64,
    /// Slack of the agreement between a sample's seq gap and stamp gap, for the bridge's
    /// timing jitter [s].
    pub stamp_tolerance_s: f64,
    /// FAULT after this many command publishes in a row failed.
    pub publish_fail_limit: u32,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            stale_cycles: 10,
            reject_limit: 5,
            auto_recovery: true,
            init_cycles: 10,
            max_abs_theta_m: Joints::splat(12.0),
            max_abs_tau: Joints::splat(400.0),
            shutdown_ramp_s: 0.05,
            stamp_tolerance_s: 0.05,
            publish_fail_limit: 10,
        }
    }
}

/// Friction model of the simulated motors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FrictionModel {
    /// f_c sgn(v) + f_v v with true sticking.
    CoulombViscous,
    /// Stribeck curve with stiction and true sticking.
    Stribeck,
    /// LuGre bristle model.
    Lugre,
}

impl FrictionModel {
    /// The spelling used in files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::CoulombViscous => "coulomb-viscous",
            Self::Stribeck => "stribeck",
            Self::Lugre => "lugre",
        }
    }
}

/// `[plant.drift_ramp]`: the friction of every motor rises linearly from `drift_factor` at
/// `start_s` to `factor x drift_factor` at `start_s + duration_s` of simulated time, and stays.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriftRamp {
    /// Start [s].
    pub start_s: f64,
    /// Length [s].
    pub duration_s: f64,
    /// Final factor on `drift_factor` [-].
    pub factor: f64,
}

impl DriftRamp {
    /// The factor at time `t` [s] on `drift_factor` [-].
    pub fn at(&self, t: f64) -> f64 {
        let x = ((t - self.start_s) / self.duration_s).clamp(0.0, 1.0);
        1.0 + (self.factor - 1.0) * x
    }
}

/// `[plant]`: the simulated robot of hal-sim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// Friction model.
    pub friction: FrictionModel,
    /// True friction = nominal Table I values times this (temperature drift) [-].
    pub drift_factor: Joints,
    /// A drift over time on top of `drift_factor` (wear, warming up); default: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub drift_ramp: Option<DriftRamp>,
    /// Stribeck: static over Coulomb friction f_s / f_c [-].
    pub stribeck_ratio: f64,
    /// Stribeck velocity v_s, motor side [rad/s].
    pub stribeck_velocity: f64,
    /// LuGre bristle stiffness sigma0 per motor [Nm/rad].
    pub lugre_sigma0: Joints,
    /// LuGre bristle damping sigma1 per motor [Nm s/rad].
    pub lugre_sigma1: Joints,
    /// Coulomb friction grows by this fraction of |tau| per Nm of joint torque [1/Nm]; 0: off.
    pub load_coefficient: f64,
    /// Encoder quantum of theta_m [rad]; 0: ideal.
    pub encoder_resolution: f64,
    /// Torque sensor noise, standard deviation [Nm].
    pub torque_noise: f64,
    /// Torque sensor offset per joint [Nm].
    pub torque_offset: Joints,
    /// Transport delay of whole samples [samples].
    pub delay_samples: u32,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Integration substeps per control period; rate_hz * substeps >= 10 kHz.
    pub substeps: u32,
    /// Brake after this many periods without a valid command.
    pub watchdog_periods: u32,
    /// Initial link pose q [rad].
    pub initial_q: Joints,
    /// The true payload on the tip frame, whatever the controller is told; default: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub payload: Option<PayloadConfig>,
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            friction: FrictionModel::Stribeck,
            drift_factor: Joints::splat(1.0),
            drift_ramp: None,
            stribeck_ratio: 1.5,
            stribeck_velocity: 0.02,
            lugre_sigma0: Joints::splat(1e4),
            lugre_sigma1: Joints::splat(10.0),
            load_coefficient: 0.0,
            encoder_resolution: 2.0 * std::f64::consts::PI / (1u64 << 20) as f64 / 160.0,
            torque_noise: 0.05,
            torque_offset: Joints::splat(0.0),
            delay_samples: 0,
            seed: 1,
            substeps: 4,
            watchdog_periods: 20,
            initial_q: Joints::all([0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0]),
            payload: None,
        }
    }
}

fn default_robot_name() -> String {
    "sim".into()
}

fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}
