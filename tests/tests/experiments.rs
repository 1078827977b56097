//! The paper's claims at system level, hal-sim and frictiond over shared memory
//! (`frictiond_tests::experiment`; the same runs, longer, make docs/results/RESULTS.md). Lockstep
//! runs are deterministic (seeded sensor noise, simulated time), so the margins below hold on any
//! machine; the real-time runs are serialised so they do not compete for the two CPUs.
//!
//! - E1 (Figs. 7-9): the observer beats none and model in max and RMS error on every joint, and
//!   the shipped energy monitor stays passive.
//! - Fig. 8: tau_f_hat is the true friction through 1/(s/L + 1) and the velocity filter.
//! - E1 in real time (a command acts one period late, `applied_seq`) is within 1.5x of lockstep,
//!   leaving out what machine stalls spoil (up to 5 tries, `experiment::record_without_stall`);
//!   shorter hiccups, as often as a noisy VM has them, move lockstep's E1 by a few percent, and
//!   what is left out covers what a stall spoils (both shown in lockstep with hal-sim's freeze).
//! - A 20 Nm torque step in real time produces no false friction estimate.
//! - E2 (Figs. 10-12): model-based compensation limit-cycles at the end points, the observer not.
//! - E1 on the Franka Panda (URDF; motor side assumed, config/panda.toml): the observer beats
//!   none by 5x in max error on every joint.
//! - Beyond the paper (issue 24): hybrid compensation holds E1 within 10 mdeg max and 2 mdeg
//!   RMS on every joint and E2's end points within 1 mdeg, without a trip; E3: the shipped
//!   monitor (its rest threshold, the ceiling that re-trips lower) makes the stick-slip limit
//!   cycle at least 5x smaller on every joint that has one, in each of three realisations of
//!   the (chaotic) stick-slip, and rho never steps; a drift of 1.3x over 60 s is tracked within
//!   5 % and alerted once, after the truth passed 1.2x.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::sync::OnceLock;
use std::time::Duration;

use frictiond_contract::{Setpoint, SimTruth, Telemetry, MAX_JOINTS, STATE_ACTIVE};
use frictiond_ipc::services::{create_writer, open_publish_subscribe};
use frictiond_model::config::{CompensationMode, TrajectoryKind};
use frictiond_tests::experiment::{self, Scenario, Trace, J7};
use frictiond_tests::machine::{exclusive, shared};
use frictiond_tests::report::{
    self, E1_SECONDS, E1_SKIP_S, E2_AFTER_S, E2_SECONDS, E2_WINDOW_S, E3_SEEDS,
};
use frictiond_tests::{
    drain, node, poll_until, subscribe, unique_robot, Proc, Recorder, TempConfig,
};

/// Runs `s` and checks that the link side saw no contact in it (issue 22: no false detection
/// in any E1, E2 or E3 run).
fn run(s: &Scenario) -> Trace {
    let _machine = (s.clocking == experiment::Clocking::Lockstep).then(shared);
    let rec = experiment::record(s).unwrap_or_else(|e| panic!("{e}"));
    assert_no_contact(&rec);
    rec.trace()
}

/// In real time outside what machine stalls spoil: a stall holds the motors (hal-sim's
/// watchdog) or FAULTs frictiond, and the link side rightly sees the torque that was not applied
/// as an external one.
fn assert_no_contact(rec: &experiment::Recording) {
    let spoiled = rec.stall_windows();
    let (in_stalls, flagged) =
        rec.telemetry
            .iter()
            .filter(|t| t.contact != 0)
            .fold((0, 0), |(inside, outside), t| {
                if spoiled.contain_seq(t.seq) {
                    (inside + 1, outside)
                } else {
                    (inside, outside + 1)
                }
            });
    let peak = rec.stats.last().map(|s| s.tau_ext_peak);
    println!(
        "{}: largest |tau_ext_hat| {peak:.3?} Nm, {flagged} cycles flagged a contact ({in_stalls} \
         more in machine stalls)",
        rec.name
    );
    assert_eq!(
        flagged, 0,
        "{}: {flagged} cycles flagged a contact",
        rec.name
    );
}

