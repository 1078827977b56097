//! What `frictiond calibrate` hands back: per motor the fits of eq. (4) (and the Stribeck test),
//! the E_fric floor and its threshold; as a summary (stderr), a TOML fragment (stdout),
//! `report.json` and one `motor-N.svg` per motor.

use std::fmt::Display;

use frictiond::calibration::{
    energy_threshold, fit_coulomb_viscous, stribeck, CoulombViscous, FitError, PlateauMean,
    StribeckTest,
};
use serde_json::json;

use super::svg::{render, Chart, Layer};
use super::{Collected, Setup, SweepResult};

/// `a, b, c`.
pub fn list<T: Display>(items: impl IntoIterator<Item = T>) -> String {
    items
        .into_iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// One sweep's progress line.
pub fn progress_line(r: &SweepResult, total: usize) -> String {
    let motors = list(r.motors.iter().map(|mp| match &mp.mean {
        Some(p) => format!(
            "motor {} {:+.4} rad/s {:+.4} Nm ({} samples{})",
            mp.motor + 1,
            p.v,
            p.tau,
            p.samples,
            if p.steady() {
                ""
            } else {
                ", unsteady: left out"
            }
        ),
        None => format!("motor {}: no samples", mp.motor + 1),
    }));
    let disturbed = match r.disturbances {
        0 => String::new(),
        k => format!("; {k} disturbance(s) left out"),
    };
    format!(
        "sweep {}/{} joint {} {:+.3} rad/s: {motors}{disturbed}",
        r.number + 1,
        total,
        r.joint + 1,
        r.speed
    )
}

/// One plateau of one motor, with the sweep it came from.
struct Plateau {
    sweep: usize,
    joint: usize,
    speed: f64,
    mean: PlateauMean,
    chunks: Vec<(f64, f64)>,
}

/// Everything found for one motor.
struct Motor {
    /// 0-based.
    motor: usize,
    plateaus: Vec<Plateau>,
    fit: Result<CoulombViscous, FitError>,
    stribeck: StribeckTest,
    e_fric_max: f64,
    /// Where in the plan it came.
    e_fric_during: String,
    /// The largest E_fric with the disturbances [J].
    e_fric_max_all: f64,
    rho_min: f64,
    threshold: Option<f64>,
}

impl Motor {
    /// The values for the configuration: the Stribeck fit's where the data support it (its f_c
    /// is the Coulomb level the curve tends to), else those of the straight line.
    fn chosen(&self) -> Option<(f64, f64)> {
        match (&self.fit, &self.stribeck) {
            (Ok(_), StribeckTest::Supported { fit, .. }) => Some((fit.f_c.value, fit.f_v.value)),
            (Ok(f), _) => Some((f.f_c.value, f.f_v.value)),
            _ => None,
        }
    }

    fn stribeck_text(&self) -> String {
        match &self.stribeck {
            StribeckTest::Untestable => "Stribeck not testable (too few speeds)".into(),
            StribeckTest::NotSupported { excess, se } => format!(
                "Stribeck not supported by the data (lowest speeds {excess:+.4} +- {se:.4} Nm off the line)"
            ),
            StribeckTest::Supported { excess, se, fit } => format!(
                "Stribeck: f_s {:.4} Nm, v_s {:.4} rad/s (lowest speeds {excess:+.4} +- {se:.4} Nm above the line)",
                fit.f_s.value, fit.v_s
            ),
        }
    }
}

fn motors(setup: &Setup, collected: &Collected) -> Vec<Motor> {
    let mut moved: Vec<usize> = setup
        .joints
        .iter()
        .flat_map(|&j| setup.motors_of[j].iter().map(|&(m, _)| m))
        .collect();
    moved.sort_unstable();
    moved.dedup();
    moved
        .into_iter()
        .map(|m| {
            let plateaus: Vec<Plateau> = collected
                .sweeps
                .iter()
                .flat_map(|r| {
                    r.motors
                        .iter()
                        .filter(move |mp| mp.motor == m)
                        .filter_map(move |mp| {
                            mp.mean.map(|mean| Plateau {
                                sweep: r.number,
                                joint: r.joint,
                                speed: r.speed,
                                mean,
                                chunks: mp.chunks.clone(),
                            })
                        })
                })
                .collect();
            let obs: Vec<_> = plateaus
                .iter()
                .filter(|p| p.mean.steady())
                .map(|p| p.mean.observation())
                .collect();
            let e_fric_max = collected.e_fric_max[m];
            // Every sample near a disturbance (a badly loaded machine): the floor with them.
            let (e_fric_max, at) = if e_fric_max > 0.0 {
                (e_fric_max, during(setup, collected.e_fric_at[m]))
            } else {
                (collected.e_fric_max_all[m], "disturbed motion only".into())
            };
            Motor {
                motor: m,
                fit: fit_coulomb_viscous(&obs),
                stribeck: stribeck(&obs),
                plateaus,
                e_fric_max,
                e_fric_during: at,
                e_fric_max_all: collected.e_fric_max_all[m],
                rho_min: collected.rho_min[m],
                threshold: energy_threshold(e_fric_max),
            }
        })
        .collect()
}

/// What the plan did at plan time `t`: `sweep 3 (joint 1, +0.158 rad/s) at 0.42 s` etc.
fn during(setup: &Setup, t: f64) -> String {
    use frictiond::calibration::Motion;
    let plan = &setup.plan;
    let Some(i) = plan.segment_at(t) else {
        return format!("the end, at {t:.2} s");
    };
    let seg = &plan.segments[i];
    let into = t - seg.start_s;
    match seg.motion {
        Motion::Sweep { speed, ramp_s } => {
            let number = plan.sweeps().position(|k| k == i).unwrap_or(0) + 1;
            let phase = if into < ramp_s {
                "ramp up"
            } else if into < seg.duration_s - ramp_s {
                "plateau"
            } else {
                "ramp down"
            };
            format!(
                "sweep {number} (joint {}, {speed:+.3} rad/s), {phase}, {into:.2} s in",
                seg.joint + 1
            )
        }
        Motion::Dwell => format!("the dwell after a sweep of joint {}", seg.joint + 1),
        Motion::Move => format!("a positioning move of joint {}", seg.joint + 1),
    }
}

/// `x` with `digits` significant digits, always with a decimal point (a TOML float).
fn sig(x: f64, digits: i32) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x:?}");
    }
    let d = (digits - 1 - x.abs().log10().floor() as i32).max(1) as usize;
    format!("{x:.d$}")
}

