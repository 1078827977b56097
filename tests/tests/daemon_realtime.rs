//! frictiond in real time (period timing, the shipped 1 kHz configuration) against hal-sim in
//! real time, over real shared memory: a clean 10 s run, the loss and return of the bridge, the
//! loss of the daemon, and truthful telemetry while the bridge drops samples. These tests
//! measure timing, so they run one at a time.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::sync::Mutex;
use std::time::Duration;

use frictiond_contract::{
    LoopStats, SensorSample, SimTruth, Telemetry, TorqueCommand, DMA_LATENCY_NOT_HELD, FAULT_STALE,
    MODE_ACTIVE, MODE_FAULT, PACING_FREE, PACING_LOCKED, SIM_BRAKED, SIM_WATCHDOG, STATE_ACTIVE,
    STATE_FAULT, TELEMETRY_NO_STEP,
};
use frictiond_tests::{
    config, machine_stall_ns, rest_sample, unique_robot, Bridge, Proc, Recorder, MACHINE_STALL_NS,
};

static SERIAL: Mutex<()> = Mutex::new(());

const CONFIG: &str = "dlr-medical-1khz.toml";
const PERIOD_NS: u64 = 1_000_000;

fn daemon(robot: &str) -> Proc {
    let cfg = config(CONFIG);
    Proc::spawn(
        "frictiond",
        &["run", "--config", cfg.to_str().unwrap(), "--robot", robot],
    )
}

fn sim(robot: &str) -> Proc {
    sim_with(robot, &[])
}

fn sim_with(robot: &str, extra: &[&str]) -> Proc {
    let cfg = config(CONFIG);
    // hal-sim on CPU 0 at a real-time priority below frictiond's; frictiond pins itself to the
    // last CPU.
    let mut args = vec![
        "--config",
        cfg.to_str().unwrap(),
        "--robot",
        robot,
        "--cpu",
        "0",
    ];
    args.extend_from_slice(extra);
    Proc::spawn_fifo("hal-sim", 70, &args)
}

fn stop(p: &mut Proc) {
    p.signal("INT");
    let st = p.expect_exit(Duration::from_secs(5));
    assert!(st.success(), "exit status {st}; log:\n{}", p.log());
}

#[test]
fn cycles_without_a_sample_say_so_and_repeat_the_last_estimates() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let robot = unique_robot("rtdrop");
    let telemetry = Recorder::<Telemetry>::start(&robot);
    // From 2 s to 5 s hal-sim loses a third of its samples: the daemon's period grid then wakes
    // without a new one.
    let mut sim = sim_with(&robot, &["--inject", "drop@2+3,fraction=0.33"]);
    let mut d = daemon(&robot);
    std::thread::sleep(Duration::from_secs(6));
    stop(&mut d);
    stop(&mut sim);
    let tel = telemetry.finish();
    let active: Vec<&Telemetry> = tel.iter().filter(|t| t.state == STATE_ACTIVE).collect();
    let stepped: std::collections::HashMap<u64, &Telemetry> = active
        .iter()
        .filter(|t| t.flags & TELEMETRY_NO_STEP == 0)
        .map(|t| (t.seq, *t))
        .collect();
    let held: Vec<&&Telemetry> = active
        .iter()
        .filter(|t| t.flags & TELEMETRY_NO_STEP != 0)
        .collect();
    // Held cycles repeat the cycle that ran the controller on the sample they name (`seq`).
    let mut compared = 0;
    for h in &held {
        assert!(
            h.rho.iter().any(|&r| r > 0.0) && h.u_m.iter().any(|&u| u != 0.0),
            "cycle {}: zeros while ACTIVE",
            h.cycle
        );
        if let Some(s) = stepped.get(&h.seq) {
            compared += 1;
            assert_eq!(
                (h.q_d, h.q_err, h.tau_f_hat, h.e_fric, h.rho, h.u_m),
                (s.q_d, s.q_err, s.tau_f_hat, s.e_fric, s.rho, s.u_m),
                "cycle {} repeats seq {}",
                h.cycle,
                h.seq
            );
        }
    }
    println!(
        "{} telemetry: {} ACTIVE, {} held, {compared} compared with their stepped cycle",
        tel.len(),
        active.len(),
        held.len()
    );
    assert!(
        held.len() >= 100,
        "the drop leaves cycles without a sample: {}",
        held.len()
    );
    assert!(compared >= held.len() / 2, "{compared} of {}", held.len());
}

