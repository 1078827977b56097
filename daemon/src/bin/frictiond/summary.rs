//! The human-readable summary of a validated configuration (`frictiond check-config`).

use std::fmt::Write;
use std::path::Path;

use frictiond_model::config::rules::condition_38_margin;
use frictiond_model::config::ValidConfig;
use frictiond_model::dynamics::V7;

/// The first `n` values (the robot's joints; the rest is padding).
fn list(v: impl IntoIterator<Item = f64>, n: usize, prec: usize) -> String {
    let items: Vec<String> = v
        .into_iter()
        .take(n)
        .map(|x| format!("{x:.prec$}"))
        .collect();
    format!("[{}]", items.join(", "))
}

/// Summary of everything a control engineer checks before a run.
pub fn summary(file: &Path, v: &ValidConfig) -> String {
    let c = &v.config;
    let m = &v.model;
    let rate = c.timing.rate_hz;
    let n = m.arm.n();
    let mut s = String::new();
    let k_p = V7::from_column_slice(&c.controller.k_p.0);
    let lambda = condition_38_margin(m, &k_p, v.beta).unwrap_or(f64::NAN);
    let pairs: Vec<String> = c
        .robot
        .coupled_pairs
        .iter()
        .map(|[a, b]| format!("({a},{b})"))
        .collect();
    let _ = writeln!(s, "configuration {} is valid", file.display());
    let _ = writeln!(
        s,
        "robot        {} ({} joints, coupled pairs {})",
        c.robot.name,
        c.robot.joints,
        if pairs.is_empty() {
            "none".into()
        } else {
            pairs.join(" ")
        }
    );
    let source = v
        .robot
        .urdf
        .as_ref()
        .map_or("DH table (robot.links)".into(), |u| {
            format!(
                "URDF {} from {} to {}",
                u.display(),
                c.robot.base_link.as_deref().unwrap_or(""),
                c.robot.tip_link.as_deref().unwrap_or("")
            )
        });
    let _ = writeln!(
        s,
        "model        {source}, {:.3} kg moving, joints {}",
        m.arm.nominal_chain().total_mass(),
        v.robot.joint_names.join(", ")
    );
    let _ = writeln!(
        s,
        "limits       tau_max {} Nm, speed_max {} rad/s{}",
        list(c.robot.tau_max.0, n, 1),
        list(c.robot.speed_max.0, n, 2),
        if v.robot.from_urdf.is_empty() {
            " (from the TOML)".to_string()
        } else {
            format!(
                " ({} from the URDF, the rest from the TOML)",
                v.robot.from_urdf.join(" and ")
            )
        }
    );
    let _ = writeln!(
        s,
        "services     frictiond/{}/{{sensor,command,telemetry,stats,setpoint,sim-truth}}",
        c.robot.name
    );
    let _ = writeln!(
        s,
        "timing       {} Hz ({:.1} us), mode {}, priority {}, cpu {}, require_rt {}",
        rate,
        1e6 / rate,
        c.timing.mode.name(),
        c.timing.priority,
        c.timing
            .cpu
            .map_or("not pinned".into(), |cpu| cpu.to_string()),
        c.timing.require_rt
    );
    let _ = writeln!(
        s,
        "controller   K_T = beta K with beta = {}, feedforward {}; condition (38): {:.1} > alpha = {:.1} Nm/rad (margin x{:.2})",
        v.beta,
        c.controller.feedforward.name(),
        lambda,
        m.alpha,
        lambda / m.alpha
    );
    let _ = writeln!(
        s,
        "stiffness    K diagonal {} Nm/rad",
        list(m.k.diagonal().iter().copied(), n, 0)
    );
    let _ = writeln!(
        s,
        "observer     L {} 1/s, L*T {}, velocity cutoff {} Hz, torque-derivative cutoff {} Hz",
        list(c.observer.l.0, n, 0),
        list(c.observer.l.0.iter().map(|l| l / rate), n, 3),
        c.observer.velocity_cutoff_hz,
        c.observer.torque_derivative_cutoff_hz
    );
    let e = &c.energy;
    let _ = writeln!(
        s,
        "energy       {}, window {} s, threshold {} J, reaction {}, hysteresis {}, rho rate -{}/+{} 1/s",
        if e.enabled { "on" } else { "off" },
        e.window_s,
        list(e.threshold_j.0, n, 4),
        e.reaction.name(),
        e.hysteresis,
        e.fall_rate,
        e.recovery_rate
    );
    let _ = writeln!(
        s,
        "compensation {}, trajectory {}",
        c.compensation.mode.name(),
        c.trajectory.kind.name()
    );
    let _ = writeln!(
        s,
        "safety       stale {} cycles, reject limit {}, auto recovery {}",
        c.safety.stale_cycles, c.safety.reject_limit, c.safety.auto_recovery
    );
    let p = &c.plant;
    let _ = writeln!(
        s,
        "plant        friction {}, drift {}, {} substeps ({} kHz), seed {}",
        p.friction.name(),
        list(p.drift_factor.0, n, 2),
        p.substeps,
        rate * f64::from(p.substeps) / 1000.0,
        p.seed
    );
    for w in &v.warnings {
        let _ = writeln!(s, "warning      {w}");
    }
    s
}
