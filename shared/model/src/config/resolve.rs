//! Before the rules run: the arm's chain from `robot.urdf` or `robot.links`, the joint count n
//! it gives, every per-joint value checked to have 1 or n numbers and padded to 7
//! ([`Joints::pad`]), and the limits a URDF gives where the TOML has none.

use std::path::{Path, PathBuf};

use super::rules::ConfigIssue;
use super::{Config, Gain, Joints, Pad};
use crate::chain::Chain;
use crate::urdf::UrdfJoint;

/// Where the arm came from and what the summary says about it.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSource {
    /// The URDF file, or `None` for a DH table.
    pub urdf: Option<PathBuf>,
    /// Joint names, base to tip (`joint1`... for a DH table).
    pub joint_names: Vec<String>,
    /// Position limits per joint [rad] where the URDF gives them.
    pub position_limits: Vec<Option<(f64, f64)>>,
    /// The keys filled in from the URDF (`robot.tau_max`, `robot.speed_max`).
    pub from_urdf: Vec<&'static str>,
    /// URDF links merged into a moving body (fixed ones, and those off the chain at zero).
    pub merged: Vec<String>,
}

/// Resolves a relative `robot.urdf` against the directory of the configuration file.
pub fn resolve_paths(c: &mut Config, file: &Path) {
    if let Some(u) = c.robot.urdf.as_mut() {
        if u.is_relative() {
            *u = file.parent().unwrap_or(Path::new(".")).join(&*u);
        }
    }
}

fn issue(key: &str, rule: String) -> ConfigIssue {
    ConfigIssue {
        key: key.into(),
        rule,
    }
}

/// Every per-joint value of the configuration, with its key and what its padding repeats:
/// the one list the count check and the padding share.
fn per_joint(c: &mut Config) -> Vec<(String, &mut Joints, Pad)> {
    let r = &mut c.robot;
    let mut v: Vec<(String, &mut Joints, Pad)> = vec![
        ("robot.j_m".into(), &mut r.j_m, Pad::Last),
        ("robot.k_m".into(), &mut r.k_m, Pad::Last),
        ("robot.d_m".into(), &mut r.d_m, Pad::Last),
        ("robot.f_c".into(), &mut r.f_c, Pad::Last),
        ("robot.f_v".into(), &mut r.f_v, Pad::Last),
        ("robot.tau_max".into(), &mut r.tau_max, Pad::Last),
        ("robot.speed_max".into(), &mut r.speed_max, Pad::Last),
        ("controller.k_p".into(), &mut c.controller.k_p, Pad::Last),
        ("controller.k_d".into(), &mut c.controller.k_d, Pad::Last),
        ("controller.k_s".into(), &mut c.controller.k_s, Pad::Last),
        ("observer.l".into(), &mut c.observer.l, Pad::Last),
        (
            "energy.threshold_j".into(),
            &mut c.energy.threshold_j,
            Pad::Last,
        ),
        (
            "energy.rest_threshold_j".into(),
            &mut c.energy.rest_threshold_j,
            Pad::Last,
        ),
        ("collision.k_o".into(), &mut c.collision.k_o, Pad::Last),
        (
            "collision.contact_nm".into(),
            &mut c.collision.contact_nm,
            Pad::Last,
        ),
        (
            "collision.collision_nm".into(),
            &mut c.collision.collision_nm,
            Pad::Last,
        ),
        ("collision.k_r".into(), &mut c.collision.k_r, Pad::Last),
        (
            "trajectory.periodic.amplitude".into(),
            &mut c.trajectory.periodic.amplitude,
            Pad::Zero,
        ),
        (
            "trajectory.periodic.period_s".into(),
            &mut c.trajectory.periodic.period_s,
            Pad::Last,
        ),
        (
            "trajectory.periodic.phase".into(),
            &mut c.trajectory.periodic.phase,
            Pad::Zero,
        ),
        (
            "safety.max_abs_theta_m".into(),
            &mut c.safety.max_abs_theta_m,
            Pad::Last,
        ),
        (
            "safety.max_abs_tau".into(),
            &mut c.safety.max_abs_tau,
            Pad::Last,
        ),
        (
            "plant.drift_factor".into(),
            &mut c.plant.drift_factor,
            Pad::Last,
        ),
        (
            "plant.lugre_sigma0".into(),
            &mut c.plant.lugre_sigma0,
            Pad::Last,
        ),
        (
            "plant.lugre_sigma1".into(),
            &mut c.plant.lugre_sigma1,
            Pad::Last,
        ),
        (
            "plant.torque_offset".into(),
            &mut c.plant.torque_offset,
            Pad::Zero,
        ),
        ("plant.initial_q".into(), &mut c.plant.initial_q, Pad::Zero),
    ];
    if let Some(Gain::Diagonal(d)) = c.controller.k_t.as_mut() {
        v.push(("controller.k_t".into(), d, Pad::Last));
    }
    for (i, w) in c.trajectory.point_to_point.waypoints.iter_mut().enumerate() {
        v.push((
            format!("trajectory.point_to_point.waypoints[{i}]"),
            w,
            Pad::Zero,
        ));
    }
    v
}

