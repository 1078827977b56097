//! docs/results/RESULTS.md: every experiment of [`crate::experiment`] run, tabulated and
//! plotted. What the tests assert is stated next to each table.

use std::fmt::Write;
use std::path::Path;

use frictiond_model::config::CompensationMode;

use crate::experiment::{self, Scenario, Trace, J7};
use frictionmon::plot::{self, Series};

const MODES: [CompensationMode; 4] = [
    CompensationMode::None,
    CompensationMode::Model,
    CompensationMode::Observer,
    CompensationMode::Hybrid,
];
/// Index of each mode in [`MODES`].
const NONE: usize = 0;
const MODEL: usize = 1;
const OBSERVER: usize = 2;
const HYBRID: usize = 3;
/// E1: 2 s of startup (INIT, brake release, the 1 s fade-in), then one 10 s trajectory period.
pub const E1_SKIP_S: f64 = 2.0;
/// E1 length [s].
pub const E1_SECONDS: f64 = 12.0;

/// The shipped 3 kHz configuration.
fn shipped_config() -> frictiond_model::config::Config {
    frictiond_model::config::read(&crate::config("dlr-medical.toml"))
        .unwrap_or_else(|e| panic!("{e}"))
}

fn progress(what: &str) {
    eprintln!("experiments: {what}");
}

fn run(s: &Scenario) -> Trace {
    record(s).trace()
}

/// Runs `s` with progress lines and returns what it published.
fn record(s: &Scenario) -> experiment::Recording {
    progress(&format!("running {} ({:.0} s)", s.name, s.seconds));
    let started = std::time::Instant::now();
    // A real-time run the machine stalled says nothing about the controller: run it again.
    let r = if s.clocking == experiment::Clocking::RealTime {
        experiment::record_without_stall(s, 3).map(|(r, stalls)| {
            stalls.iter().for_each(|l| progress(l));
            r
        })
    } else {
        experiment::record(s)
    }
    .unwrap_or_else(|e| panic!("{e}"));
    progress(&format!(
        "  {} cycles in {:.1} s",
        r.telemetry.len(),
        started.elapsed().as_secs_f64()
    ));
    r
}

fn deg(x: f64) -> f64 {
    x.to_degrees()
}

fn row(out: &mut String, label: &str, v: &J7, f: impl Fn(f64) -> String) {
    let _ = write!(out, "| {label} |");
    for x in v {
        let _ = write!(out, " {} |", f(*x));
    }
    out.push('\n');
}

fn header(out: &mut String, first: &str) {
    let _ = writeln!(out, "| {first} | j1 | j2 | j3 | j4 | j5 | j6 | j7 |");
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
}

/// E1 in one clocking: (max, rms) per mode.
/// E1 on the Panda without compensation and with the observer; the none/observer max ratios.
fn panda(out: &mut String) -> J7 {
    let modes = [CompensationMode::None, CompensationMode::Observer];
    let stats: Vec<(J7, J7)> = modes
        .iter()
        .map(|&m| {
            let s = Scenario::new(
                &format!("panda-e1-{}", m.name()),
                m,
                E1_SECONDS,
                experiment::e1,
            );
            run(&s.on("panda.toml")).tracking(E1_SKIP_S)
        })
        .collect();
    header(out, "error [mdeg]");
    for (m, (max, rms)) in modes.iter().zip(&stats) {
        row(out, &format!("{} max", m.name()), max, |x| {
            format!("{:.2}", deg(x) * 1e3)
        });
        row(out, &format!("{} RMS", m.name()), rms, |x| {
            format!("{:.2}", deg(x) * 1e3)
        });
    }
    let r = ratios(&stats[0].0, &stats[1].0);
    row(out, "none / observer (max)", &r, |x| format!("{x:.1}x"));
    let _ = writeln!(out);
    r
}

fn e1(out: &mut String, dir: &Path, rt: bool) -> Vec<(J7, J7)> {
    let tag = if rt { "e1-realtime" } else { "e1" };
    let mut traces: Vec<Trace> = Vec::new();
    let mut per_run = String::new();
    for &m in &MODES {
        let s = Scenario::new(
            &format!("{tag}-{}", m.name()),
            m,
            E1_SECONDS,
            experiment::e1,
        );
        let s = if rt { s.real_time() } else { s };
        if rt && m == CompensationMode::Observer {
            let r = record(&s);
            per_run = run_plots(dir, &r);
            traces.push(r.trace());
        } else {
            traces.push(run(&s));
        }
    }
    let stats: Vec<(J7, J7)> = traces.iter().map(|t| t.tracking(E1_SKIP_S)).collect();
    header(out, "error [mdeg]");
    for (m, (max, rms)) in MODES.iter().zip(&stats) {
        row(out, &format!("{} max", m.name()), max, |x| {
            format!("{:.2}", deg(x) * 1e3)
        });
        row(out, &format!("{} RMS", m.name()), rms, |x| {
            format!("{:.2}", deg(x) * 1e3)
        });
    }
    let obs = &stats[OBSERVER];
    let ratio = |k: usize, f: &dyn Fn(&(J7, J7)) -> &J7| -> J7 {
        std::array::from_fn(|i| f(&stats[k])[i] / f(obs)[i])
    };
    row(
        out,
        "observer / hybrid (max)",
        &ratios(&obs.0, &stats[HYBRID].0),
        |x| format!("{x:.1}x"),
    );
    row(out, "none / observer (max)", &ratio(0, &|s| &s.0), |x| {
        format!("{x:.1}x")
    });
    row(out, "model / observer (max)", &ratio(1, &|s| &s.0), |x| {
        format!("{x:.1}x")
    });
    row(out, "none / observer (RMS)", &ratio(0, &|s| &s.1), |x| {
        format!("{x:.1}x")
    });
    row(out, "model / observer (RMS)", &ratio(1, &|s| &s.1), |x| {
        format!("{x:.1}x")
    });
    let file = format!("{tag}-error.svg");
    let joint = 1;
    let series: Vec<Series> = MODES
        .iter()
        .zip(&traces)
        .map(|(m, t)| Series {
            label: m.name(),
            points: t
                .after(E1_SKIP_S)
                .iter()
                .map(|c| (c.t, deg(c.q_d[joint] - c.q[joint]) * 1e3))
                .collect(),
        })
        .collect();
    plot::lines(
        &dir.join(&file),
        &format!(
            "E1 {}: tracking error, joint {}",
            if rt { "real time" } else { "lockstep" },
            joint + 1
        ),
        "time [s]",
        "q_d - q [mdeg]",
        &series,
    )
    .unwrap();
    let _ = writeln!(out, "\n![{tag}]({file})\n");
    if !rt {
        fig8(out, dir, &traces[OBSERVER]);
    }
    out.push_str(&per_run);
    stats
}