fn e1(mode: CompensationMode) -> &'static Trace {
    static RUNS: [OnceLock<Trace>; 4] = [const { OnceLock::new() }; 4];
    RUNS[mode.code() as usize].get_or_init(|| {
        run(&Scenario::new(
            mode.name(),
            mode,
            E1_SECONDS,
            experiment::e1,
        ))
    })
}

fn mdeg(v: &J7) -> String {
    format!("{:.2?}", v.map(|x| x.to_degrees() * 1e3))
}

#[test]
fn e1_observer_beats_none_and_model_in_max_and_rms_on_every_joint() {
    let [none, model, observer] = [
        CompensationMode::None,
        CompensationMode::Model,
        CompensationMode::Observer,
    ]
    .map(|m| e1(m).tracking(E1_SKIP_S));
    println!(
        "max [mdeg]: none {} model {} observer {}",
        mdeg(&none.0),
        mdeg(&model.0),
        mdeg(&observer.0)
    );
    println!(
        "RMS [mdeg]: none {} model {} observer {}",
        mdeg(&none.1),
        mdeg(&model.1),
        mdeg(&observer.1)
    );
    for i in 0..MAX_JOINTS {
        let j = i + 1;
        // Measured: max none/observer >= 7.8x, model/observer >= 6.1x; RMS >= 46x and >= 15x.
        assert!(observer.0[i] * 5.0 <= none.0[i], "joint {j}: max vs none");
        assert!(observer.0[i] * 3.0 <= model.0[i], "joint {j}: max vs model");
        assert!(observer.1[i] * 20.0 <= none.1[i], "joint {j}: RMS vs none");
        assert!(observer.1[i] * 8.0 <= model.1[i], "joint {j}: RMS vs model");
        // Measured: RMS <= 2.8 mdeg, max <= 20.7 mdeg.
        assert!(
            observer.1[i].to_degrees() <= 0.0035,
            "joint {j}: RMS {}",
            mdeg(&observer.1)
        );
        assert!(
            observer.0[i].to_degrees() <= 0.025,
            "joint {j}: max {}",
            mdeg(&observer.0)
        );
    }
    let (_, rho) = e1(CompensationMode::Observer).energy(E1_SKIP_S);
    assert_eq!(
        rho, [1.0; MAX_JOINTS],
        "the shipped monitor never acts in E1"
    );
}

#[test]
fn e1_on_the_panda_observer_beats_none_by_5x_on_every_joint() {
    let _m = shared();
    let [none, observer] = [CompensationMode::None, CompensationMode::Observer].map(|m| {
        run(&Scenario::new(
            &format!("panda-{}", m.name()),
            m,
            E1_SECONDS,
            experiment::e1,
        )
        .on("panda.toml"))
        .tracking(E1_SKIP_S)
    });
    println!(
        "Panda E1 max [mdeg]: none {} observer {}",
        mdeg(&none.0),
        mdeg(&observer.0)
    );
    println!(
        "Panda E1 RMS [mdeg]: none {} observer {}",
        mdeg(&none.1),
        mdeg(&observer.1)
    );
    for i in 0..MAX_JOINTS {
        assert!(
            observer.0[i] * 5.0 <= none.0[i],
            "joint {}: max {} vs none {}",
            i + 1,
            mdeg(&observer.0),
            mdeg(&none.0)
        );
    }
}

#[test]
fn fig8_estimate_is_the_true_friction_through_the_expected_low_pass() {
    let t = e1(CompensationMode::Observer);
    for i in 0..MAX_JOINTS {
        let r = t.estimate_residual(i, E1_SKIP_S);
        println!(
            "joint {}: residual {:.2} % of the friction amplitude",
            i + 1,
            r * 100.0
        );
        // Measured: 0.1 - 0.7 %.
        assert!(r <= 0.05, "joint {}: {:.1} %", i + 1, r * 100.0);
    }
}

