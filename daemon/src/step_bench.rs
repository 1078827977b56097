//! The step that the benchmarks time (`cargo bench -p frictiond --bench step_7dof` and the
//! `perf` report of `scripts/perf.sh`): one full 7-DOF control step (observer, energy monitor, the
//! link side's momentum observer and detection, controller, dynamics feedforward) on the shipped
//! DLR configuration, on a moving sample so no branch is trivially predictable; the same with the
//! collision reaction in force ([`StepBench::reacting`]); and the keyframe a cycle writes every
//! `timing.keyframe_hz` ([`KeyframeBench`]).
//!
//! ```
//! let mut bench = frictiond::step_bench::StepBench::shipped();
//! let step = bench.step();
//! assert!(step.command.u_m.iter().all(|u| u.is_finite()));
//! assert_eq!(bench.reaction(), frictiond_contract::REACTION_NONE);
//! let mut reacting = frictiond::step_bench::StepBench::reacting();
//! assert_eq!(reacting.reaction(), frictiond_contract::REACTION_REFLEX);
//! ```

use frictiond_contract::{Keyframe, SensorSample};
use frictiond_model::config::{parse, CollisionReaction};
use frictiond_model::dynamics::V7;

use crate::controller::{Controller, Step, StepInput};
use crate::cycle::{Cycle, CycleInput, Published};
use crate::timing::Wake;

/// A controller on the shipped configuration and the sample it steps on.
pub struct StepBench {
    controller: Controller,
    sample: SensorSample,
    k: u64,
    dt: f64,
}

impl StepBench {
    /// The shipped configuration (config/dlr-medical.toml), started at a pose away from zero
    /// where the springs carry gravity, tau = g(theta - K^-1 tau): no contact, the link side
    /// measures (joint 1 sways by 2 mrad at 1 Hz, well below its contact threshold).
    pub fn shipped() -> Self {
        Self::with_offset(&V7::zeros(), None)
    }

    /// The same with 30 Nm on joint 2 that no motion explains: a collision, and the reflex
    /// holds (`collision.reaction = "reflex"`: its gravity term and blend computed every step).
    pub fn reacting() -> Self {
        let offset = V7::from_column_slice(&[0.0, 30.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let mut b = Self::with_offset(&offset, Some(CollisionReaction::Reflex));
        // Past the observer's settling time after the reset (collision/detector.rs).
        for _ in 0..1000 {
            b.step();
        }
        b
    }

    fn with_offset(offset: &V7, reaction: Option<CollisionReaction>) -> Self {
        let text = include_str!("../../config/dlr-medical.toml");
        let mut valid = parse(text).expect("the shipped configuration is valid");
        if let Some(r) = reaction {
            valid.config.collision.reaction = r;
        }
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
            sample,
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
        self.sample.theta_m[0] = 0.1 + 2e-3 * phase.sin();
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
