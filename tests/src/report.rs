//! docs/results/RESULTS.md: every experiment of [`crate::experiment`] run, tabulated and
//! plotted. What the tests assert is stated next to each table.

use std::fmt::Write;
use std::path::Path;

use frictiond_shared::config::CompensationMode;

use crate::experiment::{self, Scenario, Trace, J7};
use crate::plot::{self, Series};

const MODES: [CompensationMode; 3] = [
    CompensationMode::None,
    CompensationMode::Model,
    CompensationMode::Observer,
];
/// E1: 2 s of startup (INIT, brake release, the 1 s fade-in), then one 10 s trajectory period.
pub const E1_SKIP_S: f64 = 2.0;
/// E1 length [s].
pub const E1_SECONDS: f64 = 12.0;

fn progress(what: &str) {
    eprintln!("experiments: {what}");
}

fn run(s: &Scenario) -> Trace {
    progress(&format!("running {} ({:.0} s)", s.name, s.seconds));
    let started = std::time::Instant::now();
    let t = experiment::run(s).unwrap_or_else(|e| panic!("{e}"));
    progress(&format!(
        "  {} cycles in {:.1} s",
        t.cycles.len(),
        started.elapsed().as_secs_f64()
    ));
    t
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
fn e1(out: &mut String, dir: &Path, rt: bool) -> Vec<(J7, J7)> {
    let tag = if rt { "e1-realtime" } else { "e1" };
    let traces: Vec<Trace> = MODES
        .iter()
        .map(|&m| {
            let s = Scenario::new(
                &format!("{tag}-{}", m.name()),
                m,
                E1_SECONDS,
                experiment::e1,
            );
            run(&if rt { s.real_time() } else { s })
        })
        .collect();
    let stats: Vec<(J7, J7)> = traces.iter().map(|t| t.tracking(E1_SKIP_S)).collect();
    header(out, "|q_d - q| [mdeg]");
    for (m, (max, rms)) in MODES.iter().zip(&stats) {
        row(out, &format!("{} max", m.name()), max, |x| {
            format!("{:.2}", deg(x) * 1e3)
        });
        row(out, &format!("{} RMS", m.name()), rms, |x| {
            format!("{:.2}", deg(x) * 1e3)
        });
    }
    let obs = &stats[2];
    let ratio = |k: usize, f: &dyn Fn(&(J7, J7)) -> &J7| -> J7 {
        std::array::from_fn(|i| f(&stats[k])[i] / f(obs)[i])
    };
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
        fig8(out, dir, &traces[2]);
    }
    stats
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
    row(out, "RMS / max |tau_f|", &r, |x| {
        format!("{:.1} %", x * 100.0)
    });
    let _ = writeln!(out, "\n![fig8](fig8-friction.svg)\n");
}

/// Runs what `only` selects (everything for `None`) and returns the report.
pub fn generate(dir: &Path, only: Option<&[String]>) -> String {
    let on = |k: &str| only.is_none_or(|o| o.iter().any(|x| x == k));
    let mut out = String::new();
    let _ = writeln!(out, "# frictiond: the paper's experiments, reproduced\n");
    if on("e1") {
        let _ = writeln!(out, "## E1: periodic trajectory, lockstep\n");
        e1(&mut out, dir, false);
    }
    if on("e1rt") {
        let _ = writeln!(out, "## E1: periodic trajectory, real time\n");
        e1(&mut out, dir, true);
    }
    out
}
