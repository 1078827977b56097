//! One cycle of the daemon, decided without I/O: which sample counts, what the supervisor
//! makes of it, the controller's step, what to publish, and the loop's counters.
//!
//! The shell (`frictiond run`) receives, calls [`Cycle::decide`], publishes the command it
//! returns, and reports back with [`Cycle::finish`], which completes the telemetry and the
//! statistics. The same two calls run in the daemon, in unit tests and in offline replay
//! (`frictiond replay`); nothing here allocates, reads a clock or touches shared memory.
//!
//! ```
//! use frictiond::cycle::{Cycle, CycleInput, Published};
//! use frictiond::timing::Wake;
//! use frictiond_model::config::{from_toml, validate, TimingMode};
//! use frictiond_contract::{SensorSample, MODE_ACTIVE, MODE_HOLD};
//! let text = std::fs::read_to_string("../config/dlr-medical.toml").unwrap();
//! let mut config = from_toml(&text).unwrap();
//! config.timing.mode = TimingMode::Lockstep;
//! let mut cycle = Cycle::of(&validate(config).unwrap());
//! let mut sample = SensorSample::zeroed();
//! sample.n_joints = 7;
//! let mut modes = Vec::new();
//! for seq in 1..=12u64 {
//!     sample.seq = seq;
//!     sample.stamp_ns = seq * 333_333;
//!     let input = CycleInput { sample: Some((&sample, 1)), ..CycleInput::idle(Wake::default()) };
//!     let d = cycle.decide(&input);
//!     let cmd = d.command.unwrap(); // every sample is answered
//!     modes.push(cmd.mode);
//!     cycle.finish(d, Some(Published { at_ns: 0, ok: true }), 0);
//! }
//! assert_eq!(modes[0], MODE_HOLD); // INIT for `safety.init_cycles` samples
//! assert_eq!(modes[11], MODE_ACTIVE);
//! ```

use frictiond_contract::fields::Field;
use frictiond_contract::histogram::record;
use frictiond_contract::{
    Keyframe, Load, LoopStats, SensorSample, Setpoint, SetpointReject, Telemetry, TorqueCommand,
    FAULT_PUBLISH, KEYFRAME_WORDS, MAX_JOINTS, MODE_HOLD, TELEMETRY_ACK, TELEMETRY_LOAD,
    TELEMETRY_NO_STEP, TELEMETRY_PUBLISH_FAILED, TELEMETRY_SAMPLE, TELEMETRY_SETPOINT,
};
use frictiond_model::config::ValidConfig;

use crate::controller::{Controller, ControllerParams, StepInput, StepOutcome};
use crate::snapshot::{load_fields, save_fields, Reader, Snapshot, SnapshotError, Writer};
use crate::stream::Stream;
use crate::supervisor::{DaemonState, Observation, Supervisor, SupervisorConfig, Transition};
use crate::timing::{rules_of, signed_gap, MissingSample, TimingRules, Wake};
use crate::validate::SampleLimits;

/// Everything a [`Cycle`] is built from, in narrow parts.
#[derive(Debug, Clone)]
pub struct CycleParams {
    /// The controller's.
    pub controller: ControllerParams,
    /// The state machine's.
    pub supervisor: SupervisorConfig,
    /// What a sample must satisfy.
    pub limits: SampleLimits,
    /// What the timing mode means for a cycle.
    pub rules: TimingRules,
    /// Control period [ns].
    pub period_ns: u64,
    /// `LoopStats` are due every this many cycles.
    pub stats_every: u64,
    /// FAULT after this many failed command publishes in a row.
    pub publish_fail_limit: u32,
    /// Energy thresholds per motor, reported in `LoopStats` [J].
    pub e_fric_threshold: [f64; MAX_JOINTS],
    /// A keyframe is due every this many cycles (`timing.keyframe_hz`).
    pub keyframe_every: u64,
    /// The run every message carries (the daemon's start time [ns]; 0 offline).
    pub run_id: u64,
}

impl CycleParams {
    /// The parameters of a validated configuration.
    pub fn of(valid: &ValidConfig) -> Self {
        let c = &valid.config;
        Self {
            controller: ControllerParams::of(valid),
            supervisor: SupervisorConfig {
                stale_cycles: c.safety.stale_cycles,
                reject_limit: c.safety.reject_limit,
                init_cycles: c.safety.init_cycles,
                auto_recovery: c.safety.auto_recovery,
            },
            limits: SampleLimits::of(c),
            rules: rules_of(c.timing.mode),
            period_ns: (1e9 / c.timing.rate_hz).round() as u64,
            stats_every: (c.timing.rate_hz / c.timing.stats_hz).floor().max(1.0) as u64,
            publish_fail_limit: c.safety.publish_fail_limit,
            e_fric_threshold: c.energy.threshold_j.0,
            keyframe_every: (c.timing.rate_hz / c.timing.keyframe_hz).floor().max(1.0) as u64,
            run_id: 0,
        }
    }
}