/// E4: a push on link 4 in every reaction and on link 7, lockstep and the reflex in real time;
/// a spring wall in a point-to-point move; the largest estimate of E1 and E2 without contact.
fn e4(out: &mut String, dir: &Path, targets: &mut Targets) {
    use crate::contact::{self, judge, Contact};
    use frictiond_model::config::CollisionReaction as R;
    const AT: f64 = 3.0;
    let _ = writeln!(
        out,
        "hal-sim pushes link 4 of the DLR arm with 20 N (a hand of 2000 N/m, ramped in over \
         1 ms, held 0.3 s; downwards, 0.3 m out along the forearm) at t = {AT} s of E1, and \
         frictiond reacts as `collision.reaction` says. Detection: from the push's start to the \
         first contact flag; the link: the most distal joint flagged; release: from the \
         detection until the contact force is below half its 20 N; recovery: the largest \
         |q_d - q| in the first 100 ms back on the reference. Estimate: the largest \
         |tau_ext_hat - truth through the observer| while the force acts, where the observer's \
         transfer is the 30 Hz second-order low-pass of q' and 1/(s/K_O + 1) \
         (daemon/src/collision/mod.rs says why q' is filtered).\n"
    );
    let mut runs: Vec<(Contact, experiment::Recording)> = Vec::new();
    for (reaction, rt) in [
        (R::Report, false),
        (R::Stop, false),
        (R::Gravity, false),
        (R::Reflex, false),
        (R::Reflex, true),
    ] {
        let name = format!(
            "e4-push-4-{}{}",
            reaction.name(),
            if rt { "-rt" } else { "" }
        );
        let s = contact::scenario(&name, reaction, 6.5, &contact::push_on_link_4(AT, 0.3));
        let r = record(&if rt { s.real_time() } else { s });
        runs.push((judge(&r, AT, 20.0), r));
    }
    let s = contact::scenario(
        "e4-push-7-reflex",
        R::Reflex,
        6.5,
        &contact::push_on_link_7(AT, 0.3),
    );
    let r = record(&s);
    runs.push((judge(&r, AT, 20.0), r));
    let _ = writeln!(
        out,
        "| run | detected [ms] | collision [ms] | link | peak force [N] | half force after [ms] | braked | recovery jump [mrad] | reactions |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|");
    let ms = |x: Option<f64>| x.map_or("-".into(), |v| format!("{:.1}", v * 1e3));
    for (c, _) in &runs {
        let names: Vec<String> = c
            .reactions
            .iter()
            .map(|r| frictiond_contract::names::reaction_name(*r).into_owned())
            .collect();
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {:.1} | {} | {} | {:.2} | {} |",
            c.name,
            ms(c.detection_s),
            ms(c.collision_s),
            c.link,
            c.peak_force_n,
            ms(c.release_s),
            if c.braked { "yes" } else { "no" },
            c.recovery_jump_rad * 1e3,
            names.join(" -> ")
        );
    }
    let _ = writeln!(
        out,
        "\nIn `report` and `stop` the force falls only when the hand withdraws (0.3 s): the arm \
         holds its pose, stiffly or on its brakes.\n"
    );
    let (report, _) = &runs[0];
    header(out, "push on link 4, report");
    row(
        out,
        "true tau_ext peak [Nm]",
        &report.estimate_error.1,
        |x| format!("{x:.2}"),
    );
    row(out, "estimate error [Nm]", &report.estimate_error.0, |x| {
        format!("{x:.2}")
    });
    let worst_detect = runs
        .iter()
        .filter_map(|(c, _)| c.detection_s)
        .fold(0.0f64, f64::max);
    let named = runs[..5].iter().all(|(c, _)| c.link == 4) && runs[5].0.link == 7;
    targets.add(
        "E4: a 20 N push on link 4 detected within 10 ms and the link named, every reaction",
        format!(
            "{:.1} ms at most, links named {}",
            worst_detect * 1e3,
            if named { "right" } else { "wrong" }
        ),
        worst_detect <= 0.010 && named,
    );
    let halves: Vec<f64> = runs
        .iter()
        .filter(|(c, _)| matches!(c.reaction, R::Gravity | R::Reflex))
        .map(|(c, _)| c.release_s.unwrap_or(f64::INFINITY))
        .collect();
    let worst_half = halves.iter().fold(0.0f64, |a, b| a.max(*b));
    targets.add(
        "E4: with gravity and reflex the contact force below half within 100 ms",
        format!("{:.0} ms at most", worst_half * 1e3),
        worst_half <= 0.1,
    );
    let worst_jump = runs
        .iter()
        .map(|(c, _)| c.recovery_jump_rad)
        .fold(0.0f64, f64::max);
    targets.add(
        "E4: recovery without a jump (< 2 mrad)",
        format!("{:.2} mrad at most", worst_jump * 1e3),
        worst_jump < 2e-3,
    );
    // Plots: the contact force per reaction, the estimate of joint 4 against the truth.
    let force_series: Vec<Series> = runs[..4]
        .iter()
        .map(|(c, r)| Series {
            label: c.reaction.name(),
            points: contact::series(r, 3, AT - 0.05, AT + 0.45).1,
        })
        .collect();
    plot::lines(
        &dir.join("e4-force.svg"),
        "E4: contact force of a 20 N push on link 4, per reaction",
        "time [s]",
        "|F| [N]",
        &force_series,
    )
    .unwrap();
    let (torque, _) = contact::series(&runs[0].1, 3, AT - 0.05, AT + 0.45);
    let pick = |k: usize| torque.iter().map(|p| (p[0], p[k])).collect::<Vec<_>>();
    plot::lines(
        &dir.join("e4-estimate.svg"),
        "E4: joint 4, push on link 4 (report): estimate against the truth",
        "time [s]",
        "tau_ext [Nm]",
        &[
            Series {
                label: "true tau_ext",
                points: pick(1),
            },
            Series {
                label: "truth through the observer",
                points: pick(2),
            },
            Series {
                label: "tau_ext_hat",
                points: pick(3),
            },
        ],
    )
    .unwrap();
    let _ = writeln!(
        out,
        "\n![e4-force](e4-force.svg)\n\n![e4-estimate](e4-estimate.svg)\n"
    );
    // The wall.
    let _ = writeln!(
        out,
        "A wall of 5000 N/m across the path of a tool point (0.1 m out on the flange's axis) \
         halfway through E2's first move (the plane through the midpoint of the path, facing \
         back along it). The point lies on joint 7's axis, so the wall turns joints 1-6 only and \
         link 6 is named: isolation names the most distal joint a force can turn.\n"
    );
    let _ = writeln!(out, "| reaction | detected [s] | link | peak force [N] |");
    let _ = writeln!(out, "|---|---|---|---|");
    let mut walls = Vec::new();
    for reaction in [R::Report, R::Reflex] {
        let r = record(&contact::wall_scenario(
            &format!("e4-wall-{}", reaction.name()),
            reaction,
            8.0,
        ));
        let c = judge(&r, 0.0, 20.0);
        let _ = writeln!(
            out,
            "| {} | {} | {} | {:.1} |",
            reaction.name(),
            c.detection_s.map_or("-".into(), |d| format!("{d:.3}")),
            c.link,
            c.peak_force_n
        );
        walls.push((reaction, contact::series(&r, 6, 0.0, 8.0).1));
    }
    plot::lines(
        &dir.join("e4-wall.svg"),
        "E4: contact force of the wall in E2's first move",
        "time [s]",
        "|F| [N]",
        &walls
            .iter()
            .map(|(r, f)| Series {
                label: r.name(),
                points: f.clone(),
            })
            .collect::<Vec<_>>(),
    )
    .unwrap();
    let _ = writeln!(out, "\n![e4-wall](e4-wall.svg)\n");
    // No contact without one.
    let _ = writeln!(
        out,
        "Without contact (the E1 and E2 runs, lockstep, observer): the largest |tau_ext_hat| \
         per joint against the contact threshold; no cycle flagged. tests/tests/experiments.rs \
         asserts no contact flag in every E1, E2 and E3 run of CI (lockstep and real time), and \
         the kill loop asserts it across its restarts.\n"
    );
    header(out, "largest |tau_ext_hat| [Nm]");
    let mut flagged = 0;
    for (label, s) in [
        (
            "E1",
            Scenario::new(
                "e4-floor-e1",
                CompensationMode::Observer,
                E1_SECONDS,
                experiment::e1,
            ),
        ),
        (
            "E2",
            Scenario::new(
                "e4-floor-e2",
                CompensationMode::Observer,
                E2_SECONDS,
                experiment::e2,
            ),
        ),
    ] {
        let r = record(&s);
        flagged += r.telemetry.iter().filter(|t| t.contact != 0).count();
        let peak = r.stats.last().map_or([0.0; 7], |s| s.tau_ext_peak);
        row(out, label, &peak, |x| format!("{x:.3}"));
        if label == "E2" {
            row(
                out,
                "contact threshold",
                &r.config.collision.contact_nm.0,
                |x| format!("{x:.2}"),
            );
        }
    }
    targets.add(
        "E4: no false detection without contact (E1, E2 lockstep here; every CI run asserted)",
        format!("{flagged} cycles flagged"),
        flagged == 0,
    );
    let _ = writeln!(out);
}