#[test]
fn ten_seconds_at_1_khz_without_fault_or_allocation() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // A run the machine stalled (the VM paused for tens of ms: a FAULT that says nothing about
    // frictiond) is run again, up to 3 times.
    let mut stalls = Vec::new();
    let (stats, commands, d) = loop {
        let robot = unique_robot("rt10");
        let stats = Recorder::<LoopStats>::start(&robot);
        let commands = Recorder::<TorqueCommand>::start(&robot);
        let telemetry = Recorder::<Telemetry>::start(&robot);
        let mut sim = sim(&robot);
        let mut d = daemon(&robot);
        std::thread::sleep(Duration::from_secs(10));
        stop(&mut d);
        stop(&mut sim);
        let (stats, commands) = (stats.finish(), commands.finish());
        let (wake, gap) = machine_stall_ns(&telemetry.finish());
        if wake.max(gap) <= MACHINE_STALL_NS || stalls.len() == 2 {
            break (stats, commands, d);
        }
        stalls.push(format!(
            "attempt {}: frictiond woke up to {:.1} ms late, samples up to {:.1} ms apart: \
             the machine stalled, run discarded",
            stalls.len() + 1,
            wake as f64 * 1e-6,
            gap as f64 * 1e-6
        ));
        println!("{}", stalls[stalls.len() - 1]);
    };
    let last = stats.last().expect("LoopStats published");
    println!(
        "10 s at 1 kHz: {} LoopStats, cycles {}, overruns {}, missed {}, faults {}, allocations {} (+{} by port connections), rt_degraded {:#x}",
        stats.len(), last.cycles, last.overruns, last.missed_samples, last.faults,
        last.allocations, last.port_allocations, last.rt_degraded
    );
    assert!(
        stats.len() >= 10 * 10,
        "LoopStats at 10 Hz or more: {}",
        stats.len()
    );
    assert!(last.cycles >= 9_000, "{} cycles", last.cycles);
    assert_eq!(
        last.faults,
        0,
        "no FAULT; {}; daemon log:\n{}",
        if stalls.is_empty() {
            "no stall".to_string()
        } else {
            stalls.join("; ")
        },
        d.log()
    );
    assert!(stats.iter().all(|s| s.state != STATE_FAULT));
    assert_eq!(last.allocations, 0, "no allocation in the loop");
    // The PM QoS target is held whenever this process could have held it too (root).
    let may_hold = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")
        .is_ok();
    let held = if may_hold { 0 } else { DMA_LATENCY_NOT_HELD };
    assert!(
        stats.iter().all(|s| s.rt_dma_latency_us == held),
        "rt_dma_latency_us {held}"
    );
    assert!(
        d.log().contains("cpu_dma_latency"),
        "reported at start:\n{}",
        d.log()
    );
    // Controlling all along; on a loaded machine some samples come late or not at all.
    let active = commands.iter().filter(|c| c.mode == MODE_ACTIVE).count();
    assert!(active >= 5_000, "{active} ACTIVE commands");
    assert!(commands.iter().all(|c| c.u_m.iter().all(|u| u.is_finite())));
}