/// What one cycle brought.
#[derive(Debug, Clone, Copy)]
pub struct CycleInput<'a> {
    /// The newest sensor sample, with the id of its iceoryx2 publisher (none: nothing new).
    pub sample: Option<(&'a SensorSample, u128)>,
    /// The newest setpoint, if one came.
    pub setpoint: Option<&'a Setpoint>,
    /// The newest load, if one came.
    pub load: Option<&'a Load>,
    /// An acknowledge came (`frictiond::Ack`: only its arrival counts).
    pub ack: bool,
    /// When the cycle woke.
    pub wake: Wake,
    /// Compensation scale of the shutdown ramp, 1 outside it ([`crate::shutdown`]).
    pub compensation_scale: f64,
}

impl CycleInput<'_> {
    /// A cycle with nothing new, at full compensation.
    pub fn idle(wake: Wake) -> Self {
        Self {
            sample: None,
            setpoint: None,
            load: None,
            ack: false,
            wake,
            compensation_scale: 1.0,
        }
    }
}

/// The decision of one cycle: what to publish now.
#[derive(Debug, Clone, Copy)]
pub struct Decision {
    /// The command to publish (stamp it when sending), or none: this cycle says nothing to the
    /// bridge (no sample and no change of state, or lockstep without a sample).
    pub command: Option<TorqueCommand>,
    /// The cycle's telemetry, completed by [`Cycle::finish`].
    pub telemetry: Telemetry,
    sampled_stamp_ns: Option<u64>,
    wake: Wake,
}

/// How the publish of a decided command went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Published {
    /// When it was sent, CLOCK_MONOTONIC [ns] (the command's stamp).
    pub at_ns: u64,
    /// Whether iceoryx2 took it.
    pub ok: bool,
}

/// The daemon's state from one cycle to the next: stream, supervisor, controller, counters.
#[derive(Debug, Clone)]
pub struct Cycle {
    controller: Controller,
    supervisor: Supervisor,
    stream: Stream,
    limits: SampleLimits,
    rules: TimingRules,
    period_ns: u64,
    stats_every: u64,
    keyframe_every: u64,
    stats: LoopStats,
    last_published_seq: u64,
    publish_fail_limit: u32,
    publish_fail_run: u32,
    /// Telemetry of the last cycle that ran the controller, repeated by ACTIVE cycles that do not.
    last_step: Telemetry,
}

impl Cycle {
    /// The daemon of `p`, before its first sample (INIT).
    pub fn new(p: &CycleParams) -> Self {
        let controller = Controller::new(&p.controller);
        let mut stats = LoopStats::zeroed();
        stats.n_joints = controller.n_joints();
        stats.period_ns = p.period_ns;
        stats.compensation = p.controller.mode.code();
        stats.timing = p.rules.code;
        stats.e_fric_threshold = p.e_fric_threshold;
        let online = &p.controller.online;
        stats.f_c_calibrated.copy_from_slice(online.f_c.as_slice());
        stats.f_v_calibrated.copy_from_slice(online.f_v.as_slice());
        stats.friction_drift_fraction = online.drift_alert;
        let collision = &p.controller.collision;
        stats
            .contact_threshold
            .copy_from_slice(collision.contact.as_slice());
        stats
            .collision_threshold
            .copy_from_slice(collision.collision.as_slice());
        stats.run_id = p.run_id;
        Self {
            controller,
            supervisor: Supervisor::new(p.supervisor),
            stream: Stream::new(p.supervisor.reject_limit),
            limits: p.limits,
            rules: p.rules,
            period_ns: p.period_ns,
            stats_every: p.stats_every,
            keyframe_every: p.keyframe_every,
            stats,
            last_published_seq: 0,
            publish_fail_limit: p.publish_fail_limit,
            publish_fail_run: 0,
            last_step: Telemetry::zeroed(),
        }
    }

    /// The daemon of a validated configuration ([`CycleParams::of`]).
    pub fn of(valid: &ValidConfig) -> Self {
        Self::new(&CycleParams::of(valid))
    }

    /// The period [ns].
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The supervisor's state.
    pub fn state(&self) -> DaemonState {
        self.supervisor.state()
    }

    /// The counters so far; the shell adds what only it knows (allocations, iceoryx2 errors,
    /// real-time setup, stamps) before publishing them.
    pub fn stats(&self) -> &LoopStats {
        &self.stats
    }

    /// Counts a cycle that ended after the next one was due.
    pub fn count_overrun(&mut self) {
        self.stats.overruns += 1;
    }

    /// Whether the statistics are due after the cycles so far (`timing.stats_hz`).
    pub fn stats_due(&self) -> bool {
        self.stats.cycles.is_multiple_of(self.stats_every)
    }

    /// Whether a keyframe is due after the cycles so far (`timing.keyframe_hz`).
    pub fn keyframe_due(&self) -> bool {
        self.stats.cycles.is_multiple_of(self.keyframe_every)
    }