#[test]
fn e1_in_real_time_is_within_1_5x_of_lockstep() {
    // The lockstep reference first: it may not run beside the real-time run. Its monitor never
    // acts (asserted above); the real-time run's is passive too, so that this compares timing
    // and actuation alone (with the shipped monitor: docs/results/RESULTS.md).
    let (ls_max, ls_rms) = e1(CompensationMode::Observer).tracking(E1_SKIP_S);
    let _machine = exclusive();
    let scenario = Scenario::new("e1-rt", CompensationMode::Observer, E1_SECONDS, |c| {
        experiment::e1(c);
        experiment::monitor_passive(c);
    })
    .real_time();
    // A vCPU taken by the hypervisor for 20 ms says nothing about the control law: the cycles
    // such a stall spoils are left out (`Recording::trace`). Shorter hiccups stay in: they move
    // the tracking by less than the margin (`a_machine_hiccup_barely_moves_e1`).
    let (recording, stalls) =
        experiment::record_without_stall(&scenario, 5).unwrap_or_else(|e| panic!("{e}"));
    assert_no_contact(&recording);
    for s in &stalls {
        println!("{s}");
    }
    let rt = recording.trace();
    let (rt_max, rt_rms) = rt.tracking(E1_SKIP_S);
    let (wake, gap) = frictiond_tests::machine_stall_ns(&recording.telemetry);
    println!(
        "real time: max {} RMS {}; worst wake {:.2} ms, samples up to {:.2} ms apart, {}; of {} \
         cycles, {} left out after machine stalls",
        mdeg(&rt_max),
        mdeg(&rt_rms),
        wake as f64 * 1e-6,
        gap as f64 * 1e-6,
        recording.counters(),
        recording.trace_all().cycles.len(),
        recording.trace_all().cycles.len() - rt.cycles.len(),
    );
    // Period timing reads the newest sample on its own grid, which slips against hal-sim's
    // (issue 12): some samples are skipped. Measured: 94 %.
    let active = recording.trace_all().cycles.len();
    assert!(
        active as f64 >= 0.85 * E1_SECONDS * 3000.0,
        "{active} cycles"
    );
    for i in 0..MAX_JOINTS {
        // Measured over 9 runs: max 0.94 - 1.47x (joint 1, whose 6.5 mdeg moves most with the
        // real-time phase; a 5 ms freeze just before it in lockstep: 1.05x), RMS 0.99 - 1.35x.
        assert!(
            rt_max[i] <= 1.5 * ls_max[i],
            "joint {}: max {} vs {}",
            i + 1,
            rt_max[i],
            ls_max[i]
        );
        assert!(
            rt_rms[i] <= 1.5 * ls_rms[i],
            "joint {}: RMS {} vs {}",
            i + 1,
            rt_rms[i],
            ls_rms[i]
        );
    }
}

/// E1 with the observer, its monitor passive, and hal-sim's stream frozen for `seconds` at each
/// of `times` [s]: nothing published, the command held (a machine stall as the plant sees it).
fn e1_frozen(name: &str, times: impl IntoIterator<Item = f64>, seconds: f64) -> Scenario {
    let toml: String = times
        .into_iter()
        .map(|t| format!("[[fault]]\nkind = \"freeze\"\nat = {t}\nduration = {seconds}\n"))
        .collect();
    Scenario::new(name, CompensationMode::Observer, E1_SECONDS, |c| {
        experiment::e1(c);
        experiment::monitor_passive(c);
    })
    .with_scenario(&toml)
}