/// The arm's chain and where it came from, and the rules broken on the way; `c` then has
/// `robot.joints` = n, every per-joint value padded, and the limits the URDF gives filled in.
/// Without a chain, n is taken as 7 so that the other rules can still be checked.
pub fn resolve(c: &mut Config) -> (Option<(Chain, RobotSource)>, Vec<ConfigIssue>) {
    let (chain, mut source, urdf_joints) = match arm(c) {
        Ok(a) => a,
        Err(issues) => {
            c.robot.joints = frictiond_contract::MAX_JOINTS as u32;
            return (None, issues);
        }
    };
    let n = chain.n();
    let mut issues = Vec::new();
    if c.robot.joints != 0 && c.robot.joints as usize != n {
        let from = source
            .urdf
            .as_ref()
            .map_or("robot.links".to_string(), |u| u.display().to_string());
        issues.push(issue(
            "robot.joints",
            format!(
                "must equal the {n} revolute joints of {from} (or be left out), got {}",
                c.robot.joints
            ),
        ));
    }
    c.robot.joints = n as u32;
    // URDF limits where the TOML has none.
    for (key, field, pick) in [
        (
            "robot.tau_max",
            &mut c.robot.tau_max,
            (|j: &UrdfJoint| j.effort) as fn(&UrdfJoint) -> Option<f64>,
        ),
        (
            "robot.speed_max",
            &mut c.robot.speed_max,
            |j: &UrdfJoint| j.velocity,
        ),
    ] {
        if !field.is_unset() {
            continue;
        }
        let what = if key == "robot.tau_max" {
            "effort"
        } else {
            "velocity"
        };
        let values: Option<Vec<f64>> = urdf_joints
            .as_ref()
            .and_then(|js| js.iter().map(pick).collect());
        match values {
            Some(v) => {
                let mut out = [0.0; frictiond_contract::MAX_JOINTS];
                out[..n].copy_from_slice(&v);
                *field = Joints(out, n as u8);
                source.from_urdf.push(key);
            }
            None if urdf_joints.is_some() => issues.push(issue(
                key,
                format!("missing, and the URDF gives no <limit {what}> > 0 for every joint of the chain"),
            )),
            None => issues.push(issue(key, "missing".into())),
        }
    }
    if n < frictiond_contract::MAX_JOINTS && matches!(c.controller.k_t, Some(Gain::Full(_))) {
        issues.push(issue(
            "controller.k_t",
            format!(
                "a full 7x7 matrix needs a 7-joint robot; this one has {n}: give controller.beta"
            ),
        ));
    }
    for (key, j, pad) in per_joint(c) {
        match j.given() {
            Some(m) if m != n => issues.push(issue(
                &key,
                format!("expected {n} numbers (one per joint: the robot has {n}) or one number, got {m}"),
            )),
            _ => j.pad(n, pad),
        }
    }
    for (i, [a, b]) in c.robot.coupled_pairs.iter().enumerate() {
        if *a > n || *b > n {
            issues.push(issue(
                &format!("robot.coupled_pairs[{i}]"),
                format!("joints must be in 1..={n} (the robot has {n}), got [{a}, {b}]"),
            ));
        }
    }
    (Some((chain, source)), issues)
}

