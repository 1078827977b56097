//! `frictiond model CONFIG`: the arm as frictiond sees it, to compare with the vendor's numbers.
//! Prints the chain; with `--eval`, answers JSON lines `{"q", "q_dot", "q_ddot"}` with
//! `{"tau", "g", "M", "c"}` (c = C(q, q') q'); with `--urdf`, writes the chain as URDF.

use std::fmt::Write as _;
use std::io::{BufRead, Write};

use frictiond_model::config::ValidConfig;
use frictiond_model::dynamics::{ArmModel, V7};
use serde::Deserialize;

/// One state to evaluate, `n` numbers each [rad, rad/s, rad/s^2].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct State {
    q: Vec<f64>,
    q_dot: Vec<f64>,
    q_ddot: Vec<f64>,
}

/// The chain, one line per joint.
pub fn describe(v: &ValidConfig) -> String {
    let arm = &v.model.arm;
    let chain = arm.nominal_chain();
    let mut s = String::new();
    let src = v
        .robot
        .urdf
        .as_ref()
        .map_or("DH table (robot.links)".into(), |u| u.display().to_string());
    let _ = writeln!(
        s,
        "robot {} from {src}: {} revolute joints",
        v.config.robot.name,
        arm.n()
    );
    let _ = writeln!(s, "joint  name                      axis (joint frame)         origin xyz [m]             moved mass [kg]");
    for (i, j) in chain.joints()[..arm.n()].iter().enumerate() {
        let name = v.robot.joint_names.get(i).map_or("", String::as_str);
        let _ = writeln!(
            s,
            "{:<6} {name:<25} [{:>6.3}, {:>6.3}, {:>6.3}]   [{:>7.4}, {:>7.4}, {:>7.4}]   {:.4}",
            i + 1,
            j.axis.x,
            j.axis.y,
            j.axis.z,
            j.origin_xyz.x,
            j.origin_xyz.y,
            j.origin_xyz.z,
            j.body.mass
        );
    }
    let (_, tip) = chain.tip();
    let p = arm.payload();
    let _ = writeln!(
        s,
        "total mass {:.4} kg moving; tip frame at [{:.4}, {:.4}, {:.4}] m in the last link; payload {:.3} kg; gravity {:?} m/s^2; alpha (eq. (27)) {:.1} Nm/rad",
        chain.total_mass(),
        tip.x,
        tip.y,
        tip.z,
        p.mass,
        v.config.robot.gravity,
        v.model.alpha
    );
    if !v.robot.merged.is_empty() {
        let _ = writeln!(
            s,
            "merged into the moving links: {}",
            v.robot.merged.join(", ")
        );
    }
    s
}

/// The answer to one input line, or what is wrong with it.
fn eval_line(arm: &ArmModel, line: &str) -> Result<String, String> {
    let st: State = serde_json::from_str(line).map_err(|e| e.to_string())?;
    let n = arm.n();
    let mut v = [V7::zeros(); 3];
    for ((key, values), out) in [("q", &st.q), ("q_dot", &st.q_dot), ("q_ddot", &st.q_ddot)]
        .iter()
        .zip(&mut v)
    {
        if values.len() != n {
            return Err(format!(
                "{key}: expected {n} numbers (one per joint), got {}",
                values.len()
            ));
        }
        if !values.iter().all(|x| x.is_finite()) {
            return Err(format!("{key}: every number must be finite"));
        }
        out.as_mut_slice()[..n].copy_from_slice(values);
    }
    let [q, qd, qdd] = v;
    let first = |x: &V7| x.as_slice()[..n].to_vec();
    let m = arm.mass_matrix(&q);
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| m[(i, j)]).collect())
        .collect();
    let out = serde_json::json!({
        "tau": first(&arm.rnea(&q, &qd, &qdd)),
        "g": first(&arm.gravity(&q)),
        "M": rows,
        "c": first(&(arm.coriolis_matrix(&q, &qd) * qd)),
    });
    Ok(out.to_string())
}

/// Answers every line of `input` on `out`; stops at the first bad line with its number.
pub fn eval(arm: &ArmModel, input: impl BufRead, mut out: impl Write) -> Result<(), String> {
    for (i, line) in input.lines().enumerate() {
        let line = line.map_err(|e| format!("line {}: {e}", i + 1))?;
        if line.trim().is_empty() {
            continue;
        }
        let answer = eval_line(arm, &line).map_err(|e| format!("line {}: {e}", i + 1))?;
        writeln!(out, "{answer}").map_err(|e| format!("output: {e}"))?;
    }
    Ok(())
}