#[test]
fn a_machine_hiccup_barely_moves_e1() {
    // What the real-time run keeps in (machine hiccups short of `MACHINE_STALL_NS`: a late wake
    // of frictiond's, or samples hal-sim took late) acts on the plant as samples frictiond never
    // saw, the command held meanwhile: a `freeze` in lockstep, here of the longest such hiccup,
    // every half second (as often as a noisy 2-vCPU VM has them).
    let (ls_max, ls_rms) = e1(CompensationMode::Observer).tracking(E1_SKIP_S);
    let hiccup_s = frictiond_tests::MACHINE_STALL_NS as f64 * 1e-9;
    let times = (0..)
        .map(|k| 0.5 + 0.5137 * f64::from(k))
        .take_while(|t| *t < E1_SECONDS);
    let (max, rms) = run(&e1_frozen("e1-hiccups", times, hiccup_s)).tracking(E1_SKIP_S);
    println!(
        "hiccups of {:.0} ms every 0.51 s: max {} (undisturbed {}) RMS {} (undisturbed {})",
        hiccup_s * 1e3,
        mdeg(&max),
        mdeg(&ls_max),
        mdeg(&rms),
        mdeg(&ls_rms)
    );
    // Measured: max within 6 %, RMS within 3 %; the real-time test allows 50 %.
    for (what, got, undisturbed, within) in [("max", max, ls_max, 0.15), ("RMS", rms, ls_rms, 0.1)]
    {
        for i in 0..MAX_JOINTS {
            assert!(
                (got[i] - undisturbed[i]).abs() <= within * undisturbed[i],
                "joint {}: {what} {} vs {}",
                i + 1,
                mdeg(&got),
                mdeg(&undisturbed)
            );
        }
    }
}

#[test]
fn a_machine_stall_spoils_e1_for_less_than_what_is_left_out() {
    // A stall (a freeze of the longest kind the real-time runs see, 13 ms: hal-sim's watchdog
    // trips and holds) disturbs the tracking for a while; `Recording::trace` leaves out
    // `experiment::STALL_SPOILS_S` around each. Here: the run without the stall, cycle by cycle.
    let undisturbed: std::collections::HashMap<u64, J7> = e1(CompensationMode::Observer)
        .cycles
        .iter()
        .map(|c| (c.seq, std::array::from_fn(|i| c.q_d[i] - c.q[i])))
        .collect();
    let times = [1.3, 4.7, 8.1];
    let scenario = e1_frozen("e1-stalls", times, 0.013);
    // The link side may see the fall as a contact (a real one would be flagged too).
    let trace = {
        let _machine = shared();
        experiment::record(&scenario).unwrap_or_else(|e| panic!("{e}"))
    }
    .trace();
    let (before, after) = experiment::STALL_SPOILS_S;
    for t0 in times {
        // The largest deviation [mdeg] over all joints in [t0 + a, t0 + b).
        let deviation = |a: f64, b: f64| {
            trace
                .cycles
                .iter()
                .filter(|c| c.t >= t0 + a && c.t < t0 + b)
                .filter_map(|c| {
                    let u = undisturbed.get(&c.seq)?;
                    (0..MAX_JOINTS)
                        .map(|i| ((c.q_d[i] - c.q[i]) - u[i]).abs().to_degrees() * 1e3)
                        .reduce(f64::max)
                })
                .fold(0.0, f64::max)
        };
        let (at, outside) = (deviation(0.0, 0.1), deviation(after, after + 1.0));
        println!(
            "stall at {t0} s: {at:.1} mdeg within 0.1 s, {outside:.4} mdeg from {after} s on, \
             {:.4} mdeg before",
            deviation(-before - 0.1, -before)
        );
        // Measured: 111 - 119 mdeg within 0.1 s, below 0.004 mdeg from 1.5 s on.
        assert!(at > 10.0, "stall at {t0} s: only {at} mdeg");
        assert!(
            outside < 0.05,
            "stall at {t0} s: {outside} mdeg after {after} s"
        );
        // (What the stall before left is below the resolution here too.)
        assert!(deviation(-before - 0.1, -before) < 0.01);
    }
}