type Arm = (Chain, RobotSource, Option<Vec<UrdfJoint>>);

fn arm(c: &Config) -> Result<Arm, Vec<ConfigIssue>> {
    let r = &c.robot;
    match (&r.urdf, &r.links) {
        (Some(_), Some(_)) => Err(vec![issue(
            "robot.links",
            "give either robot.urdf or robot.links (a DH table), not both".into(),
        )]),
        (Some(path), None) => {
            let mut missing = Vec::new();
            for (key, v) in [
                ("robot.base_link", &r.base_link),
                ("robot.tip_link", &r.tip_link),
            ] {
                if v.is_none() {
                    missing.push(issue(
                        key,
                        "missing: robot.urdf needs the chain's base and tip link".into(),
                    ));
                }
            }
            let (Some(base), Some(tip)) = (&r.base_link, &r.tip_link) else {
                return Err(missing);
            };
            let u = crate::urdf::load(path, base, tip)
                .map_err(|e| vec![issue("robot.urdf", format!("{}: {e}", path.display()))])?;
            let source = RobotSource {
                urdf: Some(path.clone()),
                joint_names: u.joints.iter().map(|j| j.name.clone()).collect(),
                position_limits: u.joints.iter().map(|j| j.position).collect(),
                from_urdf: Vec::new(),
                merged: u.merged,
            };
            Ok((u.chain, source, Some(u.joints)))
        }
        (None, links) => {
            for key in ["robot.base_link", "robot.tip_link"] {
                let given = if key == "robot.base_link" {
                    &r.base_link
                } else {
                    &r.tip_link
                };
                if given.is_some() {
                    return Err(vec![issue(key, "only with robot.urdf".into())]);
                }
            }
            let default = crate::dh::lwr_default_links();
            let links = links.as_deref().unwrap_or(&default);
            let chain = check_links(links)?;
            let source = RobotSource {
                urdf: None,
                joint_names: (1..=chain.n()).map(|i| format!("joint{i}")).collect(),
                position_limits: vec![None; chain.n()],
                from_urdf: Vec::new(),
                merged: Vec::new(),
            };
            Ok((chain, source, None))
        }
    }
}

fn check_links(links: &[crate::dh::Link]) -> Result<Chain, Vec<ConfigIssue>> {
    let mut issues = Vec::new();
    for (i, l) in links.iter().enumerate() {
        let key = format!("robot.links[{}]", i + 1);
        let geometry = [l.a, l.alpha, l.d, l.theta_offset];
        if !geometry.iter().chain(&l.com).all(|v| v.is_finite()) {
            issues.push(issue(
                &key,
                "a, alpha, d, theta_offset and com must be finite".into(),
            ));
        }
        let body = crate::inertial::Inertial::from_elements(l.mass, l.com, l.inertia);
        match body.physical() {
            Err(crate::inertial::InertialError::NegativeMass(m)) => issues.push(issue(
                &format!("{key}.mass"),
                format!("must be a finite number >= 0 [kg], got {m}"),
            )),
            Err(e) => issues.push(issue(
                &format!("{key}.inertia"),
                format!("[Ixx, Iyy, Izz, Ixy, Ixz, Iyz] = {:?}: {e}", l.inertia),
            )),
            Ok(()) => {}
        }
    }
    if !issues.is_empty() {
        return Err(issues);
    }
    crate::dh::to_chain(links).map_err(|e| {
        vec![issue(
            "robot.links",
            format!("{e} (one entry per link, 1 to {})", crate::vector::N),
        )]
    })
}
