//! The plots of one run, one SVG file each, under stable names (monitor/README.md):
//!
//! | file | shows |
//! |---|---|
//! | `tracking_error.svg` | q_d - q of every joint [mdeg] against time [s] |
//! | `external_torque.svg` | the link side's tau_ext_hat of every joint [Nm] (with SimTruth, the true tau_ext too) |
//! | `friction_jN.svg` | joint N: tau_f_hat, tau_f_model and (with SimTruth) the true tau_f [Nm, motor side] |
//! | `friction_tracking.svg` | per motor, f_c_hat / f_c calibrated of every LoopStats, ±2 sd shaded, the drift alert's bounds and its alerts (`plot/friction_tracking.rs`) |
//! | `energy_rho_jN.svg` | joint N: E_fric with the threshold [mJ] above, rho [-] below |
//! | `wake_latency.svg` | the wake-latency histogram of the last LoopStats [us], log-log |
//!
//! Time is the control clock from the first recorded cycle ([`Run::times`]). Only cycles that
//! ran the controller are drawn: a cycle flagged `TELEMETRY_NO_STEP` (INIT, or no new sample)
//! repeats the last estimates, so it is left out; a line joins across a few of them and breaks
//! where more than [`GAP_CYCLES`] periods in a row are missing (a lost stream, FAULT, INIT
//! after a restart). The true friction of a cycle is the `SimTruth` of the sample it ran on
//! (same `seq`).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use frictiond_contract::histogram::{bucket_lower_ns, bucket_upper_ns, percentile_ns};
use frictiond_contract::{LoopStats, HIST_BUCKETS, MAX_JOINTS, TELEMETRY_NO_STEP, TIMING_LOCKSTEP};

use super::chart::{histogram, lines, panels, Bar, Panel, Series};
use super::friction_tracking::tracking;
use super::{PlotError, Run};
use crate::names::fmt_ns_ascii;

/// A line breaks where this many control periods in a row did not run the controller.
pub const GAP_CYCLES: u64 = 10;
/// The same without a known period [s].
const GAP_S: f64 = 0.01;

/// The wake-latency axis covers at least 1 us to 1 ms [us] (the live view's range).
const WAKE_SPAN_US: (f64, f64) = (1.0, 1000.0);

/// Millidegrees per radian.
const MDEG_PER_RAD: f64 = 180e3 / std::f64::consts::PI;

/// What [`render`] wrote.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Rendered {
    /// The files, in the order of the table above.
    pub files: Vec<PathBuf>,
    /// Plots left out and why (`wake_latency.svg: no LoopStats recorded`).
    pub skipped: Vec<String>,
}

/// [`render_with_stats`] without the series of `LoopStats` (`run.stats`, the last, is all
/// there is): every plot but `friction_tracking.svg`.
pub fn render(run: &Run, dir: &Path) -> Result<Rendered, PlotError> {
    render_with_stats(run, &[], dir)
}