/// The plots of `frictionmon plot` for one run, into `DIR/<name>-plots/`: drawn by
/// [`frictionmon::plot::render_with_stats`], the code `frictionmon plot FILE.mcap` runs on a recording,
/// here on what the runner itself subscribed to (the same payloads `frictionmon record` would
/// have written). Returns the report's section about them.
fn run_plots(dir: &Path, r: &experiment::Recording) -> String {
    let sub = format!("{}-plots", r.name);
    let out = dir.join(&sub);
    std::fs::create_dir_all(&out).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
    let rendered = frictionmon::plot::render_with_stats(&r.plot_run(), &r.stats, &out)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut md = format!(
        "### One run as `frictionmon plot` draws it: {}\n\nTracking error, friction estimate \
         against model and truth, E_fric and rho per joint, and the wake-latency histogram of \
         the observer run above, drawn by `frictionmon::plot::render_with_stats` (what `frictionmon plot \
         FILE.mcap` runs) from the Telemetry, SimTruth and LoopStats this runner received. \
         The tracking error, joint 1, the identified friction and the histogram here; all {} files in [`{sub}/`]({sub}/).\n\n",
        r.name,
        rendered.files.len()
    );
    for f in [
        "tracking_error.svg",
        "friction_j1.svg",
        "energy_rho_j1.svg",
        "friction_tracking.svg",
        "wake_latency.svg",
    ] {
        if out.join(f).exists() {
            let _ = writeln!(md, "![{f}]({sub}/{f})\n");
        }
    }
    md
}

/// Fig. 8 analogue: tau_f_hat, model friction and the true friction of one joint.
fn fig8(out: &mut String, dir: &Path, t: &Trace) {
    let joint = 0;
    let expected = t.expected_estimate(joint);
    let window = |c: &experiment::Cycle| c.t > 4.0 && c.t < 9.0;
    let pick = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
        (0..t.cycles.len())
            .filter(|&k| window(&t.cycles[k]))
            .map(|k| (t.cycles[k].t, f(k)))
            .collect()
    };
    plot::lines(
        &dir.join("fig8-friction.svg"),
        "Fig. 8 analogue: friction of motor 1, E1 with the observer",
        "time [s]",
        "torque [Nm]",
        &[
            Series {
                label: "true tau_f (SimTruth)",
                points: pick(&|k| t.cycles[k].tau_f[joint]),
            },
            Series {
                label: "model f_c sgn(v) + f_v v",
                points: pick(&|k| t.cycles[k].tau_f_model[joint]),
            },
            Series {
                label: "observer tau_f_hat",
                points: pick(&|k| t.cycles[k].tau_f_hat[joint]),
            },
            Series {
                label: "true tau_f through 1/(s/L+1) and the velocity filter",
                points: pick(&|k| expected[k]),
            },
        ],
    )
    .unwrap();
    let _ = writeln!(
        out,
        "### Fig. 8 analogue: friction estimate against the truth\n"
    );
    let _ = writeln!(
        out,
        "RMS of tau_f_hat minus the true friction through the expected low-pass, relative to the \
         friction amplitude (t > {E1_SKIP_S} s):\n"
    );
    let r: J7 = std::array::from_fn(|i| t.estimate_residual(i, E1_SKIP_S));
    header(out, "residual");
    row(out, "RMS / max abs(tau_f)", &r, |x| {
        format!("{:.1} %", x * 100.0)
    });
    let _ = writeln!(out, "\n![fig8](fig8-friction.svg)\n");
}

/// E2 length [s]: three moves with their dwells.
pub const E2_SECONDS: f64 = 14.0;
/// E2: the end-point figures are taken over the last part of each dwell [s].
pub const E2_WINDOW_S: f64 = 0.5;
/// E2: dwells that start before this [s] (the start-up hold) are not end points of a move.
pub const E2_AFTER_S: f64 = 1.0;
/// E3: the stick-slip condition (stiction ratio, Stribeck velocity [rad/s]) of the comparison.
pub const E3_CONDITION: (f64, f64) = (2.0, 0.005);
/// E3 comparison length [s]: five moves with their dwells.
pub const E3_SECONDS: f64 = 22.0;
/// E3: a slip is motion faster than this [rad/s] in a dwell after its first E3_SETTLE_S [s].
pub const E3_SLIP_SPEED: f64 = 2e-3;
/// E3: the start of a dwell, where the motor still comes to rest, is not counted [s].
pub const E3_SETTLE_S: f64 = 0.3;
/// E3 realisations (sensor-noise seeds; the first is the shipped one, which the report uses).
/// The limit cycle is stick-slip, chaotic: which joints cross the threshold and how often they
/// slip differs with the noise and with the last bit of any arithmetic.
pub const E3_SEEDS: [u64; 3] = [1, 2, 3];

/// E3 at the stick-slip condition with sensor-noise seed `seed`: the observer alone (the monitor
/// measuring, never acting) and the observer with the shipped monitor, named `e3-alone{tag}` and
/// `e3-monitor{tag}`.
pub fn e3_pair(tag: &str, seed: u64) -> (Scenario, Scenario) {
    let (ratio, v_s) = E3_CONDITION;
    let scenario = |name: &str, passive: bool| {
        Scenario::new(
            &format!("{name}{tag}"),
            CompensationMode::Observer,
            E3_SECONDS,
            move |c| {
                experiment::e3(ratio, v_s)(c);
                if passive {
                    experiment::monitor_passive(c);
                }
                c.plant.seed = seed;
            },
        )
    };
    (scenario("e3-alone", true), scenario("e3-monitor", false))
}

