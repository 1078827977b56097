//! The step that the benchmarks time (`cargo bench -p frictiond --bench step_7dof` and the
//! `perf` report of `scripts/perf.sh`): one full 7-DOF control step (observer, energy monitor, the
//! link side's momentum observer and detection, controller, dynamics feedforward) on the shipped
//! DLR configuration, on a moving sample so no branch is trivially predictable; the same with the
//! collision reaction in force ([`StepBench::reacting`]); with hybrid compensation while every
//! motor moves fast enough for the online identification to update ([`StepBench::hybrid`], the
//! worst case of online_friction.rs); and the keyframe a cycle writes every `timing.keyframe_hz`
//! ([`KeyframeBench`]).
//!
//! ```
//! let mut bench = frictiond::step_bench::StepBench::shipped();
//! let step = bench.step();
//! assert!(step.command.u_m.iter().all(|u| u.is_finite()));
//! assert_eq!(bench.reaction(), frictiond_contract::REACTION_NONE);
//! let mut reacting = frictiond::step_bench::StepBench::reacting();
//! assert_eq!(reacting.reaction(), frictiond_contract::REACTION_REFLEX);
//! let mut hybrid = frictiond::step_bench::StepBench::hybrid();
//! assert_eq!(hybrid.step().telemetry.compensation, frictiond_contract::COMPENSATION_HYBRID);
//! ```

use frictiond_contract::{Keyframe, SensorSample};
use frictiond_model::config::{parse, CollisionReaction, CompensationMode, ValidConfig};
use frictiond_model::dynamics::V7;

use crate::controller::{Controller, Step, StepInput};
use crate::cycle::{Cycle, CycleInput, Published};
use crate::timing::Wake;

/// A controller on the shipped configuration and the sample it steps on.
pub struct StepBench {
    controller: Controller,
    sample: SensorSample,
    /// Where the motors sway about [rad], and by how much, at 1 Hz [rad].
    base: [f64; 7],
    sway: [f64; 7],
    k: u64,
    dt: f64,
}

/// The shipped configuration.
fn shipped_config() -> ValidConfig {
    parse(include_str!("../../config/dlr-medical.toml"))
        .expect("the shipped configuration is valid")
}

impl StepBench {
    /// The shipped configuration (config/dlr-medical.toml), started at a pose away from zero
    /// where the springs carry gravity, tau = g(theta - K^-1 tau): no contact, the link side
    /// measures (joint 1 sways by 2 mrad at 1 Hz, well below its contact threshold).
    pub fn shipped() -> Self {
        Self::with(
            shipped_config(),
            &V7::zeros(),
            [2e-3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        )
    }

    /// Hybrid compensation, every motor swaying by 20 mrad at 1 Hz (up to 0.13 rad/s, above
    /// `identification.min_speed`): the feedforward and the identification of every motor
    /// computed every step.
    pub fn hybrid() -> Self {
        let mut valid = shipped_config();
        valid.config.compensation.mode = CompensationMode::Hybrid;
        Self::with(valid, &V7::zeros(), [0.02; 7])
    }

    /// The same with 30 Nm on joint 2 that no motion explains: a collision, and the reflex
    /// holds (`collision.reaction = "reflex"`: its gravity term and blend computed every step).
    pub fn reacting() -> Self {
        let offset = V7::from_column_slice(&[0.0, 30.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let mut valid = shipped_config();
        valid.config.collision.reaction = CollisionReaction::Reflex;
        let mut b = Self::with(valid, &offset, [2e-3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        // Past the observer's settling time after the reset (collision/detector.rs).
        for _ in 0..1000 {
            b.step();
        }
        b
    }

    fn with(valid: ValidConfig, offset: &V7, sway: [f64; 7]) -> Self {
        let mut controller = Controller::of(&valid);
        let dt = controller.dt();
        let mut sample = SensorSample::zeroed();
        sample.n_joints = 7;
        sample.theta_m = [0.1, 0.5, 0.4, -0.9, -1.1, 0.4, 0.6];
        let m = &valid.model;
        let theta = m
            .coupling
            .theta_from_motor(&V7::from_column_slice(&sample.theta_m));
        let mut tau = V7::zeros();
        for _ in 0..5 {
            tau = m.arm.gravity(&(theta - m.k_inv * tau));
        }
        sample.tau.copy_from_slice(tau.as_slice());
        controller.reset(&sample, 0.0);
        sample.tau.copy_from_slice((tau + offset).as_slice());
        Self {
            controller,
            base: sample.theta_m,
            sample,
            sway,
            k: 0,
            dt,
        }
    }

    /// `REACTION_*` of the last step.
    pub fn reaction(&mut self) -> u32 {
        self.step().command.reaction
    }

    /// The next step.
    pub fn step(&mut self) -> Step {
        self.k += 1;
        self.sample.seq = self.k;
        let phase = 2.0 * core::f64::consts::PI * self.k as f64 * self.dt;
        // Even motors on the sine, odd ones on the cosine: two transcendental calls per step.
        let (sin, cos) = phase.sin_cos();
        for i in 0..7 {
            let wave = if i % 2 == 0 { sin } else { cos };
            self.sample.theta_m[i] = self.base[i] + self.sway[i] * wave;
        }
        let t = self.k as f64 * self.dt;
        self.controller.step(
            std::hint::black_box(&self.sample),
            &StepInput::nominal(self.dt, t),
        )
    }
}

/// A daemon's cycle on the shipped configuration, ACTIVE on a moving robot, and the keyframe it
/// writes.
pub struct KeyframeBench {
    cycle: Cycle,
    keyframe: Box<Keyframe>,
}

impl KeyframeBench {
    /// The shipped configuration, after 3000 cycles.
    pub fn shipped() -> Self {
        let text = include_str!("../../config/dlr-medical.toml");
        let valid = parse(text).expect("the shipped configuration is valid");
        let mut cycle = Cycle::of(&valid);
        let mut s = SensorSample::zeroed();
        s.n_joints = 7;
        for k in 1..=3000u64 {
            s.seq = k;
            s.stamp_ns = k * 333_333;
            s.theta_m[0] = 0.1 + 1e-4 * (k % 1000) as f64;
            let input = CycleInput {
                sample: Some((&s, 1)),
                ..CycleInput::idle(Wake {
                    at_ns: s.stamp_ns,
                    ..Wake::default()
                })
            };
            let d = cycle.decide(&input);
            let published = d.command.map(|_| Published {
                at_ns: s.stamp_ns + 1_000,
                ok: true,
            });
            cycle.finish(d, published, s.stamp_ns + 2_000);
        }
        Self {
            cycle,
            keyframe: Box::new(Keyframe::zeroed()),
        }
    }

    /// Writes the keyframe (what the daemon does every `timing.keyframe_hz`); its words.
    pub fn save(&mut self) -> u32 {
        self.cycle
            .save_keyframe(&mut self.keyframe)
            .expect("the state fits a keyframe");
        self.keyframe.words
    }
}