/// A torque step's worst false friction estimate around it: (the step [Nm], its time [s],
/// the estimate's largest distance from the true friction through the observer [Nm], f_c
/// [Nm]). An error when the machine stalled around the step (a wake of frictiond's more than a
/// period late, or two samples or more skipped in a row): the observer then integrates a
/// stretch it did not see, and the transient (5 / L = 7 ms) says nothing about actuation.
fn torque_step() -> Result<(f64, f64, f64, f64), String> {
    let robot = unique_robot("step");
    let cfg = TempConfig::new("dlr-medical.toml", |c| {
        c.trajectory.kind = TrajectoryKind::Setpoint;
    });
    let config = frictiond_model::config::read(std::path::Path::new(cfg.path())).unwrap();
    let truth_rec = Recorder::<SimTruth>::start(&robot);
    let tel_rec = Recorder::<Telemetry>::start(&robot);
    let mut daemon = Proc::spawn_real_time(
        "frictiond",
        80,
        &["run", "--config", cfg.path(), "--robot", &robot],
    );
    let mut sim = Proc::spawn_real_time(
        "hal-sim",
        70,
        &["--config", cfg.path(), "--robot", &robot, "--duration", "4"],
    );
    let n = node();
    let service = open_publish_subscribe::<Setpoint>(&n, &robot).unwrap();
    let planner = create_writer(&n, &service).unwrap();

    // Once ACTIVE, the setpoint reference holds the measured pose: send it as the first
    // setpoint, then step joint 1 by 20 Nm / K_P (5 mrad), so that u_m steps by 20 Nm.
    let tel = subscribe::<Telemetry>(&n, &robot);
    let mut seen = Vec::new();
    let active = poll_until(Duration::from_secs(10), || {
        drain(&tel, &mut seen);
        seen.iter()
            .filter(|t| t.state == STATE_ACTIVE)
            .nth(1500)
            .copied()
    })
    .unwrap_or_else(|| panic!("ACTIVE:\n{}\n{}", daemon.log(), sim.log()));
    let dq = 20.0 / config.controller.k_p.0[0];
    let mut sp = Setpoint::zeroed();
    sp.n_joints = MAX_JOINTS as u32;
    sp.valid_for_ns = 3_600_000_000_000;
    for (seq, offset) in [(1, 0.0), (2, dq)] {
        sp.seq = seq;
        sp.stamp_ns = frictiond_ipc::clock::now_ns();
        sp.q_d = active.q_d;
        sp.q_d[0] += offset;
        planner.send_copy(sp).unwrap();
        std::thread::sleep(Duration::from_millis(800));
    }
    let st = sim.expect_exit(Duration::from_secs(20));
    assert!(st.success(), "hal-sim: {st}\n{}", sim.log());
    daemon.signal("INT");
    assert!(
        daemon.expect_exit(Duration::from_secs(10)).success(),
        "{}",
        daemon.log()
    );
    let telemetry = tel_rec.finish();
    let period_ns = (1e9 / config.timing.rate_hz) as i64;
    let t = Trace::from_recordings(&truth_rec.finish(), &telemetry, config);

    // The step: the command cycle where u_m on motor 1 jumps most.
    let c = &t.cycles;
    let k = (1..c.len())
        .max_by(|&a, &b| {
            (c[a].u_m[0] - c[a - 1].u_m[0])
                .abs()
                .total_cmp(&(c[b].u_m[0] - c[b - 1].u_m[0]).abs())
        })
        .unwrap();
    let jump = c[k].u_m[0] - c[k - 1].u_m[0];
    assert!(
        jump.abs() >= 15.0,
        "a torque step of {jump} Nm at t = {}",
        c[k].t
    );
    let expected = t.expected_estimate(0);
    let f_c = t.config.robot.f_c.0[0] * t.config.plant.drift_factor.0[0];
    // 10 ms before the step to 50 ms after it (the spike of a misaligned torque decays within
    // 5 / L = 7 ms), on the cycles that follow their sample's predecessor: the period grid
    // skips a sample now and then (issue 12), 0.4-1.7 % of them on a VM.
    let window = k.saturating_sub(30)..(k + 150).min(c.len());
    let seqs = c[window.start].seq..=c[window.end - 1].seq;
    if let Some(late) = telemetry
        .iter()
        .filter(|x| seqs.contains(&x.seq))
        .find(|x| x.wake_latency_ns > period_ns)
    {
        return Err(format!(
            "the machine stalled near the step: a wake {:.2} ms late (sample {})",
            late.wake_latency_ns as f64 * 1e-6,
            late.seq
        ));
    }
    if let Some(i) = window
        .clone()
        .find(|&i| i > 0 && c[i].seq > c[i - 1].seq + 2)
    {
        return Err(format!(
            "the bridge stalled {:.1} ms after the step: samples {}..={} skipped",
            (c[i].t - c[k].t) * 1e3,
            c[i - 1].seq + 1,
            c[i].seq - 1
        ));
    }
    // A skipped sample is integrated over two periods: its transient (5 / L) is left out too.
    let settle = (5.0 / t.config.observer.l.0[0] * t.config.timing.rate_hz).ceil() as usize;
    let skipped = |i: usize| i > 0 && c[i].seq != c[i - 1].seq + 1;
    let window: Vec<usize> = window
        .filter(|&i| !(i.saturating_sub(settle)..=i).any(skipped))
        .collect();
    if window.len() < 100 {
        return Err(format!(
            "only {} regular cycles around the step",
            window.len()
        ));
    }
    let false_friction = window
        .iter()
        .map(|&i| (c[i].tau_f_hat[0] - expected[i]).abs())
        .fold(0.0f64, f64::max);
    Ok((jump, c[k].t, false_friction, f_c))
}