/// E2: (steady-state error [rad], limit-cycle peak-to-peak [encoder counts]) per mode.
fn e2(out: &mut String, dir: &Path) -> Vec<(J7, J7)> {
    let traces: Vec<Trace> = MODES
        .iter()
        .map(|&m| {
            run(&Scenario::new(
                &format!("e2-{}", m.name()),
                m,
                E2_SECONDS,
                experiment::e2,
            ))
        })
        .collect();
    let res = traces[0].config.plant.encoder_resolution;
    let stats: Vec<(J7, J7)> = traces
        .iter()
        .map(|t| {
            let (e, p) = t.end_points(E2_WINDOW_S, E2_AFTER_S);
            (e, p.map(|x| x / res))
        })
        .collect();
    let _ = writeln!(
        out,
        "Over the last {E2_WINDOW_S} s of every dwell after a move: the worst mean error (steady \
         state) and the worst oscillation of the motor position (peak-to-peak about its trend, so \
         that creeping to rest does not count), in encoder counts of {res:e} rad. Plant: LuGre \
         friction at Table I (pre-sliding and Stribeck effect), so the model-based compensation's \
         values are right.\n"
    );
    header(out, "end point");
    for (m, (e, p)) in MODES.iter().zip(&stats) {
        row(out, &format!("{} error [mdeg]", m.name()), e, |x| {
            format!("{:.3}", deg(x) * 1e3)
        });
        row(
            out,
            &format!("{} peak-to-peak [counts]", m.name()),
            p,
            |x| format!("{x:.1}"),
        );
    }
    let joint = 1;
    let series: Vec<Series> = MODES
        .iter()
        .zip(&traces)
        .map(|(m, t)| Series {
            label: m.name(),
            points: t
                .after(1.0)
                .iter()
                .map(|c| (c.t, deg(c.q_d[joint] - c.q[joint]) * 1e3))
                .collect(),
        })
        .collect();
    plot::lines(
        &dir.join("e2-error.svg"),
        &format!("E2 point to point: position error, joint {}", joint + 1),
        "time [s]",
        "q_d - q [mdeg]",
        &series,
    )
    .unwrap();
    let _ = writeln!(out, "\n![e2](e2-error.svg)\n");
    stats
}

/// Real-time repetitions of each benign run.
pub const BENIGN_REAL_TIME_RUNS: usize = 3;
/// Margin of the energy threshold over the benign floor: real-time runs with the monitor
/// active have shown up to 1.7x the floor of passive ones on a joint.
pub const THRESHOLD_MARGIN: f64 = 2.0;

/// Smallest rest threshold the rule gives [J]: below it the benign floor is the sensors'.
pub const REST_THRESHOLD_FLOOR_J: f64 = 1e-5;

/// The largest E_fric and E_rest per joint [J] in motions that generate no energy in theory,
/// observer and hybrid, lockstep and real time, with the shipped monitor acting (so that a trip
/// in normal motion shows, counted per run), and the thresholds derived from them. Returns the
/// energy monitor trips of all runs.
fn benign(out: &mut String) -> u64 {
    let cv = |c: &mut frictiond_model::config::Config| {
        experiment::e2(c);
        c.plant.friction = frictiond_model::config::FrictionModel::CoulombViscous;
    };
    let stribeck = |c: &mut frictiond_model::config::Config| experiment::e3(1.5, 0.02)(c);
    let (obs, hyb) = (CompensationMode::Observer, CompensationMode::Hybrid);
    let mut cases: Vec<(String, Scenario)> = vec![
        (
            "E2, Coulomb-viscous, observer, lockstep".into(),
            Scenario::new("benign-cv", obs, E2_SECONDS, cv),
        ),
        (
            "E2, shipped Stribeck (1.5, 0.02 rad/s), observer, lockstep".into(),
            Scenario::new("benign-stribeck", obs, E2_SECONDS, stribeck),
        ),
    ];
    for mode in [obs, hyb] {
        let m = mode.name();
        cases.push((
            format!("E1, Stribeck x 1.3, {m}, lockstep"),
            Scenario::new(&format!("benign-e1-{m}"), mode, E1_SECONDS, experiment::e1),
        ));
        cases.push((
            format!("E2, LuGre, {m}, lockstep"),
            Scenario::new(
                &format!("benign-lugre-{m}"),
                mode,
                E2_SECONDS,
                experiment::e2,
            ),
        ));
    }
    // Real-time runs differ from run to run (a late command acts a period later still, and the
    // stick-slip at a reversal varies), so they are repeated.
    for k in 1..=BENIGN_REAL_TIME_RUNS {
        for mode in [obs, hyb] {
            let m = mode.name();
            cases.push((
                format!("E1, Stribeck x 1.3, {m}, real time, run {k}"),
                Scenario::new(
                    &format!("benign-e1-{m}-rt"),
                    mode,
                    E1_SECONDS,
                    experiment::e1,
                )
                .real_time(),
            ));
            cases.push((
                format!("E2, LuGre, {m}, real time, run {k}"),
                Scenario::new(
                    &format!("benign-lugre-{m}-rt"),
                    mode,
                    E2_SECONDS,
                    experiment::e2,
                )
                .real_time(),
            ));
        }
    }
    let _ = writeln!(
        out,
        "Largest E_fric [mJ] after t = {E1_SKIP_S} s and largest E_rest [mJ] (the energy \
         generated while a motor's reference rests), with the shipped monitor acting, in motions \
         without a limit cycle (for Coulomb-viscous friction eqs. (15)-(18) say the ideal \
         observer generates nothing; what remains is the discrete filters, the model's f_v \
         against the plant's, hybrid's feedforward leading the motor at a reversal, and, in real \
         time, the loop's extra period of delay at each stick-slip of a velocity reversal). \
         Trips: times a motor's monitor tripped in the run (rising edges of Telemetry \
         `energy_tripped`; in real time what a machine stall spoiled left out, as from every \
         figure).\n"
    );
    let _ = writeln!(
        out,
        "| benign E_fric [mJ] | j1 | j2 | j3 | j4 | j5 | j6 | j7 | trips |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|");
    let (mut worst, mut worst_rest, mut trips) = ([0.0f64; 7], [0.0f64; 7], 0u64);
    let mut rest_rows = String::new();
    for (label, s) in cases {
        let r = record(&s);
        let t = r.trace();
        let (e, _) = t.energy(E1_SKIP_S);
        let rest: J7 =
            std::array::from_fn(|i| r.telemetry.iter().map(|x| x.e_rest[i]).fold(0.0, f64::max));
        let n = u64::from(t.trips());
        trips += n;
        let cells = |v: &J7| {
            v.iter()
                .map(|x| format!(" {:.3} |", x * 1e3))
                .collect::<String>()
        };
        let _ = writeln!(out, "| {label} |{} {n} |", cells(&e));
        let _ = writeln!(rest_rows, "| {label} |{}", cells(&rest));
        for i in 0..7 {
            worst[i] = worst[i].max(e[i]);
            worst_rest[i] = worst_rest[i].max(rest[i]);
        }
    }
    row(out, "worst", &worst, |x| format!("{:.3}", x * 1e3));
    let derived: J7 = worst.map(|w| THRESHOLD_MARGIN * w);
    row(out, &format!("{THRESHOLD_MARGIN} x worst"), &derived, |x| {
        format!("{:.3}", x * 1e3)
    });
    let shipped = shipped_config().energy;
    row(out, "shipped threshold", &shipped.threshold_j.0, |x| {
        format!("{:.3}", x * 1e3)
    });
    let margin: J7 =
        std::array::from_fn(|i| shipped.threshold_j.0[i] / worst[i].max(f64::MIN_POSITIVE));
    row(out, "shipped / worst", &margin, |x| format!("{x:.2}x"));
    let _ = writeln!(out, "\n");
    header(out, "benign E_rest [mJ]");
    out.push_str(&rest_rows);
    row(out, "worst", &worst_rest, |x| format!("{:.4}", x * 1e3));
    let derived_rest: J7 = worst_rest.map(|w| (THRESHOLD_MARGIN * w).max(REST_THRESHOLD_FLOOR_J));
    row(
        out,
        "shipped rest threshold",
        &shipped.rest_threshold_j.0,
        |x| format!("{:.3}", x * 1e3),
    );
    let _ = writeln!(
        out,
        "\nThe rule for `energy.threshold_j`: {THRESHOLD_MARGIN} x the worst benign E_fric of each \
         joint, rounded up; for `energy.rest_threshold_j` the same on E_rest, at least \
         {REST_THRESHOLD_FLOOR_J:e} J. From this run:\n\n```toml\nthreshold_j = [{}]\n\
         rest_threshold_j = [{}]\n```\n",
        derived.iter().map(|x| format!("{:.2e}", x)).collect::<Vec<_>>().join(", "),
        derived_rest.iter().map(|x| format!("{:.2e}", x)).collect::<Vec<_>>().join(", ")
    );
    trips
}

