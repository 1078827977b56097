//! kill -9 at any instant: hal-sim and frictiond are SIGKILLed alternately at random instants
//! (some during their own startup) and started again; every restart must reach ACTIVE within
//! 5 s, nothing may hang, and iceoryx2 must hold no more files afterwards than before (in
//! /dev/shm, and the nodes and services under /tmp/iceoryx2: no dead node left uncleaned).
//!
//! 20 rounds by default (CI); `FRICTIOND_KILL_ROUNDS=100` for more, `FRICTIOND_KILL_SEED` to
//! replay a run (`scripts/kill-loop.sh` runs it with counts). The only test of its binary, so no
//! other test's files come and go in /dev/shm meanwhile.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::time::{Duration, Instant};

use frictiond_contract::{Telemetry, STATE_ACTIVE};
use frictiond_ipc::clock::now_ns;
use frictiond_tests::{config, drain, iceoryx2_files, node, subscribe, unique_robot, Proc};

/// Longest time from a restart to ACTIVE.
const ACTIVE_WITHIN: Duration = Duration::from_secs(5);

/// xorshift64*: reproducible random instants from a printed seed.
struct Rng(u64);

impl Rng {
    fn below(&mut self, n: u64) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) % n
    }
}

fn env_u64(key: &str) -> Option<u64> {
    std::env::var(key).ok().and_then(|v| v.parse().ok())
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum Victim {
    HalSim,
    Frictiond,
}

fn start(victim: Victim, robot: &str) -> Proc {
    let cfg = config("dlr-medical.toml");
    let cfg = cfg.to_str().unwrap();
    match victim {
        Victim::HalSim => Proc::spawn("hal-sim", &["--config", cfg, "--robot", robot]),
        Victim::Frictiond => Proc::spawn("frictiond", &["run", "--config", cfg, "--robot", robot]),
    }
}

fn kill(p: &mut Proc) {
    p.signal("KILL");
    assert!(
        p.wait_timeout(Duration::from_secs(5)).is_some(),
        "SIGKILL did not end the process"
    );
}

#[test]
fn kill_9_at_random_instants_and_every_restart_reaches_active() {
    let rounds = env_u64("FRICTIOND_KILL_ROUNDS").unwrap_or(20);
    let seed = env_u64("FRICTIOND_KILL_SEED").unwrap_or_else(|| now_ns() | 1);
    println!("kill loop: {rounds} rounds, seed {seed}");
    let mut rng = Rng(seed);
    let before = iceoryx2_files();
    let robot = unique_robot("kill");
    let n = node();
    let telemetry = subscribe::<Telemetry>(&n, &robot);
    let mut seen = Vec::new();
    // Cycles that flagged a contact (the link side must not take a restart for one).
    let mut flagged = 0;
    // ACTIVE in a Telemetry stamped after `after_ns`, within ACTIVE_WITHIN.
    let mut wait_active = |after_ns: u64, what: &str, procs: &[&Proc]| -> Duration {
        let t0 = Instant::now();
        loop {
            seen.clear();
            drain(&telemetry, &mut seen);
            flagged += seen.iter().filter(|t| t.contact != 0).count();
            if seen
                .iter()
                .any(|t| t.state == STATE_ACTIVE && t.stamp_ns > after_ns)
            {
                return t0.elapsed();
            }
            if t0.elapsed() > ACTIVE_WITHIN {
                let logs: Vec<String> = procs.iter().map(|p| p.log()).collect();
                panic!(
                    "{what}: not ACTIVE within {ACTIVE_WITHIN:?}; logs:\n{}",
                    logs.join("\n---\n")
                );
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    };
    let mut sim = start(Victim::HalSim, &robot);
    let mut daemon = start(Victim::Frictiond, &robot);
    wait_active(0, "first start", &[&sim, &daemon]);
    let (mut worst, mut total, mut startup_kills) = (Duration::ZERO, Duration::ZERO, 0);
    for round in 0..rounds {
        let victim = if round % 2 == 0 {
            Victim::HalSim
        } else {
            Victim::Frictiond
        };
        std::thread::sleep(Duration::from_millis(rng.below(400)));
        let p = match victim {
            Victim::HalSim => &mut sim,
            Victim::Frictiond => &mut daemon,
        };
        kill(p);
        *p = start(victim, &robot);
        // Every third round the new process is killed again within its first 40 ms: startup.
        if rng.below(3) == 0 {
            std::thread::sleep(Duration::from_micros(rng.below(40_000)));
            kill(p);
            *p = start(victim, &robot);
            startup_kills += 1;
        }
        // Samples of a killed bridge go stale within stale_cycles (3.3 ms): ACTIVE after this
        // is the new stream's, or the new daemon's.
        let after = now_ns() + 20_000_000;
        let took = wait_active(
            after,
            &format!("round {round} ({victim:?})"),
            &[&sim, &daemon],
        );
        worst = worst.max(took);
        total += took;
    }
    assert_eq!(flagged, 0, "{flagged} cycles flagged a contact");
    for p in [&mut daemon, &mut sim] {
        p.signal("INT");
        assert!(
            p.wait_timeout(Duration::from_secs(5)).is_some(),
            "SIGINT did not stop it: {}",
            p.log()
        );
    }
    drop(telemetry);
    drop(n);
    frictiond_tests::forget_killed_daemon(&robot);
    // Leftovers of the last rounds are removed by this process's janitor once a second old.
    let extra = frictiond_tests::poll_until(Duration::from_secs(5), || {
        std::thread::sleep(Duration::from_millis(100));
        let extra: Vec<String> = iceoryx2_files().difference(&before).cloned().collect();
        extra.is_empty().then_some(())
    });
    let left: Vec<String> = iceoryx2_files().difference(&before).cloned().collect();
    assert!(extra.is_some(), "iceoryx2 files left behind: {left:?}");
    println!(
        "kill loop: {rounds} rounds ({startup_kills} with a kill during startup), ACTIVE again \
         after a restart within {:.0} ms on average, {:.0} ms at worst; iceoryx2's files as before",
        total.as_secs_f64() * 1e3 / rounds.max(1) as f64,
        worst.as_secs_f64() * 1e3
    );
}