#[test]
fn a_torque_step_in_real_time_gives_no_false_friction() {
    let _machine = exclusive();
    // A stall of the machine that makes frictiond skip samples is a timing matter (issue 12),
    // not actuation: up to 3 tries (a 3 kHz run on a VM with cyclictest max 1.7 ms: 3 of 16
    // stalled near the step, wakes 0.4-1.8 ms late, with a false friction of 0.19-0.59 Nm).
    let mut stalls = Vec::new();
    let (jump, t, false_friction, f_c) = loop {
        match torque_step() {
            Ok(r) => break r,
            Err(e) if stalls.len() < 2 => stalls.push(e),
            Err(e) => panic!("3 tries, each stalled: {stalls:?}, {e}"),
        }
    };
    for s in &stalls {
        println!("torque step: {s}; tried again");
    }
    println!(
        "torque step {jump:.1} Nm at t = {t:.3} s: false friction {false_friction:.3} Nm (f_c {f_c})"
    );
    assert!(
        false_friction < 0.1 * f_c,
        "false friction {false_friction} Nm against 0.1 f_c = {}",
        0.1 * f_c
    );
}

#[test]
fn e2_model_based_compensation_limit_cycles_at_the_end_points_the_observer_not() {
    let res = frictiond_model::config::PlantConfig::default().encoder_resolution;
    let [model, observer, hybrid] = [
        CompensationMode::Model,
        CompensationMode::Observer,
        CompensationMode::Hybrid,
    ]
    .map(|m| {
        run(&Scenario::new(m.name(), m, E2_SECONDS, experiment::e2))
            .end_points(E2_WINDOW_S, E2_AFTER_S)
    });
    println!(
        "limit cycle [counts]: model {:.0?} observer {:.0?}",
        model.1.map(|x| x / res),
        observer.1.map(|x| x / res)
    );
    println!(
        "end-point error [mdeg]: model {} observer {} hybrid {}",
        mdeg(&model.0),
        mdeg(&observer.0),
        mdeg(&hybrid.0)
    );
    for i in 0..MAX_JOINTS {
        let j = i + 1;
        // Measured: model 32 000 - 74 000 counts, observer 170 - 650 (the floor that sensor
        // noise gives through LuGre's pre-sliding; no compensation gives 90 - 360).
        assert!(
            model.1[i] >= 10_000.0 * res,
            "joint {j}: the model-based limit cycle"
        );
        assert!(
            model.1[i] >= 20.0 * observer.1[i],
            "joint {j}: model vs observer"
        );
        // Measured: <= 0.09 mdeg, both.
        assert!(
            hybrid.0[i].to_degrees() <= 0.0005,
            "joint {j}: hybrid's end-point error {}",
            mdeg(&hybrid.0)
        );
        assert!(
            observer.0[i].to_degrees() <= 0.0005,
            "joint {j}: end-point error {}",
            mdeg(&observer.0)
        );
    }
}