/// E3: the sweep for a limit cycle of the observer alone, then alone against the monitor.
fn e3(out: &mut String, dir: &Path) -> ((J7, J7), (J7, J7)) {
    let _ = writeln!(
        out,
        "Point to point on Stribeck friction (Table I f_c and f_v), observer alone (the monitor \
         measuring, never acting). Limit cycle: the worst oscillation over the last \
         {E2_WINDOW_S} s of the dwells after a move [encoder counts], over all joints; E_fric \
         / f_c the largest over the run and the joints [1e-4 rad].\n"
    );
    let _ = writeln!(out, "| friction | stiction ratio | v_s [rad/s] | observer L | sensor delay [samples] | limit cycle [counts] | E_fric / f_c [1e-4 rad] | end-point error [mdeg] |");
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
    let res = frictiond_model::config::PlantConfig::default().encoder_resolution;
    let mut sweep = |ratio: f64, v_s: f64, l_scale: f64, delay: u32, lugre: bool| {
        let name = format!("e3-sweep-{ratio}-{v_s}-{l_scale}-{delay}-{lugre}");
        let t = run(&Scenario::new(
            &name,
            CompensationMode::Observer,
            E2_SECONDS,
            move |c| {
                experiment::e3(ratio, v_s)(c);
                if lugre {
                    c.plant.friction = frictiond_model::config::FrictionModel::Lugre;
                }
                c.plant.delay_samples = delay;
                c.observer.l.0.iter_mut().for_each(|l| *l *= l_scale);
                experiment::monitor_passive(c);
            },
        ));
        let (err, p2p) = t.end_points(E2_WINDOW_S, E2_AFTER_S);
        let (e, _) = t.energy(E1_SKIP_S);
        let fc = t.config.robot.f_c.0;
        let e_rel = (0..7).map(|i| e[i] / fc[i]).fold(f64::MIN, f64::max);
        let _ = writeln!(
            out,
            "| {} | {ratio} | {v_s} | {} | {delay} | {:.0} | {:.2} | {:.2} |",
            if lugre { "LuGre" } else { "Stribeck" },
            if l_scale == 1.0 {
                "Table I".to_string()
            } else {
                format!("{l_scale} x Table I")
            },
            p2p.iter().fold(0.0f64, |a, b| a.max(*b)) / res,
            e_rel * 1e4,
            err.iter().fold(0.0f64, |a, b| a.max(*b)).to_degrees() * 1e3,
        );
    };
    for ratio in [1.5, 2.0, 3.0] {
        for v_s in [0.1, 0.02, 0.005] {
            sweep(ratio, v_s, 1.0, 0, false);
        }
    }
    sweep(2.0, 0.02, 1.0, 3, false);
    sweep(2.0, 0.02, 0.5, 0, false);
    sweep(3.0, 0.005, 1.0, 0, true);
    let (ratio, v_s) = E3_CONDITION;
    let _ = writeln!(
        out,
        "\nThe stick-slip limit cycle: while a motor sticks, the estimate follows the static \
         friction, which the compensation itself drives, so it ramps like an integrator until \
         breakaway; the friction then drops from f_s to f_c faster than the estimate (Fig. 5) and \
         the motor slips past the end point, sticks, and the ramp starts again in the other \
         direction. It needs a sharp Stribeck drop (v_s = 0.005 rad/s on the link side, 0.8 \
         rad/s at the motor shaft): with v_s >= 0.02 rad/s the motor creeps to rest.\n"
    );
    let (alone, with, lc) = compare(out, false);
    let (_, _, lc_rt) = compare(out, true);
    e3_modes(out);
    let _ = writeln!(
        out,
        "\nWhat E3 shows. The paper's monitor alone (eq. (19) against one threshold, \
         {THRESHOLD_MARGIN} x the benign floor) could not end this cycle (RESULTS of c21088f: \
         0.4 - 1.0x): one slip generates a few tenths of a millijoule, within a factor of 2 - 6 \
         of what normal motion generates at a stick-slip of a reversal, and each time rho \
         recovered the stick-slip restarted at the stuck end point. What tells the two apart is \
         the reference: at rest it asks nothing of the motor, so energy generated then is the \
         limit cycle (benign E_rest is a few microjoules, a slip 0.4 - 1.6 mJ). The shipped \
         monitor applies `rest_threshold_j` to E_rest, per motor (the differential motor of a \
         coupled pair rests while both its joints move), and each trip at rest halves the rho \
         the motor returns to at rest, remembered from end point to end point, so the \
         compensation comes back weaker each time until the stick-slip cannot restart (with \
         rho < 1 a sticking motor's estimate converges instead of ramping to breakaway). The \
         price is the end-point error of the stuck motor, within the friction band \
         (end-point rows). rho never steps (tests/tests/limit_cycle.rs).\n"
    );
    let thr = with.config.energy.threshold_j.0;
    let rest_thr = with.config.energy.rest_threshold_j.0;
    let res = with.config.plant.encoder_resolution;
    let joint = 5;
    let counts = |t: &Trace| -> Vec<(f64, f64)> {
        let base = t.cycles[0].theta_m[joint];
        t.after(E2_AFTER_S)
            .iter()
            .map(|c| (c.t, (c.theta_m[joint] - base) / res))
            .collect()
    };
    plot::lines(
        &dir.join("e3-motor.svg"),
        &format!(
            "E3: motor {} position, stiction ratio {ratio}, v_s {v_s} rad/s",
            joint + 1
        ),
        "time [s]",
        "theta_m - theta_m(0) [encoder counts]",
        &[
            Series {
                label: "observer alone",
                points: counts(&alone),
            },
            Series {
                label: "observer with monitor",
                points: counts(&with),
            },
        ],
    )
    .unwrap();
    let energy: Vec<(f64, f64)> = with
        .after(E2_AFTER_S)
        .iter()
        .map(|c| (c.t, c.e_fric[joint] * 1e3))
        .collect();
    let rho: Vec<(f64, f64)> = with
        .after(E2_AFTER_S)
        .iter()
        .map(|c| (c.t, c.rho[joint]))
        .collect();
    let line: Vec<(f64, f64)> = energy.iter().map(|p| (p.0, thr[joint] * 1e3)).collect();
    let rest_line: Vec<(f64, f64)> = energy
        .iter()
        .map(|p| (p.0, rest_thr[joint] * 1e3))
        .collect();
    let rest_energy: Vec<(f64, f64)> = with
        .after(E2_AFTER_S)
        .iter()
        .map(|c| (c.t, c.e_rest[joint] * 1e3))
        .collect();
    let alone_e: Vec<(f64, f64)> = alone
        .after(E2_AFTER_S)
        .iter()
        .map(|c| (c.t, c.e_fric[joint] * 1e3))
        .collect();
    plot::lines(
        &dir.join("e3-energy.svg"),
        &format!(
            "E3: E_fric and E_rest of motor {} against their thresholds, and rho",
            joint + 1
        ),
        "time [s]",
        "E_fric [mJ], rho [-]",
        &[
            Series {
                label: "E_fric, observer alone",
                points: alone_e,
            },
            Series {
                label: "E_fric, with monitor",
                points: energy,
            },
            Series {
                label: "threshold",
                points: line,
            },
            Series {
                label: "E_rest, with monitor",
                points: rest_energy,
            },
            Series {
                label: "rest threshold",
                points: rest_line,
            },
            Series {
                label: "rho, with monitor",
                points: rho,
            },
        ],
    )
    .unwrap();
    let _ = writeln!(
        out,
        "\n![e3-motor](e3-motor.svg)\n\n![e3-energy](e3-energy.svg)\n"
    );
    (lc, lc_rt)
}

