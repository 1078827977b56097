//! The energy monitor that ends the limit cycle (issue 24), in process (`experiment::simulate`,
//! lockstep; the process runs are RESULTS.md's E3): on E3's stick-slip condition the shipped
//! monitor, with its rest threshold and the ceiling that re-trips lower, makes the end-point
//! limit cycle at least 5x smaller on every joint that has one, for each noise seed, while rho
//! never steps.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
#![allow(clippy::needless_range_loop)] // per-joint arrays side by side

use frictiond_tests::experiment::simulate;
use frictiond_tests::report::{e3_pair, E2_AFTER_S, E2_WINDOW_S, E3_SEEDS};

/// Joints whose limit cycle alone exceeds this many encoder counts "have one" (RESULTS.md).
const HAS_LIMIT_CYCLE_COUNTS: f64 = 3000.0;

#[test]
fn the_rest_monitor_makes_the_limit_cycle_5x_smaller_on_every_joint_that_has_one() {
    for seed in E3_SEEDS {
        let (alone, with) = e3_pair(&format!("-{seed}"), seed);
        let (alone, with) = (simulate(&alone).unwrap(), simulate(&with).unwrap());
        let res = alone.config.plant.encoder_resolution;
        let counts = |r: &frictiond_tests::experiment::Recording| {
            r.trace()
                .end_points(E2_WINDOW_S, E2_AFTER_S)
                .1
                .map(|x| (x / res).round())
        };
        let (a, w) = (counts(&alone), counts(&with));
        println!("seed {seed}: limit cycle alone {a:?}, with the monitor {w:?} [counts]");
        for i in 0..7 {
            if a[i] > HAS_LIMIT_CYCLE_COUNTS {
                assert!(
                    a[i] >= 5.0 * w[i].max(1.0),
                    "seed {seed}, joint {}: {} against {} counts",
                    i + 1,
                    a[i],
                    w[i]
                );
            }
        }
        // rho never steps: at most fall_rate (recovery_rate) x dt per cycle.
        let e = &with.config.energy;
        let dt = 1.0 / with.config.timing.rate_hz;
        let limit = e.fall_rate.max(e.recovery_rate) * dt * (1.0 + 1e-9);
        for (k, pair) in with.telemetry.windows(2).enumerate() {
            let stepped = |t: &frictiond_contract::Telemetry| {
                t.state == frictiond_contract::STATE_ACTIVE
                    && t.flags & frictiond_contract::TELEMETRY_NO_STEP == 0
            };
            if !(stepped(&pair[0]) && stepped(&pair[1])) {
                continue;
            }
            for i in 0..7 {
                let step = (pair[1].rho[i] - pair[0].rho[i]).abs();
                assert!(
                    step <= limit,
                    "cycle {k}, motor {}: rho steps by {step}",
                    i + 1
                );
            }
        }
    }
}
