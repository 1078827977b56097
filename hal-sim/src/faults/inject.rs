//! The injector: applies the scheduled events to the outgoing stream, cycle by cycle.

use std::collections::VecDeque;

use frictiond_contract::{SensorSample, MAX_JOINTS, STATUS_DRIVE_FAULT, STATUS_ESTOP};
use rand_xoshiro::rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use super::*;

/// A fault with its window in cycles [start, end).
#[derive(Debug, Clone)]
struct Scheduled {
    fault: Fault,
    start: u64,
    end: u64,
}

impl Scheduled {
    fn active(&self, cycle: u64) -> bool {
        (self.start..self.end).contains(&cycle)
    }
}

/// Applies a scenario to the outgoing stream, cycle by cycle.
#[derive(Debug, Clone)]
pub struct Injector {
    faults: Vec<Scheduled>,
    rng: Xoshiro256PlusPlus,
    seq_offset: i64,
    last_seq: Option<u64>,
    held: VecDeque<SensorSample>,
    affected: u64,
    events: u64,
}

/// Stream of the drop decisions, kept apart from the sensor noise so that injecting faults does
/// not change the noise of the samples that get through.
const DROP_STREAM: u64 = 0x6661_756c_7473_2121;

impl Injector {
    /// An injector for `faults` at control rate `rate_hz`; drop decisions are seeded by `seed`.
    pub fn new(faults: &[Fault], rate_hz: f64, seed: u64) -> Self {
        let to_cycle = |t: f64| (t * rate_hz - 1e-9).ceil().max(0.0) as u64;
        let faults: Vec<Scheduled> = faults
            .iter()
            .map(|f| {
                let (at, duration) = f.window();
                let start = to_cycle(at);
                Scheduled {
                    fault: f.clone(),
                    start,
                    end: to_cycle(at + duration).max(start + 1),
                }
            })
            .collect();
        let hold = faults
            .iter()
            .filter(|s| matches!(s.fault, Fault::DelaySpike { .. }))
            .map(|s| s.end - s.start)
            .sum::<u64>() as usize;
        Self {
            faults,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed ^ DROP_STREAM),
            seq_offset: 0,
            last_seq: None,
            held: VecDeque::with_capacity(hold + 1),
            affected: 0,
            events: 0,
        }
    }

    /// Most samples [`Injector::apply`] can release in one cycle: size the output buffer with it.
    pub fn burst_capacity(&self) -> usize {
        self.held.capacity() + 1
    }

    /// Samples changed, lost or delayed so far.
    pub fn affected(&self) -> u64 {
        self.affected
    }

    /// Fault events that have started so far.
    pub fn events(&self) -> u64 {
        self.events
    }

    /// Whether an event is acting at `cycle` (or samples are still held back).
    pub fn active(&self, cycle: u64) -> bool {
        !self.held.is_empty() || self.faults.iter().any(|s| s.active(cycle))
    }

    /// Transforms the sample of `cycle` (if the transport delivered one) and puts what is
    /// published this cycle, in order, into `out` (cleared first). Does not allocate when `out`
    /// has [`Injector::burst_capacity`].
    pub fn apply(&mut self, cycle: u64, sample: Option<SensorSample>, out: &mut Vec<SensorSample>) {
        out.clear();
        let mut lose = false;
        let mut hold = false;
        let mut touched = false;
        let mut repeat = false;
        let mut s = sample;
        for sch in &self.faults {
            if cycle == sch.start {
                self.events += 1;
                if let Fault::SeqJump { by, .. } = sch.fault {
                    self.seq_offset = self.seq_offset.saturating_add(by);
                }
            }
            if !sch.active(cycle) {
                continue;
            }
            let Some(s) = s.as_mut() else { continue };
            match sch.fault {
                Fault::Freeze { .. } => lose = true,
                Fault::Drop { fraction, .. } => {
                    let u = (self.rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                    lose |= u < fraction;
                }
                Fault::DelaySpike { .. } => hold = true,
                Fault::NonFinite {
                    field,
                    joint,
                    value,
                    ..
                } => {
                    let n = (s.n_joints as usize).min(MAX_JOINTS);
                    let target = match field {
                        Field::ThetaM => &mut s.theta_m,
                        Field::Tau => &mut s.tau,
                    };
                    let range = joint.map_or(0..n, |j| j - 1..j);
                    for x in &mut target[range] {
                        *x = value.value();
                    }
                }
                Fault::SeqJump { .. } => {}
                Fault::SeqRepeat { .. } => repeat = true,
                Fault::Estop { .. } => s.status |= STATUS_ESTOP,
                Fault::DriveFault { .. } => s.status |= STATUS_DRIVE_FAULT,
                Fault::AbiVersion { value, .. } => s.abi_version = value,
            }
            touched = true;
        }
        if !hold {
            out.extend(self.held.drain(..));
        }
        let Some(mut s) = s else { return };
        s.seq = s.seq.wrapping_add_signed(self.seq_offset);
        if self.seq_offset != 0 {
            touched = true;
        }
        if repeat {
            s.seq = self.last_seq.unwrap_or(s.seq);
        }
        if touched {
            self.affected += 1;
        }
        if lose {
            return;
        }
        if hold {
            self.held.push_back(s);
        } else {
            self.last_seq = Some(s.seq);
            out.push(s);
        }
    }
}