    /// Writes the whole state into `kf` (its stamp and seq left to the caller): a fresh cycle of
    /// the same parameters that [`Cycle::restore`]s it continues exactly as this one. No
    /// allocation.
    pub fn save_keyframe(&self, kf: &mut Keyframe) -> Result<(), SnapshotError> {
        let mut w = Writer::new(&mut kf.state);
        self.save(&mut w);
        kf.words = w.finish()? as u32;
        kf.n_joints = self.stats.n_joints;
        kf.run_id = self.stats.run_id;
        kf.cycle = self.stats.cycles;
        Ok(())
    }

    /// Loads the state of `kf`, written by [`Cycle::save_keyframe`] of a cycle of the same
    /// parameters (a recording's configuration); on an error the cycle is unchanged.
    pub fn restore(&mut self, kf: &Keyframe) -> Result<(), SnapshotError> {
        let words = kf
            .state
            .get(..kf.words as usize)
            .ok_or(SnapshotError::Short(KEYFRAME_WORDS))?;
        let mut loaded = self.clone();
        let mut r = Reader::new(words);
        loaded.load(&mut r)?;
        r.finish()?;
        if loaded.stats.cycles != kf.cycle {
            return Err(SnapshotError::Invalid {
                at: 0,
                what: "the keyframe's cycle",
            });
        }
        // What follows from the state rather than being part of it: the arm's payload.
        loaded.controller.apply_load();
        loaded.report_derived();
        *self = loaded;
        Ok(())
    }

    /// What follows from the controller's state, into the statistics: the load in force and
    /// the online-identified friction.
    fn report_derived(&mut self) {
        let [f_c, f_v, f_c_sd, f_v_sd] = self.controller.friction_identified();
        for (to, from) in [
            (&mut self.stats.f_c_hat, f_c),
            (&mut self.stats.f_v_hat, f_v),
            (&mut self.stats.f_c_sd, f_c_sd),
            (&mut self.stats.f_v_sd, f_v_sd),
        ] {
            to.copy_from_slice(from.as_slice());
        }
        let (load, seq, blend) = self.controller.load_in_force();
        self.stats.load_seq = seq;
        self.stats.load_blend = blend;
        self.stats.load_mass = load.mass;
        self.stats.load_com = load.com.into();
        self.stats.load_inertia = load.elements();
    }

    /// Offers a setpoint that came to the controller while ACTIVE, counting every one not taken
    /// by reason (before ACTIVE there is no reference to take it).
    fn offer_setpoint(&mut self, setpoint: Option<&Setpoint>) {
        let Some(sp) = setpoint else { return };
        let taken = if self.supervisor.state() == DaemonState::Active {
            self.controller.offer_setpoint(sp)
        } else {
            Err(SetpointReject::Inactive)
        };
        if let Err(reason) = taken {
            self.stats.rejected_setpoints[reason.index()] += 1;
        }
    }

    /// The counters of events from a stepped cycle's telemetry, rising edges against the
    /// previous stepped cycle: energy trips per motor, friction drift alerts; the link side's
    /// contacts and collisions, the peak estimate, the reaction and the link.
    fn count_events(&mut self, tel: &Telemetry) {
        let s = &mut self.stats;
        s.energy_trips +=
            u64::from((tel.energy_tripped & !self.last_step.energy_tripped).count_ones());
        if tel.friction_drift != 0 && self.last_step.friction_drift == 0 {
            s.friction_drift_alerts += 1;
        }
        s.friction_drift = tel.friction_drift;
        if tel.contact != 0 && self.last_step.contact == 0 {
            s.contacts += 1;
        }
        if tel.collision != 0 && self.last_step.collision == 0 {
            s.collisions += 1;
        }
        for (peak, r) in s.tau_ext_peak.iter_mut().zip(&tel.tau_ext_hat) {
            *peak = peak.max(r.abs());
        }
        s.reaction = tel.reaction;
        if tel.contact_link != 0 {
            s.contact_link = tel.contact_link;
        }
    }

    fn count_transition(&mut self, t: Transition) {
        if t.entered_fault {
            self.stats.faults += 1;
        }
        if t.stale_episode {
            self.stats.stale_episodes += 1;
            // After a silence the next sample starts a new stream.
            self.stream.end();
        }
    }