/// Writes the plots of `run` and of its `LoopStats` in the order recorded, `stats`, into the
/// directory `dir` (which must exist), replacing files of the same names; fails on a run
/// without telemetry or a file that cannot be written.
pub fn render_with_stats(
    run: &Run,
    stats: &[LoopStats],
    dir: &Path,
) -> Result<Rendered, PlotError> {
    let times = run.times();
    let stepped: Vec<usize> = (0..run.telemetry.len())
        .filter(|&k| run.telemetry[k].flags & TELEMETRY_NO_STEP == 0)
        .collect();
    if stepped.is_empty() {
        return Err(PlotError::NoTelemetry {
            path: run.source.clone(),
        });
    }
    let summary = run.summary();
    let mut out = Rendered::default();
    let write = |out: &mut Rendered, name: &str, draw: &dyn Fn(&Path) -> Result<(), String>| {
        let path = dir.join(name);
        draw(&path).map_err(|reason| PlotError::Write {
            path: path.display().to_string(),
            reason,
        })?;
        out.files.push(path);
        Ok::<(), PlotError>(())
    };
    let gap = run.period_s().map_or(GAP_S, |p| GAP_CYCLES as f64 * p);
    let series = |f: &dyn Fn(usize) -> Option<f64>| -> Vec<(f64, f64)> {
        let mut out = Vec::with_capacity(stepped.len());
        let mut prev: Option<f64> = None;
        for &k in &stepped {
            let Some(y) = f(k) else { continue };
            let t = times[k];
            if prev.is_some_and(|p| t - p > gap) {
                out.push((t, f64::NAN));
            }
            out.push((t, y));
            prev = Some(t);
        }
        out
    };
    let tel = &run.telemetry;
    let joints = run.n_joints().max(1);
    let names: Vec<String> = (1..=joints).map(|j| format!("j{j}")).collect();

    let error: Vec<Series> = (0..joints)
        .map(|i| Series {
            label: &names[i],
            points: series(&|k| Some(tel[k].q_err[i] * MDEG_PER_RAD)),
        })
        .collect();
    write(&mut out, "tracking_error.svg", &|p| {
        lines(
            p,
            &format!("Tracking error q_d - q per joint (link side, q = theta - K^-1 tau measured)\n{summary}"),
            "time [s]",
            "q_d - q [mdeg]",
            &error,
        )
    })?;

    let true_ext: HashMap<u64, [f64; MAX_JOINTS]> =
        run.truth.iter().map(|t| (t.seq, t.tau_ext)).collect();
    let ext_names: Vec<String> = (1..=joints).map(|j| format!("true j{j}")).collect();
    let mut external: Vec<Series> = (0..joints)
        .map(|i| Series {
            label: &names[i],
            points: series(&|k| Some(tel[k].tau_ext_hat[i])),
        })
        .collect();
    for i in 0..joints {
        let points = series(&|k| true_ext.get(&tel[k].seq).map(|f| f[i]));
        if points.iter().any(|p| p.1 != 0.0) {
            external.push(Series {
                label: &ext_names[i],
                points,
            });
        }
    }
    write(&mut out, "external_torque.svg", &|p| {
        lines(
            p,
            &format!("External joint torque tau_ext_hat per joint (link side)\n{summary}"),
            "time [s]",
            "tau_ext [Nm]",
            &external,
        )
    })?;

    let truth: HashMap<u64, [f64; MAX_JOINTS]> =
        run.truth.iter().map(|t| (t.seq, t.tau_f)).collect();
    for i in 0..joints {
        let mut s = vec![
            Series {
                label: "tau_f_hat (observer)",
                points: series(&|k| Some(tel[k].tau_f_hat[i])),
            },
            Series {
                label: "model f_c sgn(v) + f_v v",
                points: series(&|k| Some(tel[k].tau_f_model[i])),
            },
        ];
        let true_f = series(&|k| truth.get(&tel[k].seq).map(|f| f[i]));
        if !true_f.is_empty() {
            s.push(Series {
                label: "truth tau_f (SimTruth)",
                points: true_f,
            });
        }
        write(&mut out, &format!("friction_j{}.svg", i + 1), &|p| {
            lines(
                p,
                &format!("Motor friction of joint {} (motor side)\n{summary}", i + 1),
                "time [s]",
                "friction torque [Nm]",
                &s,
            )
        })?;
    }

    match tracking(run, stats) {
        Ok(t) => write(&mut out, "friction_tracking.svg", &|p| t.draw(p, &summary))?,
        Err(why) => out.skipped.push(why.into()),
    }

    let t_end = stepped.last().map_or(0.0, |&k| times[k]);
    let t_start = times[stepped[0]];
    for i in 0..joints {
        let mut energy = vec![Series {
            label: "E_fric",
            points: series(&|k| Some(tel[k].e_fric[i] * 1e3)),
        }];
        if let Some(thr) = run.stats.as_ref().map(|s| s.e_fric_threshold[i] * 1e3) {
            energy.push(Series {
                label: "threshold",
                points: vec![(t_start, thr), (t_end, thr)],
            });
        }
        let rho = [Series {
            label: "rho",
            points: series(&|k| Some(tel[k].rho[i])),
        }];
        write(&mut out, &format!("energy_rho_j{}.svg", i + 1), &|p| {
            panels(
                p,
                &format!(
                    "Friction energy and compensation scale of joint {}\n{summary}",
                    i + 1
                ),
                "time [s]",
                &[
                    Panel {
                        y_label: "E_fric [mJ]",
                        series: &energy,
                        y_range: None,
                        bands: &[],
                        markers: &[],
                    },
                    Panel {
                        y_label: "rho [-]",
                        series: &rho,
                        y_range: Some((0.0, 1.05)),
                        bands: &[],
                        markers: &[],
                    },
                ],
            )
        })?;
    }

    match run.stats.as_ref().map(|s| &s.wake_latency) {
        Some(h) if h.count > 0 => {
            let bars: Vec<Bar> = (0..HIST_BUCKETS)
                .filter(|&b| h.buckets[b] > 0)
                .map(|b| {
                    let hi = bucket_upper_ns(b) as f64 * 1e-3;
                    // Bucket 0 is [0, 16 ns): drawn from 8 ns on the log axis.
                    let lo = (bucket_lower_ns(b) as f64 * 1e-3).max(hi / 2.0);
                    Bar {
                        lo,
                        hi,
                        count: h.buckets[b] as f64,
                    }
                })
                .collect();
            let pct = |q| percentile_ns(h, q).map_or_else(|| "-".into(), fmt_ns_ascii);
            let lockstep = run
                .stats
                .as_ref()
                .is_some_and(|s| s.timing == TIMING_LOCKSTEP);
            let title = format!(
                "Wake latency{}: {} wakes, p50 {}, p99 {}, p99.9 {}, max {}\n{summary}",
                if lockstep {
                    " (lockstep: no wake schedule, 0)"
                } else {
                    " since the loop started"
                },
                h.count,
                pct(0.5),
                pct(0.99),
                pct(0.999),
                fmt_ns_ascii(h.max_ns.max(0) as u64),
            );
            write(&mut out, "wake_latency.svg", &|p| {
                histogram(
                    p,
                    &title,
                    ("wake latency [us]", "wakes per bucket [count]"),
                    "wake latency (last LoopStats)",
                    &bars,
                    WAKE_SPAN_US,
                )
            })?;
        }
        Some(_) => out
            .skipped
            .push("wake_latency.svg: the last LoopStats counts no wake".into()),
        None => out
            .skipped
            .push("wake_latency.svg: no LoopStats recorded".into()),
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test code: a panic is the failure report

    use frictiond_contract::{LoopStats, SimTruth, Telemetry};

    use super::*;

    fn run(truth: bool) -> Run {
        let mut stats = LoopStats::zeroed();
        stats.period_ns = 1_000_000;
        let telemetry = (0..2000u64)
            .map(|k| {
                let mut t = Telemetry::zeroed();
                t.n_joints = 2;
                t.cycle = k;
                t.seq = k;
                t.q_err = [(k as f64 * 1e-2).sin() * 1e-5; MAX_JOINTS];
                // 100 cycles without a step: a gap; 5 alone: joined.
                if (800..900).contains(&k) || (1500..1505).contains(&k) {
                    t.flags = TELEMETRY_NO_STEP;
                }
                t
            })
            .collect();
        let truth = if truth {
            (0..2000u64)
                .map(|k| {
                    let mut s = SimTruth::zeroed();
                    s.seq = k;
                    s
                })
                .collect()
        } else {
            Vec::new()
        };
        Run {
            source: "unit".into(),
            robot: "r".into(),
            telemetry,
            truth,
            stats: Some(Box::new(stats)),
            config_rate_hz: None,
        }
    }

    fn dir(tag: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("frictionmon-fig-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_line_breaks_where_the_controller_did_not_run_for_long() {
        let d = dir("gap");
        let r = render(&run(false), &d).unwrap();
        let names: Vec<String> = r
            .files
            .iter()
            .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            [
                "tracking_error.svg",
                "external_torque.svg",
                "friction_j1.svg",
                "friction_j2.svg",
                "energy_rho_j1.svg",
                "energy_rho_j2.svg"
            ],
            "n_joints files; no histogram without counted wakes"
        );
        assert_eq!(
            r.skipped,
            [
                "friction_tracking.svg: only the last LoopStats given (render_with_stats takes \
                 them all)",
                "wake_latency.svg: the last LoopStats counts no wake"
            ]
        );
        let svg = std::fs::read_to_string(d.join("tracking_error.svg")).unwrap();
        let j1 = svg
            .lines()
            .filter(|l| l.starts_with("<polyline") && l.contains("stroke=\"#1F77B4\""))
            .count();
        assert_eq!(j1, 2 + 1, "two pieces and the legend's sample");
        assert!(
            svg.contains("robot r, 1000 Hz period, none, 2.00 s, unit"),
            "{svg}"
        );
        let f = std::fs::read_to_string(d.join("friction_j1.svg")).unwrap();
        assert!(!f.contains("truth"), "no truth without SimTruth");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn the_truth_is_drawn_when_recorded_and_an_unwritable_file_names_itself() {
        let d = dir("truth");
        render(&run(true), &d).unwrap();
        let f = std::fs::read_to_string(d.join("friction_j2.svg")).unwrap();
        assert!(f.contains("truth tau_f (SimTruth)"));
        std::fs::remove_dir_all(&d).unwrap();
        let e = render(&run(true), &d).unwrap_err();
        assert!(
            matches!(&e, PlotError::Write { path, .. } if path.ends_with("tracking_error.svg")),
            "{e}"
        );
    }
}