/// E3's stick-slip condition, three realisations: the observer alone (the monitor measuring)
/// limit-cycles; with the shipped monitor the cycle is at least 5x smaller on every joint that
/// has one (more than 3 000 counts alone), and rho never steps.
#[test]
fn e3_the_shipped_monitor_makes_the_limit_cycle_5x_smaller_on_every_joint_that_has_one() {
    for seed in E3_SEEDS {
        let (alone, with) = report::e3_pair(&format!("-{seed}"), seed);
        let (alone, with) = (run(&alone), run(&with));
        let res = with.config.plant.encoder_resolution;
        let (_, a) = alone.end_points(E2_WINDOW_S, E2_AFTER_S);
        let (err, w) = with.end_points(E2_WINDOW_S, E2_AFTER_S);
        println!(
            "seed {seed}: limit cycle alone {:.0?} with the monitor {:.0?} [counts]; end-point \
             error with it {}",
            a.map(|x| x / res),
            w.map(|x| x / res),
            mdeg(&err)
        );
        // Measured (lockstep): alone 2 600 - 15 600 counts on joints 2-7, with the monitor
        // 0 - 134 on every joint.
        let with_one: Vec<usize> = (0..MAX_JOINTS).filter(|&i| a[i] > 3000.0 * res).collect();
        assert!(with_one.len() >= 4, "seed {seed}: a limit cycle to act on");
        for i in with_one {
            assert!(
                a[i] >= 5.0 * w[i].max(res),
                "seed {seed}, joint {}: {} against {} counts",
                i + 1,
                a[i] / res,
                w[i] / res
            );
        }
        let e = &with.config.energy;
        let limit = e.fall_rate.max(e.recovery_rate) / with.config.timing.rate_hz * (1.0 + 1e-9);
        for pair in with.cycles.windows(2) {
            for i in 0..MAX_JOINTS {
                let step = (pair[1].rho[i] - pair[0].rho[i]).abs();
                assert!(
                    step <= limit,
                    "seed {seed}, motor {}: rho steps by {step}",
                    i + 1
                );
            }
        }
    }
}

/// E1 with hybrid compensation: max <= 10 mdeg and RMS <= 2 mdeg on every joint (measured
/// 2.96 - 9.00 and 0.37 - 1.03 mdeg), better than the observer in max on every joint, and the
/// shipped monitor never acts.
#[test]
fn e1_hybrid_holds_10_mdeg_max_and_2_mdeg_rms_on_every_joint() {
    let (hybrid, observer) = (
        e1(CompensationMode::Hybrid).tracking(E1_SKIP_S),
        e1(CompensationMode::Observer).tracking(E1_SKIP_S),
    );
    println!(
        "hybrid max {} RMS {} [mdeg]",
        mdeg(&hybrid.0),
        mdeg(&hybrid.1)
    );
    for i in 0..MAX_JOINTS {
        let j = i + 1;
        assert!(
            hybrid.0[i].to_degrees() <= 0.010,
            "joint {j}: max {}",
            mdeg(&hybrid.0)
        );
        assert!(
            hybrid.1[i].to_degrees() <= 0.002,
            "joint {j}: RMS {}",
            mdeg(&hybrid.1)
        );
        assert!(
            hybrid.0[i] < observer.0[i],
            "joint {j}: not better than the observer"
        );
    }
    let (_, rho) = e1(CompensationMode::Hybrid).energy(E1_SKIP_S);
    assert_eq!(rho, [1.0; MAX_JOINTS], "the shipped monitor acted in E1");
}

