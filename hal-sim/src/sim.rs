//! One simulated hardware cycle without any I/O: the plant, its sensors, the transport delay,
//! fault injection and the watchdog, with the counters of the exit summary.
//!
//! Each control period the shell calls [`Simulator::acquire`] (take the sample of the current
//! state; it returns what to publish now and the ground truth), then hands the command meant for
//! this period to [`Simulator::advance`], which steps the plant over the period. Cycle c starts
//! at simulated time c / rate; the sample taken in it gets seq c + 1 (before injection) and is
//! published `plant.delay_samples` cycles later. Its `applied_seq` names the command that
//! acted over the period it closes: in lockstep the one answering the previous sample, in real
//! time (a command arrives during the period after its sample and acts from the next tick) the
//! one before that.
//!
//! ```
//! use frictiond_model::config::parse;
//! use frictiond_contract::{TorqueCommand, MODE_ACTIVE, STATUS_BRAKES};
//! use hal_sim::sim::Simulator;
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/dlr-medical.toml")).unwrap();
//! let mut sim = Simulator::new(&parse(&text).unwrap(), &[]).unwrap();
//! let (samples, truth) = sim.acquire(0);
//! assert_eq!((samples.len(), samples[0].seq, truth.seq), (1, 1, 1));
//! assert_eq!(samples[0].status, STATUS_BRAKES); // no command yet
//! let mut cmd = TorqueCommand::zeroed();
//! (cmd.n_joints, cmd.seq, cmd.mode) = (7, 1, MODE_ACTIVE);
//! sim.advance(Some(&cmd)).unwrap();
//! assert_eq!(sim.acquire(sim.sim_time_ns()).0[0].status, 0);
//! assert_eq!(sim.counters().commands_applied, 1);
//! ```

use frictiond_contract::{
    SensorSample, SimTruth, TorqueCommand, APPLIED_NONE, MAX_JOINTS, MODE_ACTIVE, MODE_HOLD,
    SIM_BRAKED, SIM_INJECTING, STATUS_BRAKES,
};
use frictiond_model::config::ValidConfig;
use frictiond_model::dynamics::V7;
use frictiond_model::inertial::Inertial;

use crate::faults::{Fault, Injector};
use crate::forces::{ExternalForce, Forces};
use crate::friction::Friction;
use crate::plant::{Plant, PlantError, PlantState, Prepared};
use crate::sensors::{DelayLine, Sensors};
use crate::watchdog::Watchdog;

/// What happened so far, for the exit summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Control periods simulated.
    pub cycles: u64,
    /// Sensor samples published.
    pub samples_published: u64,
    /// Valid ACTIVE commands applied.
    pub commands_applied: u64,
    /// ACTIVE commands not applied: computed from an older sample than allowed, or for a seq
    /// never published (see [`Simulator::is_fresh`]).
    pub late: u64,
    /// HOLD commands applied.
    pub holds: u64,
    /// Periods in which the command for the last published sample did not arrive.
    pub missing: u64,
    /// Malformed commands (wrong abi_version or n_joints, unknown mode, non-finite u_m).
    pub malformed: u64,
    /// Times the watchdog braked (timeout, FAULT, malformed).
    pub watchdog_trips: u64,
    /// Fault events started.
    pub fault_events: u64,
    /// Samples changed, lost or delayed by fault injection.
    pub samples_injected: u64,
    /// Real-time cycles that started after their deadline.
    pub overruns: u64,
}

/// The simulated robot behind the bridge.
#[derive(Debug, Clone)]
pub struct Simulator {
    plant: Plant,
    state: PlantState,
    /// The first substep's command-free part for `state`, when computed ahead (`prepare`).
    prepared: Option<Prepared>,
    sensors: Sensors,
    delay: DelayLine<SensorSample>,
    injector: Injector,
    watchdog: Watchdog,
    n_joints: u32,
    rate_hz: f64,
    cycle: u64,
    brake_status: u32,
    /// `seq` of the command acting over the current period, for the next sample.
    acting_seq: u64,
    newest_seq: Option<u64>,
    outbox: Vec<SensorSample>,
    counters: Counters,
    forces: Forces,
    /// `plant.drift_ramp`: the friction's factor over simulated time.
    drift_ramp: Option<frictiond_model::config::DriftRamp>,
}

