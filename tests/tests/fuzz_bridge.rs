//! A foreign bridge (this test process) sends random and adversarial samples to the real
//! frictiond in lockstep: random bytes in every field, NaN and infinities, seq and stamp jumps
//! both ways, position jumps, unknown status bits, between stretches of a valid moving stream.
//! frictiond must answer every sample, never panic, keep every command finite and within the
//! motor limits, and count every rejected sample by its reason (checked against the contract's
//! rules applied here to the same samples).
//!
//! 10^5 samples by default (CI); `FRICTIOND_FUZZ_SAMPLES=1000000` for the full run.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::time::Duration;

use frictiond::stream::Stream;
use frictiond::validate::SampleLimits;
use frictiond_contract::RejectReason;
use frictiond_contract::{LoopStats, SensorSample, MAX_JOINTS, MODE_ACTIVE};
use frictiond_model::config;
use frictiond_tests::{rest_sample, unique_robot, Bridge, Proc, Recorder};

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One sample: the valid moving stream at `k`, or in every third stretch of 100 samples, with
/// probability 1/2, a corruption of it.
fn sample(rng: &mut Rng, k: u64, period_ns: u64) -> SensorSample {
    let t = k as f64 * period_ns as f64 * 1e-9;
    let mut s = rest_sample(k, k * period_ns);
    for i in 0..MAX_JOINTS {
        s.theta_m[i] = 0.3 * (t * (0.5 + 0.1 * i as f64)).sin();
        s.tau[i] = 2.0 * (t * 0.7).cos();
    }
    if (k / 100) % 3 != 2 || rng.below(2) == 0 {
        return s;
    }
    let j = rng.below(MAX_JOINTS as u64) as usize;
    let special = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::MAX,
        -0.0,
        1e308,
    ];
    match rng.below(12) {
        0 => s.abi_version = rng.next() as u32,
        1 => s.n_joints = rng.next() as u32,
        2 => s.theta_m[j] = f64::from_bits(rng.next()),
        3 => s.tau[j] = f64::from_bits(rng.next()),
        4 => s.theta_m[j] = special[rng.below(special.len() as u64) as usize],
        5 => s.seq = rng.next(),
        6 => s.seq = s.seq.saturating_sub(1 + rng.below(100)),
        7 => s.stamp_ns = rng.next(),
        8 => s.stamp_ns = s.stamp_ns.saturating_sub(rng.below(10 * period_ns)),
        9 => s.theta_m[j] += (rng.unit() - 0.5) * 2.0,
        10 => s.status = rng.next() as u32,
        _ => {
            let bytes: [u8; 152] = core::array::from_fn(|_| rng.next() as u8);
            // SAFETY: SensorSample is repr(C) plain data: every bit pattern is a value.
            s = unsafe { core::mem::transmute::<[u8; 152], SensorSample>(bytes) };
        }
    }
    s
}

#[test]
fn random_and_adversarial_samples_never_break_the_daemon() {
    let n: u64 = std::env::var("FRICTIOND_FUZZ_SAMPLES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100_000);
    let path = frictiond_tests::config("dlr-medical.toml");
    let valid = config::load(&path).unwrap();
    let c = &valid.config;
    let limits = SampleLimits::of(c);
    let period_ns = limits.period_ns;
    let robot = unique_robot("fuzz");
    let stats = Recorder::<LoopStats>::start(&robot);
    let mut d = Proc::spawn(
        "frictiond",
        &[
            "run",
            "--config",
            path.to_str().unwrap(),
            "--robot",
            &robot,
            "--timing",
            "lockstep",
        ],
    );
    assert!(
        d.wait_for_log("frictiond: rt:", Duration::from_secs(10)),
        "{}",
        d.log()
    );
    let bridge = Bridge::open(&robot);
    let seed = 0x5eed_f00d_u64;
    let mut rng = Rng(seed);
    let mut oracle = Stream::new(c.safety.reject_limit);
    let mut expected = [0u64; 8];
    let mut active = 0u64;
    let mut streams = 0u64;
    for k in 1..=n {
        let s = sample(&mut rng, k, period_ns);
        bridge.send(&s);
        let cmd = bridge
            .next_command(Duration::from_secs(5))
            .unwrap_or_else(|| panic!("sample {k} unanswered: {}", d.log()));
        assert_eq!(cmd.seq, s.seq, "sample {k}: answered in order");
        assert!(cmd.u_m.iter().all(|u| u.is_finite()), "sample {k}: {cmd:?}");
        for i in 0..MAX_JOINTS {
            assert!(
                cmd.u_m[i].abs() <= c.robot.tau_max.0[i],
                "sample {k}: {cmd:?}"
            );
        }
        match oracle.admit(0, &s, &limits) {
            Ok(a) => {
                active += u64::from(cmd.mode == MODE_ACTIVE);
                streams += u64::from(a.new_stream);
            }
            Err(r) => {
                expected[r.index()] += 1;
                assert_ne!(cmd.mode, MODE_ACTIVE, "sample {k} ({r:?}) was acted on");
            }
        }
    }
    d.signal("INT");
    let st = d.expect_exit(Duration::from_secs(10));
    assert_eq!(st.code(), Some(0), "{}", d.log());
    let last = *stats.finish().last().expect("LoopStats");
    for r in RejectReason::ALL {
        assert_eq!(
            last.rejected[r.index()],
            expected[r.index()],
            "{} rejected",
            r.name()
        );
    }
    // One publisher, never stale: a new stream only where a wrong reference was dropped.
    assert_eq!(last.streams, streams, "streams");
    assert_eq!(last.allocations, 0);
    let rejected: u64 = expected.iter().sum();
    println!(
        "fuzz: {n} samples (seed {seed:#x}), {rejected} rejected ({}), {streams} streams, \
         {active} ACTIVE commands, all finite and within tau_max",
        RejectReason::ALL
            .iter()
            .map(|r| format!("{} {}", r.name(), expected[r.index()]))
            .collect::<Vec<_>>()
            .join(", ")
    );
    assert!(active > n / 3, "the valid stretches were controlled");
}