/// Prints the summary and the TOML fragment, writes the report directory.
pub fn write(
    setup: &Setup,
    collected: &Collected,
    interrupted: bool,
    failure: Option<&str>,
) -> Result<(), String> {
    let motors = motors(setup, collected);
    let cfg = &setup.valid.config;
    let n = setup.n;
    let mut f_c: Vec<f64> = cfg.robot.f_c.0[..n].to_vec();
    let mut f_v: Vec<f64> = cfg.robot.f_v.0[..n].to_vec();
    let mut threshold: Vec<f64> = cfg.energy.threshold_j.0[..n].to_vec();
    let mut kept = Vec::new();
    for m in &motors {
        let name = format!("motor {}", m.motor + 1);
        match &m.fit {
            Ok(fit) => {
                eprintln!(
                "frictiond calibrate: {name}: f_c {:.4} +- {:.4} Nm, f_v {:.4} +- {:.4} Nm s/rad \
                 (95 %, {} plateaus, residual sd {:.2e} Nm); {}; largest E_fric {:.2e} J in {}{}",
                fit.f_c.value,
                fit.f_c.half_width,
                fit.f_v.value,
                fit.f_v.half_width,
                fit.n,
                fit.residual_sd,
                m.stribeck_text(),
                m.e_fric_max,
                m.e_fric_during,
                if m.e_fric_max_all > m.e_fric_max {
                    format!(" ({:.2e} J within a window after a disturbance)", m.e_fric_max_all)
                } else {
                    String::new()
                }
            )
            }
            Err(e) => eprintln!("frictiond calibrate: {name}: not identified: {e}"),
        }
        if m.rho_min < 1.0 {
            eprintln!(
                "frictiond calibrate: {name}: the energy monitor tripped during the sweeps (rho down \
                 to {:.2}) at energy.threshold_j {:.2e} J, which capped E_fric: the benign floor may \
                 be higher; measure it again with frictiond's threshold raised",
                m.rho_min, cfg.energy.threshold_j.0[m.motor]
            );
        }
        match m.chosen() {
            Some((c, v)) => (f_c[m.motor], f_v[m.motor]) = (c, v),
            None => kept.push(m.motor + 1),
        }
        if let Some(t) = m.threshold {
            threshold[m.motor] = t;
        }
    }
    let untouched: Vec<usize> = (0..n)
        .filter(|i| !motors.iter().any(|m| m.motor == *i))
        .map(|i| i + 1)
        .collect();
    kept.extend(&untouched);
    kept.sort_unstable();

    let mut toml = format!(
        "# frictiond calibrate, robot \"{}\": joints {}, {} of {} sweeps{}\n\
         # f_c, f_v per motor: least squares of eq. (4) over the plateau means of tau_f_hat;\n\
         # 95 % intervals and the data in {}\n",
        setup.robot,
        list(setup.joints.iter().map(|j| j + 1)),
        collected.sweeps.len(),
        collected.planned,
        if interrupted { " (interrupted)" } else { "" },
        setup.report_dir.join("report.json").display()
    );
    if !kept.is_empty() {
        toml += &format!(
            "# motors {}: not identified, the configuration's values\n",
            list(&kept)
        );
    }
    for m in &motors {
        if let StribeckTest::Supported { fit, .. } = &m.stribeck {
            toml += &format!(
                "# motor {}: Stribeck f_s = {}, v_s = {} (f_c, f_v from that fit)\n",
                m.motor + 1,
                sig(fit.f_s.value, 4),
                sig(fit.v_s, 3)
            );
        }
    }
    let tripped: Vec<usize> = motors
        .iter()
        .filter(|m| m.rho_min < 1.0)
        .map(|m| m.motor + 1)
        .collect();
    if !tripped.is_empty() {
        toml += &format!(
            "# motors {}: the energy monitor tripped, so E_fric was capped at the configured\n\
             # threshold and their threshold_j may be low: measure again with it raised\n",
            list(&tripped)
        );
    }
    toml += &format!(
        "[robot]\nf_c = [{}]\nf_v = [{}]\n\n[energy]\n\
         # 2 x the largest benign E_fric per motor (eq. (19)) seen during the sweeps (not within\n\
         # energy.window_s after a lapse of the setpoint stream), rounded up to 2 significant\n\
         # digits; largest seen [J]: [{}]\nthreshold_j = [{}]\n",
        list(f_c.iter().map(|&x| sig(x, 4))),
        list(f_v.iter().map(|&x| sig(x, 4))),
        list((0..n).map(|i| match motors.iter().find(|m| m.motor == i) {
            Some(m) => format!("{:.2e}", m.e_fric_max),
            None => "-".into(),
        })),
        list(threshold.iter().map(|x| format!("{x:e}")))
    );
    print!("{toml}");

    std::fs::create_dir_all(&setup.report_dir)
        .map_err(|e| format!("cannot create {}: {e}", setup.report_dir.display()))?;
    let json = json!({
        "robot": setup.robot,
        "config": setup.config_path.display().to_string(),
        "n_joints": n,
        "joints": setup.joints.iter().map(|j| j + 1).collect::<Vec<_>>(),
        "speeds_rad_s": setup.speeds,
        "range_rad": setup.range,
        "settle_s": setup.plan.settle_s,
        "interrupted": interrupted,
        "failure": failure,
        "sweeps_planned": collected.planned,
        "sweeps_done": collected.sweeps.len(),
        "motors": motors.iter().map(motor_json).collect::<Vec<_>>(),
        "toml": { "f_c": f_c, "f_v": f_v, "threshold_j": threshold },
        "toml_text": toml,
    });
    let path = setup.report_dir.join("report.json");
    let text = serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?;
    std::fs::write(&path, text + "\n")
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    for m in motors.iter().filter(|m| !m.plateaus.is_empty()) {
        let path = setup.report_dir.join(format!("motor-{}.svg", m.motor + 1));
        std::fs::write(&path, plot(m))
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    eprintln!(
        "frictiond calibrate: report in {}",
        setup.report_dir.display()
    );
    Ok(())
}

fn motor_json(m: &Motor) -> serde_json::Value {
    let (fit, error) = match &m.fit {
        Ok(f) => (serde_json::to_value(f).ok(), None),
        Err(e) => (None, Some(e.to_string())),
    };
    json!({
        "motor": m.motor + 1,
        "coulomb_viscous": fit,
        "fit_error": error,
        "stribeck": serde_json::to_value(m.stribeck).ok(),
        "stribeck_summary": m.stribeck_text(),
        "e_fric_max_j": m.e_fric_max,
        "e_fric_max_during": m.e_fric_during,
        "e_fric_max_with_disturbances_j": m.e_fric_max_all,
        "rho_min": m.rho_min,
        "threshold_j": m.threshold,
        "plateaus": m.plateaus.iter().map(|p| json!({
            "sweep": p.sweep + 1,
            "joint": p.joint + 1,
            "link_speed_rad_s": p.speed,
            "v_rad_s": p.mean.v,
            "tau_f_hat_nm": p.mean.tau,
            "samples": p.mean.samples,
            "tau_sd_nm": p.mean.tau_sd,
            "v_range_rad_s": [p.mean.v_range.0, p.mean.v_range.1],
            "used": p.mean.steady(),
        })).collect::<Vec<_>>(),
    })
}

/// The motor's friction curve: chunk means, plateau means, the fitted line and the Stribeck
/// curve where supported.
fn plot(m: &Motor) -> String {
    let chunks: Vec<(f64, f64)> = m
        .plateaus
        .iter()
        .flat_map(|p| p.chunks.iter().copied())
        .collect();
    let means: Vec<(f64, f64)> = m.plateaus.iter().map(|p| (p.mean.v, p.mean.tau)).collect();
    let v_max = means
        .iter()
        .chain(&chunks)
        .map(|p| p.0.abs())
        .fold(0.0, f64::max);
    let sample = |f: &dyn Fn(f64) -> f64, sign: f64| -> Vec<(f64, f64)> {
        (1..=200)
            .map(|k| {
                let v = sign * v_max * k as f64 / 200.0;
                (v, f(v))
            })
            .collect()
    };
    let mut layers = vec![
        Layer::Points {
            label: "tau_f_hat, 20 ms means".into(),
            points: &chunks,
            radius: 1.5,
            colour: "#7f7f7f",
            opacity: 0.35,
        },
        Layer::Points {
            label: "plateau means".into(),
            points: &means,
            radius: 3.5,
            colour: "#1f77b4",
            opacity: 1.0,
        },
    ];
    let mut title = format!("motor {}", m.motor + 1);
    if let Ok(fit) = &m.fit {
        title += &format!(
            ": f_c = {:.4} \u{b1} {:.4} Nm, f_v = {:.4} \u{b1} {:.4} Nm s/rad (95 %)",
            fit.f_c.value, fit.f_c.half_width, fit.f_v.value, fit.f_v.half_width
        );
        let f = |v: f64| fit.eval(v);
        layers.push(Layer::Line {
            label: "f_c sgn(v) + f_v v, eq. (4)".into(),
            pieces: vec![sample(&f, -1.0), sample(&f, 1.0)],
            colour: "#d62728",
            dashed: false,
        });
    }
    if let StribeckTest::Supported { fit, .. } = &m.stribeck {
        let f = |v: f64| fit.eval(v);
        layers.push(Layer::Line {
            label: format!(
                "Stribeck: f_s = {:.3} Nm, v_s = {:.3} rad/s",
                fit.f_s.value, fit.v_s
            ),
            pieces: vec![sample(&f, -1.0), sample(&f, 1.0)],
            colour: "#2ca02c",
            dashed: true,
        });
    }
    render(&Chart {
        title,
        x_label: "motor velocity theta_m' [rad/s]",
        y_label: "friction estimate tau_f_hat [Nm]",
        layers,
    })
}