/// E3 at the stick-slip condition in every mode, the shipped monitor acting, lockstep.
fn e3_modes(out: &mut String) {
    let (ratio, v_s) = E3_CONDITION;
    let _ = writeln!(
        out,
        "\nEvery mode with the shipped monitor, stiction ratio {ratio}, v_s {v_s} rad/s, \
         {E3_SECONDS} s, lockstep:\n"
    );
    header(out, "E3, lockstep, shipped monitor");
    for m in MODES {
        let t = run(&Scenario::new(
            &format!("e3-{}", m.name()),
            m,
            E3_SECONDS,
            experiment::e3(ratio, v_s),
        ));
        let res = t.config.plant.encoder_resolution;
        let (err, lc) = t.end_points(E2_WINDOW_S, E2_AFTER_S);
        row(
            out,
            &format!("{} limit cycle [counts]", m.name()),
            &lc,
            |x| format!("{:.0}", x / res),
        );
        row(
            out,
            &format!("{} end-point error [mdeg]", m.name()),
            &err,
            |x| format!("{:.2}", deg(x) * 1e3),
        );
    }
}

/// The drift experiment: E1 with hybrid while the plant's friction rises from Table I to
/// [`DRIFT_FACTOR`] x over [`DRIFT_RAMP_S`]; the online identification against the truth and
/// the drift alert.
fn drift(out: &mut String, dir: &Path, targets: &mut Targets) {
    let ramp = frictiond_model::config::DriftRamp {
        start_s: DRIFT_START_S,
        duration_s: DRIFT_RAMP_S,
        factor: DRIFT_FACTOR,
    };
    let seconds = DRIFT_START_S + DRIFT_RAMP_S + DRIFT_AFTER_S;
    let r = record(&Scenario::new(
        "drift",
        CompensationMode::Hybrid,
        seconds,
        move |c| {
            experiment::e1(c);
            c.plant.drift_factor = frictiond_model::config::Joints::splat(1.0);
            c.plant.drift_ramp = Some(ramp);
        },
    ));
    let cfg = &r.config;
    let (f_c, f_v) = (cfg.robot.f_c.0, cfg.robot.f_v.0);
    let fraction = cfg.identification.drift_alert;
    // Simulated time: of a sample by its seq (SimTruth), of a cycle by the sample it ran on, of
    // a LoopStats by the cycle it was published after.
    let t0 = r.truth.first().map_or(0.0, |x| x.stamp_ns as f64 * 1e-9);
    let of_seq: std::collections::HashMap<u64, f64> = r
        .truth
        .iter()
        .map(|x| (x.seq, x.stamp_ns as f64 * 1e-9 - t0))
        .collect();
    let of_cycle: std::collections::HashMap<u64, f64> = r
        .telemetry
        .iter()
        .filter_map(|t| of_seq.get(&t.seq).map(|&x| (t.cycle, x)))
        .collect();
    let end = DRIFT_START_S + DRIFT_RAMP_S;
    let judged_from = end + DRIFT_JUDGED_AFTER_S;
    let first_alert = r
        .telemetry
        .iter()
        .find(|t| t.friction_drift != 0)
        .and_then(|t| of_seq.get(&t.seq).copied());
    let mut err_c = [0.0f64; 7];
    let mut err_v = [0.0f64; 7];
    let mut last = None;
    let stats_t =
        |st: &frictiond_contract::LoopStats| of_cycle.get(&st.cycles.saturating_sub(1)).copied();
    let mut series_c: Vec<Vec<(f64, f64)>> = vec![Vec::new(); 7];
    for st in &r.stats {
        let Some(t) = stats_t(st) else { continue };
        for i in 0..7 {
            series_c[i].push((t, st.f_c_hat[i] / f_c[i]));
        }
        if t >= judged_from {
            for i in 0..7 {
                err_c[i] = err_c[i].max((st.f_c_hat[i] / (f_c[i] * DRIFT_FACTOR) - 1.0).abs());
                err_v[i] = err_v[i].max((st.f_v_hat[i] / (f_v[i] * DRIFT_FACTOR) - 1.0).abs());
            }
        }
        last = Some(st);
    }
    let alerts = last.map_or(0, |s| s.friction_drift_alerts);
    let _ = writeln!(
        out,
        "E1 with hybrid compensation for {seconds:.0} s (lockstep) while the plant's friction \
         (f_c and f_v of every motor) rises linearly from Table I to {DRIFT_FACTOR}x between \
         t = {DRIFT_START_S} s and {end} s (`plant.drift_ramp`). frictiond identifies f_c and f_v \
         online (daemon/src/online_friction.rs: recursive least squares on tau_f_hat, forgetting \
         {} s, above {} rad/s) and raises the alert when a parameter is beyond {:.0} % of its \
         calibrated value (`robot.f_c`, `robot.f_v`) for {} s. Error: the largest \
         |identified / true - 1| from {DRIFT_JUDGED_AFTER_S} s after the ramp's end.\n",
        cfg.identification.forgetting_s,
        cfg.identification.min_speed,
        fraction * 100.0,
        cfg.identification.drift_hold_s,
    );
    header(out, "drift");
    let last_c = last.map_or([0.0; 7], |s| s.f_c_hat);
    let last_sd = last.map_or([0.0; 7], |s| s.f_c_sd);
    row(
        out,
        "true f_c at the end [Nm]",
        &f_c.map(|x| x * DRIFT_FACTOR),
        |x| format!("{x:.3}"),
    );
    row(out, "identified f_c at the end [Nm]", &last_c, |x| {
        format!("{x:.3}")
    });
    row(out, "its standard error [Nm]", &last_sd, |x| {
        format!("{x:.3}")
    });
    row(out, "f_c error [%]", &err_c, |x| {
        format!("{:.1}", x * 100.0)
    });
    row(out, "f_v error [%]", &err_v, |x| {
        format!("{:.1}", x * 100.0)
    });
    let at = first_alert.map(|t| (t, ramp.at(t)));
    let _ = writeln!(
        out,
        "\nAlerts (LoopStats `friction_drift_alerts`): {alerts}; the first at {}.\n",
        at.map_or("none".into(), |(t, f)| format!(
            "t = {t:.2} s, with the truth at {f:.3}x (the alert's level {:.2}x)",
            1.0 + fraction
        ))
    );
    let labels = [
        "motor 1", "motor 2", "motor 3", "motor 4", "motor 5", "motor 6", "motor 7",
    ];
    let mut series: Vec<Series> = labels
        .iter()
        .zip(series_c)
        .map(|(label, points)| Series { label, points })
        .collect();
    let truth: Vec<(f64, f64)> = (0..=200)
        .map(|k| {
            let t = seconds * k as f64 / 200.0;
            (t, ramp.at(t))
        })
        .collect();
    series.push(Series {
        label: "truth",
        points: truth,
    });
    plot::lines(
        &dir.join("drift-f_c.svg"),
        "Drift: identified f_c over its calibrated value, per motor",
        "time [s]",
        "f_c_hat / f_c [-]",
        &series,
    )
    .unwrap();
    let _ = writeln!(out, "![drift](drift-f_c.svg)\n");
    targets.add(
        &format!(
            "Drift {DRIFT_FACTOR}x over {DRIFT_RAMP_S} s: f_c tracked within 5 % from \
             {DRIFT_JUDGED_AFTER_S} s after its end, every motor"
        ),
        format!(
            "{:.1} % at most (f_v: {:.1} % at most)",
            worst(&err_c) * 100.0,
            worst(&err_v) * 100.0
        ),
        worst(&err_c) <= 0.05,
    );
    targets.add(
        &format!(
            "Drift alert fires once, not before the truth passes {:.2}x",
            1.0 + fraction
        ),
        format!(
            "{alerts} alert(s), the first with the truth at {}",
            at.map_or("-".into(), |(_, f)| format!("{f:.3}x"))
        ),
        alerts == 1 && at.is_some_and(|(_, f)| f > 1.0 + fraction),
    );
}