#[test]
fn losing_and_regaining_the_bridge_and_the_daemon() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let robot = unique_robot("kill");
    let sensor = Recorder::<SensorSample>::start(&robot);
    let commands = Recorder::<TorqueCommand>::start(&robot);
    let mut d = daemon(&robot);
    let mut s1 = sim(&robot);
    std::thread::sleep(Duration::from_secs(2));

    // SIGKILL the bridge: the daemon reports FAULT within stale_cycles + 1 periods.
    s1.signal("KILL");
    s1.expect_exit(Duration::from_secs(2));
    std::thread::sleep(Duration::from_millis(300));
    let (samples, cmds) = (sensor.finish(), commands.finish());
    // Counted on the daemon's own grid: from its command for the last sample it received to
    // its FAULT command (the sample's own age is the bridge's business).
    let last_sample = samples.last().expect("samples before the kill");
    let last_answer = cmds
        .iter()
        .rfind(|c| c.seq <= last_sample.seq && c.mode == MODE_ACTIVE)
        .expect("an answer to the last sample");
    let fault = cmds
        .iter()
        .find(|c| c.mode == MODE_FAULT && c.stamp_ns > last_answer.stamp_ns)
        .unwrap_or_else(|| panic!("no FAULT command after the kill; log:\n{}", d.log()));
    assert_ne!(fault.fault & FAULT_STALE, 0);
    let detect_ns = fault.stamp_ns - last_answer.stamp_ns;
    let stale_cycles = 10;
    println!(
        "bridge killed: FAULT {:.3} ms after the last answered sample ({:.2} periods)",
        detect_ns as f64 * 1e-6,
        detect_ns as f64 / PERIOD_NS as f64
    );
    assert!(
        detect_ns <= (stale_cycles + 1) * PERIOD_NS,
        "FAULT after {detect_ns} ns"
    );
    assert!(cmds.iter().filter(|c| c.mode == MODE_ACTIVE).count() > 1000);

    // A new bridge brings the same daemon back to ACTIVE.
    let stats = Recorder::<LoopStats>::start(&robot);
    let mut s2 = sim(&robot);
    std::thread::sleep(Duration::from_secs(2));
    let stats = stats.finish();
    assert!(
        stats.iter().any(|s| s.state == STATE_ACTIVE),
        "ACTIVE again after the bridge returned; log:\n{}",
        d.log()
    );
    assert!(
        d.wait_timeout(Duration::ZERO).is_none(),
        "daemon still running"
    );

    // SIGKILL the daemon: hal-sim brakes within its watchdog time.
    let truth = Recorder::<SimTruth>::start(&robot);
    let commands = Recorder::<TorqueCommand>::start(&robot);
    std::thread::sleep(Duration::from_millis(200));
    d.signal("KILL");
    d.expect_exit(Duration::from_secs(2));
    frictiond_tests::forget_killed_daemon(&robot);
    std::thread::sleep(Duration::from_millis(300));
    let (truth, cmds) = (truth.finish(), commands.finish());
    let last_cmd = cmds.last().expect("commands before the kill");
    // Counted in hardware cycles: the first SimTruth with the watchdog's brake after the last
    // command's sample.
    let braked = truth
        .iter()
        .find(|t| {
            t.seq > last_cmd.seq && t.status & SIM_BRAKED != 0 && t.status & SIM_WATCHDOG != 0
        })
        .unwrap_or_else(|| panic!("hal-sim did not brake; log:\n{}", s2.log()));
    let periods = braked.seq - last_cmd.seq;
    println!("daemon killed: hal-sim braked {periods} periods after the last command");
    // The last command answers sample k and is applied from cycle k + 1; the watchdog counts
    // its periods from there, and the brake shows in the sample after it fires.
    let watchdog_periods = 20;
    assert!(
        periods <= watchdog_periods + 2,
        "braked after {periods} periods"
    );

    // A new daemon starts cleanly on the leftover shared memory and controls again.
    let stats = Recorder::<LoopStats>::start(&robot);
    let mut d2 = daemon(&robot);
    std::thread::sleep(Duration::from_secs(2));
    stop(&mut d2);
    stop(&mut s2);
    let stats = stats.finish();
    assert!(
        stats.iter().any(|s| s.state == STATE_ACTIVE),
        "the new daemon controls; log:\n{}",
        d2.log()
    );
}

/// `sample` timing follows the bridge's own clock through the sensor event, with and without the
/// `spin_us` polling window; prints the sample-to-command turnaround.
#[test]
fn sample_timing_answers_the_bridge_with_and_without_spinning() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for spin_us in [0u32, 200] {
        let cfg = frictiond_tests::TempConfig::new(CONFIG, |c| {
            c.timing.mode = frictiond_model::config::TimingMode::Sample;
            c.timing.spin_us = spin_us;
        });
        let robot = unique_robot("sample");
        let stats = Recorder::<LoopStats>::start(&robot);
        let mut sim = sim(&robot);
        let mut d = Proc::spawn(
            "frictiond",
            &["run", "--config", cfg.path(), "--robot", &robot],
        );
        std::thread::sleep(Duration::from_secs(3));
        stop(&mut d);
        stop(&mut sim);
        let stats = stats.finish();
        let last = stats.last().expect("LoopStats");
        let age = &last.sample_age;
        let p = |q| frictiond_contract::histogram::percentile_ns(age, q).unwrap_or(0) as f64 * 1e-3;
        println!(
            "sample timing, spin_us {spin_us}: cycles {}, faults {}, turnaround p50 {:.1} us, p99 {:.1} us, max {:.1} us",
            last.cycles, last.faults, p(0.5), p(0.99), age.max_ns as f64 * 1e-3
        );
        assert!(
            stats.iter().any(|s| s.state == STATE_ACTIVE),
            "ACTIVE; log:\n{}",
            d.log()
        );
        assert!(
            age.count > 2_000,
            "{} samples answered in 3 s at 1 kHz",
            age.count
        );
        assert_eq!(last.allocations, 0);
    }
}

