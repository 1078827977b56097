//! The step that the benchmarks time (`cargo bench -p frictiond --bench step_7dof` and the
//! `perf` report of `scripts/perf.sh`): one full 7-DOF control step (observer, energy monitor,
//! controller, dynamics feedforward) on the shipped DLR configuration, on a moving sample so no
//! branch is trivially predictable; and the keyframe a cycle writes every `timing.keyframe_hz`
//! ([`KeyframeBench`]).
//!
//! ```
//! let mut bench = frictiond::step_bench::StepBench::shipped();
//! let step = bench.step();
//! assert!(step.command.u_m.iter().all(|u| u.is_finite()));
//! ```

use frictiond_contract::{Keyframe, SensorSample};
use frictiond_model::config::parse;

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
    /// The shipped configuration (config/dlr-medical.toml), started at a pose away from zero.
    pub fn shipped() -> Self {
        let text = include_str!("../../config/dlr-medical.toml");
        let valid = parse(text).expect("the shipped configuration is valid");
        let mut controller = Controller::of(&valid);
        let dt = controller.dt();
        let mut sample = SensorSample::zeroed();
        sample.n_joints = 7;
        sample.theta_m = [0.1, 0.5, 0.4, -0.9, -1.1, 0.4, 0.6];
        sample.tau = [0.5, -30.0, 2.0, 10.0, 1.0, -0.2, 0.1];
        controller.reset(&sample, 0.0);
        Self {
            controller,
            sample,
            k: 0,
            dt,
        }
    }

    /// The next step.
    pub fn step(&mut self) -> Step {
        self.k += 1;
        self.sample.seq = self.k;
        self.sample.theta_m[0] = 0.1 + 1e-4 * (self.k % 1000) as f64;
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