    /// Decides the cycle on what arrived. Every sample is answered; without one, only a change
    /// of state is announced (never in lockstep, where the bridge expects exactly one command
    /// per sample, and where a cycle without a sample means the stream was lost).
    pub fn decide(&mut self, input: &CycleInput) -> Decision {
        let state_before = self.supervisor.state();
        // A load is taken in every state (it describes the arm, not the motion).
        if let Some(l) = input.load {
            if let Err(reason) = self.controller.offer_load(l) {
                self.stats.rejected_loads[reason.index()] += 1;
            }
        }
        // An acknowledge too: a reaction outlives faults and restarts (collision/reaction.rs).
        if input.ack && self.controller.acknowledge() {
            self.stats.acknowledged += 1;
        }
        let mut cmd = TorqueCommand::zeroed();
        cmd.n_joints = self.stats.n_joints;
        cmd.seq = self.last_published_seq;
        let mut tel = Telemetry::zeroed();
        let mut stepped = false;
        if let Some((s, publisher)) = input.sample {
            cmd.seq = s.seq;
            match self.stream.admit(publisher, s, &self.limits) {
                Ok(accepted) => {
                    if accepted.new_stream {
                        self.stats.streams += 1;
                        self.supervisor.new_stream();
                    }
                    self.stats.missed_samples += accepted.steps - 1;
                    let t = s.stamp_ns as f64 * 1e-9;
                    let tr = self.supervisor.observe(Observation::Sample {
                        valid: true,
                        status: s.status,
                    });
                    self.count_transition(tr);
                    if tr.entered_active {
                        // Bumpless: start at this sample, and answer it already (at rest).
                        self.controller.reset(s, t);
                    }
                    self.offer_setpoint(input.setpoint);
                    if self.supervisor.state() == DaemonState::Active {
                        let step = StepInput {
                            dt: accepted.steps as f64 * self.period_ns as f64 * 1e-9,
                            t,
                            now_ns: input.wake.at_ns,
                            compensation_scale: input.compensation_scale,
                        };
                        let out = self.controller.step(s, &step);
                        (cmd, tel) = (out.command, out.telemetry);
                        stepped = out.outcome == StepOutcome::Active;
                        if stepped {
                            self.count_events(&tel);
                            self.last_step = tel;
                        } else {
                            let tr = self.supervisor.controller_fault();
                            self.count_transition(tr);
                        }
                    }
                }
                Err(reason) => {
                    self.offer_setpoint(input.setpoint);
                    self.stats.rejected[reason.index()] += 1;
                    let tr = self.supervisor.observe(Observation::Sample {
                        valid: false,
                        status: s.status,
                    });
                    self.count_transition(tr);
                }
            }
        } else {
            self.offer_setpoint(input.setpoint);
            let tr = match self.rules.missing_sample {
                MissingSample::StreamLost => self.supervisor.stream_lost(),
                MissingSample::Silent => self.supervisor.observe(Observation::NoSample),
            };
            self.count_transition(tr);
        }
        let state = self.supervisor.state();
        let announce = state != state_before && self.rules.announce_state;
        let answered = input.sample.is_some() || announce;
        if !stepped {
            cmd.mode = state.idle_mode();
            cmd.fault = self.supervisor.fault_bits();
            cmd.u_m = [0.0; MAX_JOINTS];
            tel.n_joints = self.stats.n_joints;
            tel.seq = cmd.seq;
            tel.compensation = self.controller.mode().code();
            tel.mode = cmd.mode;
            tel.fault = cmd.fault;
            tel.flags = TELEMETRY_NO_STEP;
            if state == DaemonState::Active {
                // The estimates stand until the controller runs again; so does the torque,
                // unless this cycle answered with another command.
                let l = &self.last_step;
                (tel.q_d, tel.q_err, tel.tau_f_hat) = (l.q_d, l.q_err, l.tau_f_hat);
                (tel.tau_f_model, tel.e_fric, tel.rho) = (l.tau_f_model, l.e_fric, l.rho);
                (tel.tau_ext_hat, tel.contact, tel.collision) =
                    (l.tau_ext_hat, l.contact, l.collision);
                (tel.reaction, tel.contact_link) = (l.reaction, l.contact_link);
                tel.u_m = if answered { cmd.u_m } else { l.u_m };
            }
        }
        tel.state = state.code();
        // What came in, so that a recording replays every input of the cycle.
        tel.run_id = self.stats.run_id;
        tel.wake_ns = input.wake.at_ns;
        tel.compensation_scale = input.compensation_scale;
        if input.sample.is_some() {
            tel.flags |= TELEMETRY_SAMPLE;
        }
        if let Some(sp) = input.setpoint {
            tel.flags |= TELEMETRY_SETPOINT;
            tel.setpoint_seq = sp.seq;
        }
        if let Some(l) = input.load {
            tel.flags |= TELEMETRY_LOAD;
            tel.load_seq = l.seq;
        }
        if input.ack {
            tel.flags |= TELEMETRY_ACK;
        }
        self.report_derived();
        Decision {
            command: answered.then_some(cmd),
            telemetry: tel,
            sampled_stamp_ns: input.sample.map(|(s, _)| s.stamp_ns),
            wake: input.wake,
        }
    }