#[test]
fn period_timing_locks_its_grid_to_the_bridge_and_runs_free_on_an_irregular_stream() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // hal-sim at 1 kHz: after the lock, each cycle wakes 10 us after a sample.
    let robot = unique_robot("lock");
    let telemetry = Recorder::<Telemetry>::start(&robot);
    let stats = Recorder::<LoopStats>::start(&robot);
    let mut sim = sim(&robot);
    let mut d = daemon(&robot);
    std::thread::sleep(Duration::from_secs(4));
    stop(&mut d);
    stop(&mut sim);
    let (tel, stats) = (telemetry.finish(), stats.finish());
    let last_cycle = tel.last().expect("telemetry").cycle;
    // The last 2 s; the lock takes 16 samples and then at most 500 us / 2 us per cycle.
    let settled: Vec<&Telemetry> = tel
        .iter()
        .filter(|t| t.cycle + 2_000 > last_cycle)
        .collect();
    let locked = settled.iter().filter(|t| t.pacing == PACING_LOCKED).count();
    let ages = frictiond_tests::perf::Dist::of_values(
        settled
            .iter()
            .filter(|t| t.pacing == PACING_LOCKED && t.sample_age_ns > 0)
            .map(|t| t.sample_age_ns as u64)
            .collect(),
    );
    let (n, p50, p99) = (ages.count as usize, ages.p50, ages.p99);
    println!(
        "phase lock at 1 kHz: {locked} of {} cycles locked, {n} with a sample, sample age p50 {:.1} us, p99 {:.1} us",
        settled.len(), p50 * 1e-3, p99 * 1e-3
    );
    assert!(
        locked * 100 >= settled.len() * 95,
        "{locked} of {} locked; log:\n{}",
        settled.len(),
        d.log()
    );
    assert!(
        n * 100 >= settled.len() * 90,
        "{n} of {} cycles took a sample",
        settled.len()
    );
    // Free running, the age is uniform over the 1 ms period (median 500 us).
    assert!(p50 < 100_000.0, "sample age p50 {p50} ns");
    let phase: Vec<i64> = settled
        .iter()
        .map(|t| i64::from(t.phase_error_ns).abs())
        .collect();
    assert!(
        phase.iter().filter(|e| **e < 100_000).count() * 100 >= phase.len() * 90,
        "phase error within 100 us"
    );
    assert!(
        stats.iter().any(|s| s.pacing == PACING_LOCKED),
        "LoopStats report the lock"
    );

    // A bridge at 2/3 of the rate: the grid runs free and says so.
    let robot = unique_robot("unlock");
    let telemetry = Recorder::<Telemetry>::start(&robot);
    let mut d = daemon(&robot);
    let bridge = Bridge::open(&robot);
    let start = frictiond_ipc::clock::now_ns();
    for seq in 1..=2_000u64 {
        let t = start + seq * PERIOD_NS * 3 / 2;
        frictiond_ipc::clock::sleep_until_ns(t, None);
        bridge.send(&rest_sample(seq, frictiond_ipc::clock::now_ns()));
    }
    stop(&mut d);
    let tel = telemetry.finish();
    assert!(tel.len() >= 2_000, "{} telemetry", tel.len());
    let after: Vec<&Telemetry> = tel.iter().skip(200).collect();
    assert!(
        after.iter().all(|t| t.pacing == PACING_FREE),
        "{} of {} cycles locked on a 667 Hz stream",
        after.iter().filter(|t| t.pacing != PACING_FREE).count(),
        after.len()
    );
}