fn array(v: &V7) -> [f64; MAX_JOINTS] {
    let mut a = [0.0; MAX_JOINTS];
    a.copy_from_slice(v.as_slice());
    a
}

impl Simulator {
    /// The robot of `config` at rest at `plant.initial_q`, springs carrying gravity, brakes on.
    pub fn new(config: &ValidConfig, faults: &[Fault]) -> Result<Self, PlantError> {
        let c = &config.config;
        let p = &c.plant;
        let rate_hz = c.timing.rate_hz;
        // The plant carries the true payload (plant.payload), not what the controller is told.
        let mut model = config.model.clone();
        let truth = p.payload.map_or(Inertial::ZERO, |l| l.inertial());
        model.arm.set_payload(&truth);
        let plant = Plant::new(
            &model,
            Friction::from_config(&config.model, p),
            1.0 / rate_hz,
            p.substeps,
        )?;
        let state = plant.rest_state(&V7::from_column_slice(&p.initial_q.0));
        let n = c.robot.joints as usize;
        let injector = Injector::new(faults, rate_hz, p.seed);
        Ok(Self {
            outbox: Vec::with_capacity(injector.burst_capacity()),
            sensors: Sensors::new(
                n,
                p.encoder_resolution,
                p.torque_noise,
                p.torque_offset.0,
                p.seed,
            ),
            delay: DelayLine::new(p.delay_samples as usize),
            watchdog: Watchdog::new(n, config.model.tau_max, p.watchdog_periods),
            injector,
            n_joints: c.robot.joints,
            rate_hz,
            cycle: 0,
            // Braked until the first ACTIVE command (see `watchdog`).
            brake_status: SIM_BRAKED,
            acting_seq: APPLIED_NONE,
            newest_seq: None,
            counters: Counters::default(),
            plant,
            state,
            prepared: None,
            forces: Forces::none(),
            drift_ramp: p.drift_ramp,
        })
    }

    /// The same with the scenario's external forces on the links.
    pub fn with_forces(mut self, forces: Vec<ExternalForce>) -> Self {
        self.forces = Forces::new(forces);
        self
    }

    /// Computes what the next [`Simulator::advance`] can before it has the command (the first
    /// substep's dynamics and factorisation), so that lockstep does it while the controller
    /// computes. The period's result does not change by a bit.
    pub fn prepare(&mut self) -> Result<(), PlantError> {
        self.prepared = Some(self.plant.prepare(&self.state)?);
        Ok(())
    }

    /// The current state.
    pub fn state(&self) -> &PlantState {
        &self.state
    }

    /// Cycles simulated so far.
    pub fn cycle(&self) -> u64 {
        self.cycle
    }

    /// Simulated time of the current state \[ns\].
    pub fn sim_time_ns(&self) -> u64 {
        (self.cycle as f64 * 1e9 / self.rate_hz).round() as u64
    }

    /// The seq of the newest published sample.
    pub fn newest_seq(&self) -> Option<u64> {
        self.newest_seq
    }

    /// The counters.
    pub fn counters(&self) -> Counters {
        Counters {
            watchdog_trips: self.watchdog.trips(),
            fault_events: self.injector.events(),
            samples_injected: self.injector.affected(),
            cycles: self.cycle,
            ..self.counters
        }
    }

    /// Counts a command that came late (or for an unknown sample) and was not used.
    pub fn count_late(&mut self) {
        self.counters.late += 1;
    }

    /// Counts a period whose command did not arrive.
    pub fn count_missing(&mut self) {
        self.counters.missing += 1;
    }

    /// Counts a real-time cycle that started after its deadline.
    pub fn count_overrun(&mut self) {
        self.counters.overruns += 1;
    }

    /// Whether `cmd` may act now (docs/CONTRACT.md, "Fresh commands"). A command that is not
    /// ACTIVE always may: HOLD and FAULT only take torque away, and the watchdog brakes on a
    /// malformed mode. An ACTIVE command must answer the newest published sample, or in real
    /// time the one before it (a command arrives during the period after its sample).
    pub fn is_fresh(&self, cmd: &TorqueCommand, real_time: bool) -> bool {
        if cmd.mode != MODE_ACTIVE {
            return true;
        }
        match self.newest_seq {
            Some(n) => cmd.seq == n || (real_time && n.checked_sub(1) == Some(cmd.seq)),
            None => false,
        }
    }