/// The drift experiment's ramp: start [s], length [s], final factor, and how long the run goes
/// on after it [s]; the tracking is judged from this long after its end [s].
pub const DRIFT_START_S: f64 = 5.0;
/// See [`DRIFT_START_S`].
pub const DRIFT_RAMP_S: f64 = 60.0;
/// See [`DRIFT_START_S`].
pub const DRIFT_FACTOR: f64 = 1.3;
/// See [`DRIFT_START_S`].
pub const DRIFT_AFTER_S: f64 = 15.0;
/// See [`DRIFT_START_S`].
pub const DRIFT_JUDGED_AFTER_S: f64 = 10.0;

/// E3 at the stick-slip condition: observer alone against observer with the shipped monitor.
fn compare(out: &mut String, rt: bool) -> (Trace, Trace, (J7, J7)) {
    let (ratio, v_s) = E3_CONDITION;
    let clocking = if rt { "real time" } else { "lockstep" };
    let _ = writeln!(
        out,
        "\nObserver alone against observer with the shipped monitor (config/dlr-medical.toml \
         `[energy]`), stiction ratio {ratio}, v_s {v_s} rad/s, {E3_SECONDS} s, {clocking}:\n"
    );
    let (alone, with) = e3_pair(if rt { "-rt" } else { "" }, E3_SEEDS[0]);
    let (alone, with) = if rt {
        (run(&alone.real_time()), run(&with.real_time()))
    } else {
        (run(&alone), run(&with))
    };
    let res = with.config.plant.encoder_resolution;
    let (err_a, lc_a) = alone.end_points(E2_WINDOW_S, E2_AFTER_S);
    let (err_m, lc_m) = with.end_points(E2_WINDOW_S, E2_AFTER_S);
    let (e_a, _) = alone.energy(E1_SKIP_S);
    let (e_m, rho_m) = with.energy(E1_SKIP_S);
    let thr = with.config.energy.threshold_j.0;
    header(out, &format!("E3, {clocking}"));
    row(out, "limit cycle alone [counts]", &lc_a, |x| {
        format!("{:.0}", x / res)
    });
    row(out, "limit cycle with monitor [counts]", &lc_m, |x| {
        format!("{:.0}", x / res)
    });
    let ratio_lc: J7 = std::array::from_fn(|i| lc_a[i] / lc_m[i].max(res));
    row(out, "alone / with monitor", &ratio_lc, |x| {
        format!("{x:.1}x")
    });
    let slips = |t: &Trace| {
        t.slips(E2_AFTER_S, E3_SETTLE_S, E3_SLIP_SPEED)
            .map(|n| n as f64)
    };
    row(out, "slips alone", &slips(&alone), |x| format!("{x:.0}"));
    row(out, "slips with monitor", &slips(&with), |x| {
        format!("{x:.0}")
    });
    row(out, "E_fric max alone [mJ]", &e_a, |x| {
        format!("{:.2}", x * 1e3)
    });
    row(out, "threshold [mJ]", &thr, |x| format!("{:.2}", x * 1e3));
    row(out, "E_fric max with monitor [mJ]", &e_m, |x| {
        format!("{:.2}", x * 1e3)
    });
    row(out, "rho min with monitor", &rho_m, |x| format!("{x:.2}"));
    let rest_max: J7 =
        std::array::from_fn(|i| with.cycles.iter().map(|c| c.e_rest[i]).fold(0.0, f64::max));
    row(out, "E_rest max with monitor [mJ]", &rest_max, |x| {
        format!("{:.3}", x * 1e3)
    });
    row(
        out,
        "rest threshold [mJ]",
        &with.config.energy.rest_threshold_j.0,
        |x| format!("{:.3}", x * 1e3),
    );
    row(out, "end-point error alone [mdeg]", &err_a, |x| {
        format!("{:.2}", deg(x) * 1e3)
    });
    row(out, "end-point error with monitor [mdeg]", &err_m, |x| {
        format!("{:.2}", deg(x) * 1e3)
    });
    (alone, with, (lc_a, lc_m))
}

/// Runs what `only` selects (everything for `None`) and returns the report.
/// The issue's targets against this run, one row each.
struct Targets(Vec<(String, String, bool)>);

impl Targets {
    fn add(&mut self, target: &str, result: String, met: bool) {
        self.0.push((target.into(), result, met));
    }

    fn table(&self) -> String {
        let mut t = String::from("| target | this run | met |\n|---|---|---|\n");
        for (target, result, met) in &self.0 {
            let _ = writeln!(
                t,
                "| {target} | {result} | {} |",
                if *met { "yes" } else { "no" }
            );
        }
        t
    }
}

fn worst(v: &J7) -> f64 {
    v.iter().fold(f64::MIN, |a, b| a.max(*b))
}

fn least(v: &J7) -> f64 {
    v.iter().fold(f64::MAX, |a, b| a.min(*b))
}

/// The issue's E1 targets for hybrid in one clocking: max <= 10 mdeg and RMS <= 2 mdeg on every
/// joint.
fn hybrid_targets(targets: &mut Targets, clocking: &str, hyb: &(J7, J7)) {
    targets.add(
        &format!("E1 hybrid max error <= 10 mdeg on every joint, {clocking}"),
        mdeg_range(&hyb.0, 1),
        worst(&hyb.0) <= 0.01f64.to_radians(),
    );
    targets.add(
        &format!("E1 hybrid RMS error <= 2 mdeg on every joint, {clocking}"),
        mdeg_range(&hyb.1, 2),
        worst(&hyb.1) <= 0.002f64.to_radians(),
    );
}