    /// Completes the cycle: how the command's publish went (none: there was no command), and
    /// the time the telemetry is stamped with [ns]. Returns the telemetry to publish. After
    /// `safety.publish_fail_limit` failed publishes in a row the daemon goes to FAULT.
    pub fn finish(
        &mut self,
        decision: Decision,
        published: Option<Published>,
        now_ns: u64,
    ) -> Telemetry {
        let mut tel = decision.telemetry;
        if let (Some(p), Some(cmd)) = (published, decision.command) {
            if p.ok {
                self.publish_fail_run = 0;
            } else {
                tel.flags |= TELEMETRY_PUBLISH_FAILED;
                self.publish_fail_run = self.publish_fail_run.saturating_add(1);
                let faulted = self.supervisor.fault_bits() & FAULT_PUBLISH != 0;
                if self.publish_fail_run >= self.publish_fail_limit && !faulted {
                    let tr = self.supervisor.publish_fault();
                    self.count_transition(tr);
                }
            }
            self.last_published_seq = cmd.seq;
            let age = match decision.sampled_stamp_ns {
                Some(stamp) if self.rules.host_stamps => signed_gap(p.at_ns, stamp),
                _ => 0,
            };
            tel.compute_ns = signed_gap(p.at_ns, decision.wake.at_ns);
            tel.sample_age_ns = age;
            record(&mut self.stats.compute, tel.compute_ns);
            record(&mut self.stats.sample_age, age);
        }
        // Wake latency and telemetry every cycle, sample or not.
        record(&mut self.stats.wake_latency, decision.wake.latency_ns);
        tel.stamp_ns = now_ns;
        tel.cycle = self.stats.cycles;
        tel.wake_latency_ns = decision.wake.latency_ns;
        tel.pacing = decision.wake.pacing;
        tel.phase_error_ns = decision.wake.phase_error_ns;
        self.stats.pacing = decision.wake.pacing;
        self.stats.cycles += 1;
        self.stats.state = self.supervisor.state().code();
        tel
    }

    /// The last word: HOLD with zero torque and the seq of the last answered sample (a bridge
    /// applies HOLD whatever its seq); stamp it when sending.
    pub fn hold(&self) -> TorqueCommand {
        let mut cmd = TorqueCommand::zeroed();
        cmd.n_joints = self.stats.n_joints;
        cmd.seq = self.last_published_seq;
        cmd.mode = MODE_HOLD;
        cmd
    }
}

/// The fields of the cycle's `LoopStats` that it keeps itself (the others come from the
/// configuration, or are timing the shell adds, or histograms replay does not compare).
fn counted(f: &Field) -> bool {
    f.counter.is_some()
        || matches!(
            f.name,
            "state" | "pacing" | "tau_ext_peak" | "reaction" | "contact_link" | "friction_drift"
        )
}

impl Snapshot for Cycle {
    fn save(&self, w: &mut Writer) {
        self.controller.save(w);
        self.supervisor.save(w);
        self.stream.save(w);
        save_fields(&self.stats, &counted, w);
        self.last_published_seq.save(w);
        self.publish_fail_run.save(w);
        self.last_step.save(w);
    }