    /// Takes the sample of the current state, stamped `stamp_ns` (acquisition time), and returns
    /// the samples to publish now (after transport delay and fault injection; none, one, or a
    /// burst) and the ground truth of the current state.
    pub fn acquire(&mut self, stamp_ns: u64) -> (&[SensorSample], SimTruth) {
        // The external forces at the start of this period act over it.
        let t = self.cycle as f64 / self.rate_hz;
        let (tau_ext, f_ext) = self.forces.evaluate(t, self.plant.arm(), &self.state.q);
        self.state.tau_ext = tau_ext;
        let s = &self.state;
        let tau = self.plant.tau(s);
        let (theta_m, tau_meas) = self.sensors.measure(&s.theta_m, &tau);
        let seq = self.cycle + 1;
        let sample = SensorSample {
            n_joints: self.n_joints,
            seq,
            stamp_ns,
            applied_seq: self.acting_seq,
            theta_m,
            tau: tau_meas,
            status: if self.brake_status & SIM_BRAKED != 0 {
                STATUS_BRAKES
            } else {
                0
            },
            ..SensorSample::zeroed()
        };
        let delayed = self.delay.push(sample);
        self.injector.apply(self.cycle, delayed, &mut self.outbox);
        if let Some(last) = self.outbox.last() {
            self.newest_seq = Some(last.seq);
            self.counters.samples_published += self.outbox.len() as u64;
        }
        let injecting = if self.injector.active(self.cycle) {
            SIM_INJECTING
        } else {
            0
        };
        let truth = SimTruth {
            n_joints: self.n_joints,
            seq,
            stamp_ns: self.sim_time_ns(),
            q: array(&s.q),
            q_dot: array(&s.q_dot),
            theta_m: array(&s.theta_m),
            theta_m_dot: array(&s.theta_m_dot),
            tau: array(&tau),
            tau_f: array(&s.tau_f),
            friction_state: array(&s.z),
            tau_ext: array(&tau_ext),
            f_ext,
            stuck: s.stuck,
            status: self.brake_status | injecting,
            ..SimTruth::zeroed()
        };
        (&self.outbox, truth)
    }

