//! `friction_tracking.svg`: frictiond's online friction identification over a run, from every
//! `LoopStats` recorded. Per motor, the identified Coulomb friction over its calibrated value,
//! `f_c_hat / f_c_calibrated`, against time, shaded 2 standard errors (`f_c_sd`) either side;
//! the drift alert's bounds `1 ± friction_drift_fraction`; and a black cross where
//! `friction_drift_alerts` counted an alert, on each motor then beyond it (its
//! `friction_drift` bit: f_c or f_v), or on the upper bound when the bit fell again before the
//! `LoopStats`. A motor without a calibrated f_c has no line; a line breaks at a daemon restart
//! (the identification starts again from the calibration).

use std::path::Path;

use frictiond_contract::LoopStats;

use super::chart::{panels, Band, Panel, Series};
use super::Run;
use crate::friction::{drift_motors, ratio};

/// Standard errors either side of the estimate in the band.
const BAND_SD: f64 = 2.0;

/// What `friction_tracking.svg` draws.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Tracking {
    /// Per motor with a calibrated f_c: its legend entry and (time [s], ratio [-]) points.
    lines: Vec<(String, Vec<(f64, f64)>)>,
    /// Per line: (time, ratio - 2 sd, ratio + 2 sd) [s, -, -].
    bands: Vec<Vec<(f64, f64, f64)>>,
    /// The alert's bounds (the upper, a break, the lower) [s, -], empty without an alert.
    alert: Vec<(f64, f64)>,
    /// Where an alert was counted [s, -].
    alerts: Vec<(f64, f64)>,
    /// The last `LoopStats`' alert fraction [-].
    fraction: f64,
}

/// The plot of `stats` (the `LoopStats` of `run`, in the order recorded), or why there is
/// none.
pub(super) fn tracking(run: &Run, stats: &[LoopStats]) -> Result<Tracking, &'static str> {
    if stats.is_empty() {
        return Err(if run.stats.is_some() {
            "friction_tracking.svg: only the last LoopStats given (render_with_stats takes \
             them all)"
        } else {
            "friction_tracking.svg: no LoopStats recorded"
        });
    }
    let times = run.stats_times(stats);
    // The LoopStats placed on the time axis, each with whether it starts a daemon run.
    let mut prev_run = None;
    let placed: Vec<(f64, &LoopStats, bool)> = times
        .iter()
        .zip(stats)
        .filter_map(|(t, s)| t.map(|t| (t, s)))
        .map(|(t, s)| {
            let new_run = prev_run != Some(s.run_id);
            prev_run = Some(s.run_id);
            (t, s, new_run)
        })
        .collect();
    let mut lines = Vec::new();
    let mut bands = Vec::new();
    for i in 0..run.n_joints() {
        let (mut line, mut band) = (Vec::new(), Vec::new());
        for &(t, s, new_run) in &placed {
            let Some(r) = ratio(s.f_c_hat[i], s.f_c_calibrated[i]) else {
                continue;
            };
            if new_run && !line.is_empty() {
                line.push((t, f64::NAN));
                band.push((t, f64::NAN, f64::NAN));
            }
            let sd = ratio(BAND_SD * s.f_c_sd[i], s.f_c_calibrated[i]).map_or(0.0, f64::abs);
            line.push((t, r));
            band.push((t, r - sd, r + sd));
        }
        if !line.is_empty() {
            lines.push((format!("motor {}", i + 1), line));
            bands.push(band);
        }
    }
    if lines.is_empty() {
        return Err("friction_tracking.svg: no calibrated f_c in the LoopStats recorded");
    }
    let fraction = stats.last().map_or(0.0, |s| s.friction_drift_fraction);
    let bound = |sign: f64| {
        placed
            .iter()
            .filter(|(_, s, _)| s.friction_drift_fraction > 0.0)
            .map(move |(t, s, _)| (*t, 1.0 + sign * s.friction_drift_fraction))
    };
    let mut alert: Vec<(f64, f64)> = bound(1.0).collect();
    if !alert.is_empty() {
        alert.push((f64::NAN, f64::NAN));
        alert.extend(bound(-1.0));
    }
    let mut alerts = Vec::new();
    // (run, its count) of the previous LoopStats.
    let mut prev: Option<(u64, u64)> = None;
    for &(t, s, _) in &placed {
        let before = match prev {
            // What the recording's first counts happened before it.
            None => s.friction_drift_alerts,
            Some((run, n)) if run == s.run_id => n,
            // A new daemon run counts from 0.
            Some(_) => 0,
        };
        prev = Some((s.run_id, s.friction_drift_alerts));
        if s.friction_drift_alerts <= before {
            continue;
        }
        let on: Vec<(f64, f64)> = drift_motors(s.friction_drift)
            .into_iter()
            .filter_map(|m| {
                let i = m as usize - 1;
                ratio(*s.f_c_hat.get(i)?, *s.f_c_calibrated.get(i)?).map(|r| (t, r))
            })
            .collect();
        if on.is_empty() {
            alerts.push((t, 1.0 + s.friction_drift_fraction));
        }
        alerts.extend(on);
    }
    Ok(Tracking {
        lines,
        bands,
        alert,
        alerts,
        fraction,
    })
}