/// The drift experiment (RESULTS.md): E1 with hybrid while the plant's friction rises from
/// Table I to 1.3x over 60 s. 12 s after the ramp's end the identified f_c is within 5 % of the
/// truth on every motor (RESULTS.md: <= 1.8 % from 10 s after it on), and the alert (20 %, held
/// 1 s) rises once, after the truth passed 1.2x (measured: at 1.25x).
#[test]
fn a_drift_of_1_3x_over_60_s_is_tracked_within_5_percent_and_alerted_once() {
    use report::{DRIFT_FACTOR, DRIFT_JUDGED_AFTER_S, DRIFT_RAMP_S, DRIFT_START_S};
    let ramp = frictiond_model::config::DriftRamp {
        start_s: DRIFT_START_S,
        duration_s: DRIFT_RAMP_S,
        factor: DRIFT_FACTOR,
    };
    let s = Scenario::new(
        "drift",
        CompensationMode::Hybrid,
        DRIFT_START_S + DRIFT_RAMP_S + DRIFT_JUDGED_AFTER_S + 2.0,
        move |c| {
            experiment::e1(c);
            c.plant.drift_factor = frictiond_model::config::Joints::splat(1.0);
            c.plant.drift_ramp = Some(ramp);
        },
    );
    let _machine = shared();
    let r = experiment::record(&s).unwrap_or_else(|e| panic!("{e}"));
    // Simulated time of the first alert: of the sample its cycle ran on.
    let t0 = r.truth[0].stamp_ns;
    let first = r
        .telemetry
        .iter()
        .find(|tel| tel.friction_drift != 0)
        .and_then(|tel| r.truth.iter().find(|x| x.seq == tel.seq))
        .map(|x| (x.stamp_ns - t0) as f64 * 1e-9);
    let f_c = r.config.robot.f_c.0;
    let last = r.stats.last().unwrap();
    let err: J7 = std::array::from_fn(|i| (last.f_c_hat[i] / (f_c[i] * DRIFT_FACTOR) - 1.0).abs());
    println!(
        "alerts {}, the first at {first:?} s; f_c error at the end [%] {:.1?}",
        last.friction_drift_alerts,
        err.map(|x| x * 100.0)
    );
    assert_eq!(last.friction_drift_alerts, 1);
    let first = first.unwrap();
    assert!(
        ramp.at(first) > 1.2,
        "alert at {first} s, the truth at {}x",
        ramp.at(first)
    );
    for (i, e) in err.iter().enumerate() {
        assert!(*e <= 0.05, "motor {}: f_c {:.1} % off", i + 1, e * 100.0);
    }
}

#[test]
fn the_shipped_monitor_stays_passive_in_benign_point_to_point_motion() {
    // Stribeck friction as shipped (ratio 1.5, v_s 0.02 rad/s): no limit cycle, E_fric at most
    // 1 / 1.5 of the threshold (the rule of config/dlr-medical.toml).
    let t = run(&Scenario::new(
        "benign",
        CompensationMode::Observer,
        E2_SECONDS,
        experiment::e3(1.5, 0.02),
    ));
    let (e, rho) = t.energy(E1_SKIP_S);
    println!("E_fric max [mJ] {:.3?}", e.map(|x| x * 1e3));
    assert_eq!(rho, [1.0; MAX_JOINTS]);
}