    fn load(&mut self, r: &mut Reader) -> Result<(), SnapshotError> {
        self.controller.load(r)?;
        self.supervisor.load(r)?;
        self.stream.load(r)?;
        load_fields(&mut self.stats, &counted, r)?;
        self.last_published_seq.load(r)?;
        self.publish_fail_run.load(r)?;
        self.last_step.load(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use frictiond_contract::{
        FAULT_STALE, MODE_ACTIVE, MODE_FAULT, STATE_ACTIVE, STATE_FAULT, STATE_INIT, STATUS_ESTOP,
    };
    use frictiond_model::config::{from_toml, validate, Config, TimingMode};

    fn cycle(timing: TimingMode, edit: impl FnOnce(&mut Config)) -> (Cycle, Config) {
        let text = include_str!("../../config/dlr-medical.toml");
        let mut c = from_toml(text).unwrap();
        c.timing.mode = timing;
        edit(&mut c);
        (Cycle::of(&validate(c.clone()).unwrap()), c)
    }

    /// The shipped start pose, at rest, as a bridge would measure it.
    fn sample(seq: u64) -> SensorSample {
        let mut s = SensorSample::zeroed();
        s.n_joints = 7;
        s.seq = seq;
        s.stamp_ns = seq * 333_333;
        s
    }

    /// Runs one cycle on `s` (from publisher `pub_id`) with a publish that `ok`s; the command.
    fn run(
        c: &mut Cycle,
        s: Option<&SensorSample>,
        pub_id: u128,
        ok: bool,
    ) -> Option<TorqueCommand> {
        let wake = Wake {
            at_ns: s.map_or(0, |s| s.stamp_ns),
            ..Wake::default()
        };
        let input = CycleInput {
            sample: s.map(|s| (s, pub_id)),
            ..CycleInput::idle(wake)
        };
        let d = c.decide(&input);
        let cmd = d.command;
        let published = cmd.map(|_| Published {
            at_ns: wake.at_ns + 1_000,
            ok,
        });
        let state = c.state().code();
        let tel = c.finish(d, published, wake.at_ns + 2_000);
        assert_eq!(
            tel.state, state,
            "telemetry reports the state the command was decided in"
        );
        cmd
    }

    #[test]
    fn init_cycles_of_valid_samples_make_it_active_and_every_sample_is_answered() {
        let (mut c, cfg) = cycle(TimingMode::Period, |_| {});
        let n = u64::from(cfg.safety.init_cycles);
        for seq in 1..=n + 3 {
            let cmd = run(&mut c, Some(&sample(seq)), 7, true).expect("answered");
            assert_eq!(cmd.seq, seq);
            let active = seq >= n;
            assert_eq!(
                cmd.mode,
                if active { MODE_ACTIVE } else { MODE_HOLD },
                "seq {seq}"
            );
            assert!(cmd.u_m.iter().all(|u| u.is_finite()));
        }
        assert_eq!(c.stats().cycles, n + 3);
        assert_eq!(
            c.stats().compute.count,
            n + 3,
            "compute time per answered sample"
        );
    }

    #[test]
    fn a_stale_stream_faults_once_and_announces_it_outside_lockstep_only() {
        for timing in [TimingMode::Period, TimingMode::Lockstep] {
            let (mut c, cfg) = cycle(timing, |_| {});
            for seq in 1..=20 {
                run(&mut c, Some(&sample(seq)), 7, true);
            }
            assert_eq!(c.state().code(), STATE_ACTIVE);
            let mut announced = Vec::new();
            for _ in 0..cfg.safety.stale_cycles + 5 {
                announced.extend(run(&mut c, None, 7, true));
            }
            assert_eq!(c.state().code(), STATE_FAULT, "{timing:?}");
            assert_eq!(c.stats().stale_episodes, 1);
            assert_eq!(c.stats().faults, 1);
            if timing == TimingMode::Lockstep {
                assert!(announced.is_empty(), "lockstep answers samples only");
            } else {
                assert_eq!(announced.len(), 1, "the change of state, once");
                assert_eq!(announced[0].mode, MODE_FAULT);
                assert_eq!(announced[0].fault, FAULT_STALE);
                assert_eq!(announced[0].seq, 20, "the last answered sample's seq");
            }
            // A sample after the silence starts a new stream and recovers through INIT.
            run(&mut c, Some(&sample(40)), 7, true);
            assert_eq!(c.state().code(), STATE_INIT);
            assert_eq!(c.stats().streams, 2);
        }
    }

    #[test]
    fn failed_publishes_in_a_row_fault_after_the_limit_and_recover() {
        let (mut c, cfg) = cycle(TimingMode::Period, |_| {});
        let limit = u64::from(cfg.safety.publish_fail_limit);
        let mut seq = 0;
        let mut next = || {
            seq += 1;
            sample(seq)
        };
        for _ in 0..20 {
            run(&mut c, Some(&next()), 7, true);
        }
        // One short of the limit, then a success: the run starts again.
        for _ in 0..limit - 1 {
            run(&mut c, Some(&next()), 7, false);
        }
        run(&mut c, Some(&next()), 7, true);
        assert_eq!(c.state().code(), STATE_ACTIVE);
        for k in 1..=limit {
            let cmd = run(&mut c, Some(&next()), 7, false).unwrap();
            assert_eq!(c.state().code() == STATE_FAULT, k == limit, "failure {k}");
            assert_eq!(
                cmd.mode, MODE_ACTIVE,
                "decided before the failure was known"
            );
        }
        assert_eq!(c.stats().faults, 1);
        // The next valid sample recovers through INIT: no ACTIVE torque for init_cycles, and
        // the limit counts afresh.
        let cmd = run(&mut c, Some(&next()), 7, true).unwrap();
        assert_eq!(cmd.mode, MODE_HOLD);
        assert_eq!(c.state().code(), STATE_INIT);
    }

    #[test]
    fn a_new_publisher_restarts_from_any_seq_and_an_estop_faults() {
        let (mut c, cfg) = cycle(TimingMode::Period, |_| {});
        for seq in 1..=30 {
            run(&mut c, Some(&sample(seq)), 7, true);
        }
        let n = u64::from(cfg.safety.init_cycles);
        for seq in 1..=n {
            let cmd = run(&mut c, Some(&sample(seq)), 8, true).unwrap();
            assert_eq!(
                cmd.mode == MODE_ACTIVE,
                seq == n,
                "seq {seq} of the new bridge"
            );
        }
        assert_eq!(c.stats().streams, 2);
        let mut s = sample(n + 1);
        s.status = STATUS_ESTOP;
        let cmd = run(&mut c, Some(&s), 8, true).unwrap();
        assert_eq!(cmd.mode, MODE_FAULT);
    }

    /// One cycle on `s`, publish ok: the command and the telemetry.
    fn cycle_tel(c: &mut Cycle, s: Option<&SensorSample>) -> (Option<TorqueCommand>, Telemetry) {
        let wake = Wake {
            at_ns: s.map_or(0, |s| s.stamp_ns),
            ..Wake::default()
        };
        let d = c.decide(&CycleInput {
            sample: s.map(|s| (s, 7)),
            ..CycleInput::idle(wake)
        });
        let cmd = d.command;
        let published = cmd.map(|_| Published {
            at_ns: wake.at_ns,
            ok: true,
        });
        (cmd, c.finish(d, published, wake.at_ns))
    }

    #[test]
    fn a_cycle_without_a_step_says_so_and_while_active_repeats_the_last_estimates() {
        let (mut c, cfg) = cycle(TimingMode::Period, |_| {});
        // A pose away from zero, so that the estimates and the torque are not zero.
        let posed = |seq| {
            let mut s = sample(seq);
            s.theta_m = [0.1, 0.5, 0.4, -0.9, -1.1, 0.4, 0.6];
            s.tau = [0.5, -30.0, 2.0, 10.0, 1.0, -0.2, 0.1];
            s
        };
        let (_, init) = cycle_tel(&mut c, Some(&posed(1)));
        assert_eq!(
            (init.state, init.flags),
            (STATE_INIT, TELEMETRY_NO_STEP | TELEMETRY_SAMPLE)
        );
        let n = u64::from(cfg.safety.init_cycles);
        for seq in 2..=n + 5 {
            cycle_tel(&mut c, Some(&posed(seq)));
        }
        let (_, stepped) = cycle_tel(&mut c, Some(&posed(n + 6)));
        assert_eq!(
            (stepped.state, stepped.flags),
            (STATE_ACTIVE, TELEMETRY_SAMPLE)
        );
        assert!(stepped.rho.iter().all(|&r| r == 1.0), "compensation on");
        assert!(stepped.u_m.iter().any(|&u| u != 0.0));
        let estimates = |t: &Telemetry| {
            (
                t.q_d,
                t.q_err,
                t.tau_f_hat,
                t.tau_f_model,
                t.e_fric,
                t.rho,
                t.u_m,
            )
        };
        for _ in 0..3 {
            let (cmd, held) = cycle_tel(&mut c, None);
            assert!(cmd.is_none());
            assert_eq!((held.state, held.flags), (STATE_ACTIVE, TELEMETRY_NO_STEP));
            assert_eq!(held.seq, stepped.seq);
            assert_eq!(estimates(&held), estimates(&stepped));
        }
        // An E-stop: FAULT, no compensation acts, and the telemetry says so.
        let mut s = posed(n + 7);
        s.status = STATUS_ESTOP;
        let (cmd, fault) = cycle_tel(&mut c, Some(&s));
        assert_eq!(cmd.map(|c| c.mode), Some(MODE_FAULT));
        assert_eq!(
            (fault.state, fault.flags),
            (STATE_FAULT, TELEMETRY_NO_STEP | TELEMETRY_SAMPLE)
        );
        assert_eq!(
            (fault.rho, fault.u_m),
            ([0.0; MAX_JOINTS], [0.0; MAX_JOINTS])
        );
    }

    #[test]
    fn rejected_samples_are_counted_by_reason_and_answered_without_torque() {
        let (mut c, _) = cycle(TimingMode::Sample, |_| {});
        for seq in 1..=20 {
            run(&mut c, Some(&sample(seq)), 7, true);
        }
        let mut s = sample(21);
        s.tau[3] = f64::NAN;
        let cmd = run(&mut c, Some(&s), 7, true).unwrap();
        assert_eq!(cmd.mode, MODE_HOLD, "no torque on a rejected sample");
        assert!(cmd.u_m.iter().all(|u| *u == 0.0));
        assert_eq!(
            c.state().code(),
            STATE_ACTIVE,
            "one rejection is not a fault"
        );
        let reason = frictiond_contract::RejectReason::NonFinite;
        assert_eq!(c.stats().rejected[reason.index()], 1);
    }

    #[test]
    fn the_last_word_is_hold_with_the_last_answered_seq() {
        let (mut c, _) = cycle(TimingMode::Period, |_| {});
        for seq in 1..=15 {
            run(&mut c, Some(&sample(seq)), 7, true);
        }
        let hold = c.hold();
        assert_eq!((hold.mode, hold.seq), (MODE_HOLD, 15));
        assert!(hold.u_m.iter().all(|u| *u == 0.0));
    }

    /// A keyframe holds the whole state: restored into a fresh cycle of the same parameters at
    /// any point (INIT, ACTIVE with setpoints, after rejections, FAULT, a resumed trajectory),
    /// the restored cycle is field for field the same (its Debug text: every field, floats to
    /// the bit), and it then decides exactly as the original for the next cycles.
    #[test]
    fn a_keyframe_restores_the_whole_state_at_any_point() {
        let (_, cfg) = cycle(TimingMode::Period, |_| {});
        let mut cfg = cfg;
        cfg.trajectory.kind = frictiond_model::config::TrajectoryKind::Setpoint;
        let params = CycleParams {
            run_id: 42,
            ..CycleParams::of(&validate(cfg).unwrap())
        };
        let mut c = Cycle::new(&params);
        let input_of = |k: u64| {
            let mut s = sample(k);
            s.theta_m = [0.1, 0.5, 0.4, -0.9, -1.1, 0.4, 0.6];
            s.theta_m[0] += 1e-4 * (k as f64 * 0.1).sin();
            s.tau = [0.5, -30.0, 2.0, 10.0, 1.0, -0.2, 0.1];
            match k {
                50 | 51 => s.tau[2] = f64::NAN, // rejected
                120 => s.status = STATUS_ESTOP, // FAULT, then recovery
                _ => {}
            }
            let mut sp = Setpoint::zeroed();
            sp.n_joints = 7;
            sp.seq = k;
            sp.stamp_ns = s.stamp_ns;
            sp.valid_for_ns = 1_000_000;
            sp.q_d = [0.01; 7];
            // A load mid-blend at any keyframe: 1.5 kg every 40 cycles, alternating with none.
            let mut l = Load::zeroed();
            (l.n_joints, l.seq, l.stamp_ns) = (7, k / 40 + 1, s.stamp_ns);
            l.mass = if (k / 40).is_multiple_of(2) { 1.5 } else { 0.0 };
            l.com = [0.0, 0.0, 0.05];
            (s, sp, l)
        };
        let step = |c: &mut Cycle, k: u64| {
            let (s, sp, l) = input_of(k);
            let input = CycleInput {
                sample: (!k.is_multiple_of(13)).then_some((&s, 7)),
                setpoint: (k.is_multiple_of(5)).then_some(&sp),
                load: (k.is_multiple_of(40)).then_some(&l),
                ack: k.is_multiple_of(17),
                wake: Wake {
                    at_ns: s.stamp_ns + 1_000,
                    ..Wake::default()
                },
                compensation_scale: if k > 250 { 0.5 } else { 1.0 },
            };
            let d = c.decide(&input);
            let cmd = d.command;
            let published = cmd.map(|_| Published {
                at_ns: s.stamp_ns + 2_000,
                ok: !k.is_multiple_of(31),
            });
            (cmd, c.finish(d, published, s.stamp_ns + 3_000))
        };
        let mut kf = Keyframe::zeroed();
        for k in 1..=300u64 {
            step(&mut c, k);
            if k % 37 == 0 {
                c.save_keyframe(&mut kf).unwrap();
                assert!(kf.words as usize <= KEYFRAME_WORDS);
                let mut restored = Cycle::new(&params);
                restored.restore(&kf).unwrap();
                assert_eq!(
                    format!("{restored:?}"),
                    format!("{:?}", without_histograms(&c)),
                    "cycle {k}"
                );
                let mut original = c.clone();
                for j in k + 1..k + 40 {
                    let (a, ta) = step(&mut original, j);
                    let (b, tb) = step(&mut restored, j);
                    assert_eq!(format!("{a:?}{ta:?}"), format!("{b:?}{tb:?}"), "cycle {j}");
                }
            }
        }
        assert!(c.stats().faults >= 1 && c.stats().rejected_setpoints.iter().sum::<u64>() > 0);
        println!("keyframe: {} of {KEYFRAME_WORDS} words", kf.words);
    }

    #[test]
    fn a_keyframe_of_garbage_is_refused_and_leaves_the_cycle_as_it_was() {
        let (mut c, _) = cycle(TimingMode::Lockstep, |_| {});
        for seq in 1..=30 {
            run(&mut c, Some(&sample(seq)), 7, true);
        }
        let before = format!("{:?}", without_histograms(&c));
        let mut kf = Keyframe::zeroed();
        c.save_keyframe(&mut kf).unwrap();
        let fresh = || cycle(TimingMode::Lockstep, |_| {}).0;
        for (what, edit) in [
            (
                "too short",
                Box::new(|k: &mut Keyframe| k.words -= 1) as Box<dyn Fn(&mut Keyframe)>,
            ),
            ("too long", Box::new(|k: &mut Keyframe| k.words += 1)),
            (
                "past the end",
                Box::new(|k: &mut Keyframe| k.words = u32::MAX),
            ),
            (
                "a bad state code",
                Box::new(|k: &mut Keyframe| {
                    k.state.iter_mut().for_each(|w| {
                        if *w == 1 {
                            *w = 9
                        }
                    })
                }),
            ),
            ("another cycle", Box::new(|k: &mut Keyframe| k.cycle += 1)),
        ] {
            let mut bad = kf;
            edit(&mut bad);
            let mut f = fresh();
            let untouched = format!("{f:?}");
            assert!(f.restore(&bad).is_err(), "{what}");
            assert_eq!(format!("{f:?}"), untouched, "{what}: unchanged");
        }
        let mut f = fresh();
        f.restore(&kf).unwrap();
        assert_eq!(format!("{f:?}"), before);
    }

    /// `c` with empty histograms: keyframes leave them out, as replay does not compare
    /// `LoopStats`.
    fn without_histograms(c: &Cycle) -> Cycle {
        let mut c = c.clone();
        let zero = LoopStats::zeroed();
        c.stats.wake_latency = zero.wake_latency;
        c.stats.compute = zero.compute;
        c.stats.sample_age = zero.sample_age;
        c
    }
}