impl Tracking {
    /// Writes the plot to `path`, titled with `summary` (the run's line).
    pub(super) fn draw(&self, path: &Path, summary: &str) -> Result<(), String> {
        let alert_label = format!("alert 1 ± {:.2}", self.fraction);
        let mut series: Vec<Series> = self
            .lines
            .iter()
            .map(|(label, points)| Series {
                label,
                points: points.clone(),
            })
            .collect();
        if !self.alert.is_empty() {
            series.push(Series {
                label: &alert_label,
                points: self.alert.clone(),
            });
        }
        let bands: Vec<Band> = self
            .bands
            .iter()
            .enumerate()
            .map(|(series, points)| Band {
                series,
                points: points.clone(),
            })
            .collect();
        let markers = [Series {
            label: "drift alert",
            points: self.alerts.clone(),
        }];
        panels(
            path,
            &format!(
                "Coulomb friction identified online over its calibrated value, per motor \
                 (shaded: ±{BAND_SD:.0} standard errors)\n{summary}"
            ),
            "time [s]",
            &[Panel {
                y_label: "f_c_hat / f_c calibrated [-]",
                series: &series,
                y_range: None,
                bands: &bands,
                markers: &markers,
            }],
        )
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test code: a panic is the failure report

    use frictiond_contract::Telemetry;

    use super::*;

    /// 2 s at 1 kHz, two daemon runs of 1 s (run 7, then run 8 from cycle 0), 2 motors.
    fn run() -> Run {
        let telemetry = (0..2000u64)
            .map(|k| {
                let mut t = Telemetry::zeroed();
                t.n_joints = 2;
                (t.run_id, t.cycle) = if k < 1000 { (7, k) } else { (8, k - 1000) };
                t
            })
            .collect();
        let mut last = LoopStats::zeroed();
        last.period_ns = 1_000_000;
        Run {
            telemetry,
            stats: Some(Box::new(last)),
            ..Run::default()
        }
    }

    /// A LoopStats every 100 ms of both runs: motor 1's f_c rises from 1.0x to 1.9x its
    /// calibrated 2 Nm in the first run (its drift bit from 1.3x on, one alert), motor 2 is not
    /// calibrated; the second run starts again at 1.0x. Plus one of a run not recorded.
    fn stats() -> Vec<LoopStats> {
        let mut out = Vec::new();
        for (run_id, n) in [(7u64, 10u64), (8, 10)] {
            for k in 1..=n {
                let mut s = LoopStats::zeroed();
                s.period_ns = 1_000_000;
                s.run_id = run_id;
                s.cycles = 100 * k;
                s.friction_drift_fraction = 0.25;
                s.f_c_calibrated[0] = 2.0;
                s.f_c_sd[0] = 0.05;
                let r = if run_id == 7 {
                    1.0 + 0.1 * (k - 1) as f64
                } else {
                    1.0
                };
                s.f_c_hat[0] = 2.0 * r;
                if r >= 1.3 {
                    s.friction_drift = 1;
                    s.friction_drift_alerts = 1;
                }
                out.push(s);
            }
        }
        let mut other = out[0];
        other.run_id = 99;
        out.insert(5, other);
        out
    }

    #[test]
    fn each_motor_against_its_calibration_with_its_band_bounds_and_alerts() {
        let t = tracking(&run(), &stats()).unwrap();
        assert_eq!(t.lines.len(), 1, "motor 2 is not calibrated");
        let (label, line) = &t.lines[0];
        assert_eq!(label, "motor 1");
        // 20 placed (the unrecorded run's left out) and a break at the restart.
        assert_eq!(line.len(), 21);
        assert_eq!(line[0], (0.099, 1.0), "cycle 99 of run 7 at 1 kHz");
        assert!((line[9].1 - 1.9).abs() < 1e-12);
        assert!(line[10].1.is_nan(), "the restart breaks the line");
        assert!(
            (line[11].0 - 1.099).abs() < 1e-12,
            "run 8 follows on the axis"
        );
        assert_eq!(line[11].1, 1.0);
        let band = &t.bands[0];
        assert_eq!(band[0], (0.099, 0.95, 1.05), "2 x 0.05 Nm over 2 Nm");
        // The bounds of every placed LoopStats, upper then lower.
        assert_eq!(t.alert.len(), 20 + 1 + 20);
        assert_eq!((t.alert[0].1, t.alert[21].1), (1.25, 0.75));
        assert_eq!(t.fraction, 0.25);
        // One alert counted, at 1.3x (k = 4 of run 7), on motor 1.
        assert_eq!(t.alerts.len(), 1, "{:?}", t.alerts);
        assert!((t.alerts[0].0 - 0.399).abs() < 1e-12 && (t.alerts[0].1 - 1.3).abs() < 1e-12);
    }

    #[test]
    fn the_svg_has_the_lines_the_band_the_bounds_and_the_crosses() {
        let dir = std::env::temp_dir().join(format!("frictionmon-track-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("friction_tracking.svg");
        tracking(&run(), &stats())
            .unwrap()
            .draw(&path, "robot r")
            .unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        for text in [
            "Coulomb friction identified online over its calibrated value",
            "f_c_hat / f_c calibrated [-]",
            "time [s]",
            "motor 1",
            "alert 1 ± 0.25",
            "drift alert",
        ] {
            assert!(svg.contains(text), "no {text:?}");
        }
        // The band, one polygon per run, in motor 1's colour (tab10 blue), light.
        let bands = svg
            .lines()
            .filter(|l| l.starts_with("<polygon") && l.contains("fill=\"#1F77B4\""))
            .count();
        assert_eq!(bands, 2, "{svg}");
        // The cross of the alert and the legend's: two black strokes each.
        let strokes = svg
            .lines()
            .filter(|l| {
                l.starts_with("<line")
                    && l.contains("stroke=\"#000000\"")
                    && l.contains("stroke-width=\"2\"")
            })
            .count();
        assert_eq!(strokes, 2 * 2, "{svg}");
    }

    #[test]
    fn without_the_series_or_a_calibration_there_is_no_plot() {
        let mut r = run();
        assert!(tracking(&r, &[])
            .unwrap_err()
            .contains("only the last LoopStats"));
        r.stats = None;
        assert_eq!(
            tracking(&r, &[]).unwrap_err(),
            "friction_tracking.svg: no LoopStats recorded"
        );
        let uncalibrated = vec![LoopStats::zeroed(); 3];
        assert!(tracking(&r, &uncalibrated)
            .unwrap_err()
            .contains("no calibrated f_c"));
    }
}
