//! frictiond's RNEA ([`ArmModel::rnea`]) and mass matrix ([`ArmModel::mass_matrix`]) on the Panda,
//! timed the way `scripts/bench/pinocchio_rnea.cpp` times Pinocchio's `rnea` and `crba`: the same
//! 1024 random states (SplitMix64, seed 21: q in [-pi, pi], q' and q'' in [-3, 3], drawn q, q',
//! q'' per state), cycled through in batches of CALLS calls, median of BATCHES batches in ns per
//! call after 3 warm-up batches. `scripts/bench-pinocchio.sh` runs both and compares.
//!
//! Usage: `cargo bench -p frictiond-model --bench rnea_panda -- [URDF [BATCHES CALLS]]`
//! (default: config/robots/panda/panda.urdf, 31 batches of 100000 calls). Output: "key value..."
//! lines: tau and mass (upper triangle, row by row) at the fixed state
//! q = [0.1, -0.5, 0.2, -2.0, 0.3, 1.5, 0.7], q' = 0.3, q'' = -0.2, then
//! state_checksum (the sum of all states, to check both benches drew the same), then
//! "<op>_ns <median> <min> <max>" for rnea and mass_matrix.

#![allow(missing_docs)]

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use frictiond_model::dynamics::{ArmModel, V7};

const STATES: usize = 1024;
const WARMUP: usize = 3;

/// The same generator and mapping to [0, 1) as the C++ bench.
use frictiond_model::splitmix::SplitMix64 as Rng;

fn measure(name: &str, batches: usize, calls: usize, mut call: impl FnMut(usize)) {
    let mut ns = Vec::with_capacity(batches);
    for b in 0..WARMUP + batches {
        let t0 = Instant::now();
        for i in 0..calls {
            call(i & (STATES - 1));
        }
        let dt = t0.elapsed();
        if b >= WARMUP {
            ns.push(dt.as_secs_f64() * 1e9 / calls as f64);
        }
    }
    ns.sort_by(f64::total_cmp);
    println!(
        "{name}_ns {:.2} {:.2} {:.2}",
        ns[ns.len() / 2],
        ns[0],
        ns[ns.len() - 1]
    );
}

fn main() {
    // cargo bench passes --bench; take the positional arguments only.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let urdf = args.first().map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config/robots/panda/panda.urdf")
    });
    let batches: usize = args.get(1).map_or(31, |s| s.parse().expect("BATCHES"));
    let calls: usize = args.get(2).map_or(100_000, |s| s.parse().expect("CALLS"));

    let robot = frictiond_model::urdf::load(&urdf, "panda_link0", "panda_link8")
        .unwrap_or_else(|e| panic!("{}: {e}", urdf.display()));
    let arm = ArmModel::new(robot.chain, [0.0, 0.0, -9.81]);
    assert_eq!(arm.n(), 7);

    let q = V7::from_column_slice(&[0.1, -0.5, 0.2, -2.0, 0.3, 1.5, 0.7]);
    let tau = arm.rnea(&q, &V7::repeat(0.3), &V7::repeat(-0.2));
    let m = arm.mass_matrix(&q);
    let row = |v: Vec<f64>| v.iter().map(|x| format!(" {x:.12e}")).collect::<String>();
    println!("tau{}", row(tau.iter().copied().collect()));
    println!(
        "mass{}",
        row((0..7)
            .flat_map(|i| (i..7).map(move |j| (i, j)))
            .map(|(i, j)| m[(i, j)])
            .collect())
    );

    let mut rng = Rng(21);
    let mut checksum = 0.0;
    let states: Vec<(V7, V7, V7)> = (0..STATES)
        .map(|_| {
            let q = rng.v7(-std::f64::consts::PI, std::f64::consts::PI);
            let qd = rng.v7(-3.0, 3.0);
            let qdd = rng.v7(-3.0, 3.0);
            checksum += q.sum() + qd.sum() + qdd.sum();
            (q, qd, qdd)
        })
        .collect();
    println!("state_checksum {checksum:.12e}");

    measure("rnea", batches, calls, |k| {
        let (q, qd, qdd) = black_box(&states[k]);
        black_box(arm.rnea(q, qd, qdd));
    });
    measure("mass_matrix", batches, calls, |k| {
        let (q, _, _) = black_box(&states[k]);
        black_box(arm.mass_matrix(q));
    });
    // The link-side observer's p = M q' and beta = g - C^T q' (no Pinocchio counterpart here).
    measure("momentum", batches, calls, |k| {
        let (q, qd, _) = black_box(&states[k]);
        black_box(arm.momentum(q, qd));
    });
}