    /// Steps the plant over one period with the command meant for it (none: it did not arrive).
    pub fn advance(&mut self, cmd: Option<&TorqueCommand>) -> Result<(), PlantError> {
        let out = self.watchdog.period(cmd);
        self.counters.holds += u64::from(cmd.is_some_and(|c| c.mode == MODE_HOLD));
        self.counters.malformed += u64::from(out.malformed.is_some());
        self.counters.commands_applied += u64::from(out.applied);
        self.brake_status = out.status;
        self.acting_seq = out.acting_seq;
        if let Some(ramp) = &self.drift_ramp {
            self.plant
                .scale_friction(ramp.at(self.cycle as f64 / self.rate_hz));
        }
        match self.prepared.take() {
            Some(first) => {
                self.plant
                    .step_prepared(&mut self.state, &first, &out.u_m, out.brakes)?
            }
            None => self.plant.step(&mut self.state, &out.u_m, out.brakes)?,
        }
        self.cycle += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use frictiond_contract::MODE_ACTIVE;

    fn config(edit: impl FnOnce(&mut frictiond_model::config::Config)) -> ValidConfig {
        let text = include_str!("../../config/dlr-medical.toml");
        let mut c = frictiond_model::config::parse(text).unwrap().config;
        edit(&mut c);
        frictiond_model::config::validate(c).unwrap()
    }

    fn command(seq: u64) -> TorqueCommand {
        TorqueCommand {
            n_joints: 7,
            seq,
            mode: MODE_ACTIVE,
            ..TorqueCommand::zeroed()
        }
    }

    #[test]
    fn transport_delay_publishes_each_sample_d_cycles_late_with_its_stamp() {
        let mut sim = Simulator::new(&config(|c| c.plant.delay_samples = 3), &[]).unwrap();
        let mut published = Vec::new();
        for cycle in 0..6u64 {
            let (samples, truth) = sim.acquire(sim.sim_time_ns());
            assert_eq!(truth.seq, cycle + 1);
            published.push(samples.first().map(|s| (s.seq, s.stamp_ns)));
            sim.advance(None).unwrap();
        }
        let ns = |c: u64| (c as f64 * 1e9 / 3000.0).round() as u64;
        assert_eq!(
            published,
            [
                None,
                None,
                None,
                Some((1, 0)),
                Some((2, ns(1))),
                Some((3, ns(2)))
            ]
        );
    }

    #[test]
    fn only_commands_answering_the_newest_sample_are_fresh_but_hold_always_is() {
        let mut sim = Simulator::new(&config(|_| {}), &[]).unwrap();
        assert!(!sim.is_fresh(&command(1), true), "nothing published yet");
        for seq in 1..=3 {
            sim.acquire(0);
            sim.advance(Some(&command(seq))).unwrap();
        }
        assert_eq!(sim.newest_seq(), Some(3));
        assert!(sim.is_fresh(&command(3), false));
        assert!(
            !sim.is_fresh(&command(2), false),
            "lockstep: the newest only"
        );
        assert!(
            sim.is_fresh(&command(2), true),
            "real time: or the one before"
        );
        assert!(!sim.is_fresh(&command(1), true));
        assert!(!sim.is_fresh(&command(9), true), "never published");
        let hold = TorqueCommand {
            mode: MODE_HOLD,
            ..command(1)
        };
        assert!(sim.is_fresh(&hold, false));
        sim.advance(Some(&hold)).unwrap();
        assert_eq!(sim.counters().commands_applied, 3);
        assert_eq!(sim.counters().holds, 1);
    }

    /// Each sample names the command that acted over the period it closes: the one given to the
    /// previous `advance`, held by the watchdog, or none while braked.
    #[test]
    fn each_sample_names_the_command_that_acted_over_its_period() {
        let mut sim = Simulator::new(&config(|c| c.plant.watchdog_periods = 3), &[]).unwrap();
        let applied = |sim: &mut Simulator| sim.acquire(0).0[0].applied_seq;
        assert_eq!(
            applied(&mut sim),
            APPLIED_NONE,
            "braked before the first command"
        );
        sim.advance(Some(&command(1))).unwrap();
        assert_eq!(
            applied(&mut sim),
            1,
            "lockstep: the previous sample's command"
        );
        // Real time: the command answering sample 2 arrives during period 3 and acts from then.
        sim.advance(None).unwrap();
        assert_eq!(applied(&mut sim), 1, "held by the watchdog");
        sim.advance(Some(&command(2))).unwrap();
        assert_eq!(applied(&mut sim), 2);
        for _ in 0..3 {
            sim.advance(None).unwrap();
        }
        assert_eq!(applied(&mut sim), APPLIED_NONE, "the watchdog braked");
        let hold = TorqueCommand {
            mode: MODE_HOLD,
            ..command(7)
        };
        sim.advance(Some(&command(7))).unwrap();
        sim.advance(Some(&hold)).unwrap();
        assert_eq!(applied(&mut sim), APPLIED_NONE, "HOLD brakes");
    }

    #[test]
    fn sim_truth_is_the_true_state_and_the_sample_its_measurement() {
        let mut sim = Simulator::new(&config(|c| c.plant.torque_offset.0[2] = 0.5), &[]).unwrap();
        for seq in 1..=50 {
            sim.acquire(0);
            let mut c = command(seq);
            c.u_m[0] = 5.0;
            sim.advance(Some(&c)).unwrap();
        }
        let state = *sim.state();
        let (samples, truth) = sim.acquire(0);
        let sample = samples[0];
        assert_eq!(truth.q, array(&state.q));
        assert_eq!(truth.theta_m_dot, array(&state.theta_m_dot));
        assert_eq!(truth.tau_f, array(&state.tau_f));
        assert_eq!(truth.stuck, state.stuck);
        assert!(
            truth.theta_m_dot[0] > 0.0,
            "motor 1 is driven above breakaway"
        );
        let res = 3.745e-8;
        for i in 0..7 {
            assert!((sample.theta_m[i] - truth.theta_m[i]).abs() <= res / 2.0 + 1e-15);
            assert!((sample.tau[i] - truth.tau[i]).abs() < 0.5 + 0.05 * 6.0);
        }
        assert!(
            (sample.tau[2] - truth.tau[2] - 0.5).abs() < 0.05 * 6.0,
            "offset"
        );
        assert_eq!(truth.stamp_ns, sim.sim_time_ns());
    }
}