/// "least - worst mdeg" of per-joint angles [rad], `digits` after the point.
fn mdeg_range(v: &J7, digits: usize) -> String {
    format!(
        "{:.digits$} - {:.digits$} mdeg",
        deg(least(v)) * 1e3,
        deg(worst(v)) * 1e3
    )
}

fn ratios(a: &J7, b: &J7) -> J7 {
    std::array::from_fn(|i| a[i] / b[i])
}

/// Runs what `only` selects (everything for `None`) and returns the report.
pub fn generate(dir: &Path, only: Option<&[String]>) -> String {
    let on = |k: &str| only.is_none_or(|o| o.iter().any(|x| x == k));
    let mut out = String::new();
    let mut targets = Targets(Vec::new());
    let mut e1_lockstep = None;
    if on("e1") {
        let _ = writeln!(out, "## E1: periodic trajectory, lockstep\n");
        let s = e1(&mut out, dir, false);
        let (obs, none, model) = (s[OBSERVER], s[NONE], s[MODEL]);
        targets.add(
            "E1 observer max error <= 10 mdeg on every joint",
            mdeg_range(&obs.0, 1),
            worst(&obs.0) <= 0.01f64.to_radians(),
        );
        targets.add(
            "E1 observer RMS error <= 3 mdeg on every joint",
            mdeg_range(&obs.1, 2),
            worst(&obs.1) <= 0.003f64.to_radians(),
        );
        let (rn, rm) = (ratios(&none.0, &obs.0), ratios(&model.0, &obs.0));
        targets.add(
            "E1 observer >= 10x better than none (max) on every joint",
            format!("{:.1}x at least", least(&rn)),
            least(&rn) >= 10.0,
        );
        targets.add(
            "E1 observer >= 3x better than model (max) on every joint",
            format!("{:.1}x at least", least(&rm)),
            least(&rm) >= 3.0,
        );
        hybrid_targets(&mut targets, "lockstep", &s[HYBRID]);
        e1_lockstep = Some(obs);
    }
    if on("e1rt") {
        let _ = writeln!(out, "## E1: periodic trajectory, real time\n");
        let s = e1(&mut out, dir, true);
        hybrid_targets(&mut targets, "real time", &s[HYBRID]);
        if let Some(ls) = e1_lockstep {
            let r = ratios(&s[OBSERVER].0, &ls.0);
            targets.add(
                "E1 real time within 1.5x of lockstep (observer, max, shipped monitor)",
                format!("{:.2}x at most", worst(&r)),
                worst(&r) <= 1.5,
            );
        }
    }
    if on("e2") {
        let _ = writeln!(
            out,
            "## E2: point to point, end-point accuracy and limit cycles\n"
        );
        let s = e2(&mut out, dir);
        let (model, obs, hyb) = (s[MODEL], s[OBSERVER], s[HYBRID]);
        for (name, m) in [("observer", &obs), ("hybrid", &hyb)] {
            targets.add(
                &format!("E2 {name} end-point error <= 1 mdeg on every joint"),
                format!("{:.3} mdeg at most", deg(worst(&m.0)) * 1e3),
                worst(&m.0) <= 0.001f64.to_radians(),
            );
        }
        let floor = ratios(&obs.1, &s[NONE].1);
        let floor_h = ratios(&hyb.1, &s[NONE].1);
        targets.add(
            "E2 observer: no limit cycle (peak-to-peak < 10 encoder counts)",
            format!(
                "{:.0} - {:.0} counts; without compensation {:.0} - {:.0} (sensor noise through \
                 LuGre's pre-sliding): observer {:.1} - {:.1}x, hybrid {:.1} - {:.1}x the \
                 no-compensation floor",
                least(&obs.1),
                worst(&obs.1),
                least(&s[NONE].1),
                worst(&s[NONE].1),
                least(&floor),
                worst(&floor),
                least(&floor_h),
                worst(&floor_h)
            ),
            worst(&obs.1) < 10.0,
        );
        targets.add(
            "E2 model-based compensation shows an end-point limit cycle",
            format!("{:.0} - {:.0} counts", least(&model.1), worst(&model.1)),
            least(&model.1) > 10.0 * worst(&obs.1),
        );
    }
    if on("panda") {
        let _ = writeln!(
            out,
            "## E1 on the Franka Panda (URDF, motor side assumed), lockstep\n\n\
             `config/panda.toml` at 1 kHz: the Panda's URDF from example-robot-data, motor-side \
             values stated there as assumptions, the E1 edits (periodic trajectory, Stribeck \
             friction drifted to 1.3x).\n"
        );
        let r = panda(&mut out);
        targets.add(
            "Panda E1 lockstep: observer >= 5x better than none (max) on every joint",
            format!("{:.1}x at least", least(&r)),
            least(&r) >= 5.0,
        );
    }
    if on("e4") {
        let _ = writeln!(
            out,
            "## E4: the link side, collision detection, isolation and reaction\n"
        );
        e4(&mut out, dir, &mut targets);
    }
    if on("benign") {
        let _ = writeln!(out, "## The energy monitor's threshold: the benign floor\n");
        let trips = benign(&mut out);
        targets.add(
            &format!(
                "No energy monitor trip in any E1 or E2 run, observer and hybrid, lockstep and \
                 real time ({BENIGN_REAL_TIME_RUNS} real-time runs each)"
            ),
            format!("{trips} trips"),
            trips == 0,
        );
    }
    if on("e3") {
        let _ = writeln!(
            out,
            "## E3: Stribeck overcompensation and the energy monitor (Sec. II.C, Fig. 5)\n"
        );
        let (lockstep, real_time) = e3(&mut out, dir);
        let res = frictiond_model::config::PlantConfig::default().encoder_resolution;
        for (clocking, (alone, with)) in [("lockstep", lockstep), ("real time", real_time)] {
            let r: Vec<f64> = (0..7)
                .filter(|&i| alone[i] > 3000.0 * res)
                .map(|i| alone[i] / with[i].max(res))
                .collect();
            let least_r = r.iter().fold(f64::MAX, |a, b| a.min(*b));
            targets.add(
                &format!(
                    "E3 limit-cycle amplitude >= 5x smaller with the monitor ({clocking}, every \
                     joint with a limit cycle)"
                ),
                format!("{least_r:.1}x at least, on {} joints", r.len()),
                least_r >= 5.0,
            );
        }
    }
    if on("drift") {
        let _ = writeln!(
            out,
            "## Friction tracked over time: a drift of 1.3x over 60 s\n"
        );
        drift(&mut out, dir, &mut targets);
    }
    let mut report = String::from("# frictiond: the paper's experiments, reproduced\n\n");
    let _ = writeln!(
        report,
        "Generated by `scripts/experiments.sh` from real hal-sim and frictiond processes over \
         shared memory, on the shipped 3 kHz configuration with the edits each section names. \
         Lockstep runs are deterministic; real-time runs (SCHED_FIFO when run as root) vary \
         from run to run. `tests/tests/experiments.rs` asserts the paper's claims on the same \
         code in CI.\n"
    );
    if !targets.0.is_empty() {
        let _ = writeln!(report, "## Targets\n\n{}", targets.table());
    }
    report + &out
}
