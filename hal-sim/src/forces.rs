//! External forces on the links: the scenario's `[[force]]` events, for the link-side observer
//! and collision handling of frictiond. Each acts on a point of one link; the plant feels the
//! joint torques J_P(q)^T F ([`frictiond_model::contact`]), evaluated at the start of every
//! control period and held over it, and `SimTruth` reports them (`tau_ext`, `f_ext`).
//!
//! | kind | keys | force |
//! |---|---|---|
//! | `push` | link, point, direction, force_n, stiffness, at, duration, rise_s | a hand that pushes: its tip starts at the point at `at`, moves along `direction` by force_n / stiffness over `rise_s`, holds, and withdraws over `rise_s` after `duration`; it pushes with stiffness x depth (never pulls), so force_n against a rigid arm and less once the arm gives way |
//! | `wall` | link, point, origin, direction, stiffness, at, duration | a plane through `origin` with outward normal `direction`: stiffness x penetration of the point, outward |
//! | `clamp` | link, point, force, at, duration, rise_s | a constant force (base coordinates), ramped in and out over `rise_s` |
//!
//! Links are 1-based (link k turns with joint k); `point` is in the link's frame [m], `origin`
//! in base coordinates [m], `direction` any nonzero vector (normalised). `duration` defaults to
//! the rest of the run, `rise_s` to 2 ms.
//!
//! ```
//! use frictiond_model::dynamics::{ArmModel, V7};
//! use hal_sim::forces::{parse_forces, Forces};
//! let text = "[[force]]\nkind = \"clamp\"\nlink = 4\npoint = [0.0, 0.0, 0.1]\nforce = [10.0, 0.0, 0.0]\nat = 0.0\n";
//! let mut forces = Forces::new(parse_forces(text, 7).unwrap());
//! let arm = ArmModel::lwr_default();
//! let q = V7::from_column_slice(&[0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0]);
//! let (tau, f) = forces.evaluate(1.0, &arm, &q);
//! assert_eq!(f, [10.0, 0.0, 0.0]);
//! assert!(tau[3] != 0.0 && tau[4] == 0.0, "joints past link 4 feel nothing");
//! ```

use frictiond_model::dynamics::{ArmModel, V7};
use nalgebra::Vector3;
use serde::Deserialize;

/// The shape of an external force in time and space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ForceKind {
    /// A compliant pusher: nominal force [N] along `direction`, its stiffness [N/m].
    Push {
        /// Force against a rigid arm [N].
        force_n: f64,
        /// Pusher stiffness [N/m].
        stiffness: f64,
    },
    /// A plane through `origin` (base) with outward normal `direction`, stiffness [N/m].
    Wall {
        /// A point of the plane, base coordinates [m].
        origin: Vector3<f64>,
        /// Wall stiffness [N/m].
        stiffness: f64,
    },
    /// A constant force, base coordinates [N].
    Clamp {
        /// The force [N].
        force: Vector3<f64>,
    },
}

/// One `[[force]]` event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExternalForce {
    /// Its shape.
    pub kind: ForceKind,
    /// The link it acts on, 1-based.
    pub link: usize,
    /// The point it acts on, link frame [m].
    pub point: Vector3<f64>,
    /// Unit direction: of the push, or the wall's outward normal (unused by `clamp`).
    pub direction: Vector3<f64>,
    /// Start [s of simulated time].
    pub at: f64,
    /// How long it acts [s].
    pub duration: f64,
    /// Ramp in and out [s].
    pub rise_s: f64,
}

/// Why a `[[force]]` table could not be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct ForceError {
    /// Where: `force[i]` with the key when known.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
struct Table {
    kind: String,
    link: usize,
    point: [f64; 3],
    #[serde(default)]
    direction: Option<[f64; 3]>,
    #[serde(default)]
    origin: Option<[f64; 3]>,
    #[serde(default)]
    force_n: Option<f64>,
    #[serde(default)]
    force: Option<[f64; 3]>,
    #[serde(default)]
    stiffness: Option<f64>,
    at: f64,
    #[serde(default)]
    duration: Option<f64>,
    #[serde(default)]
    rise_s: Option<f64>,
}

fn finite3(v: [f64; 3]) -> Option<Vector3<f64>> {
    v.iter().all(|x| x.is_finite()).then(|| Vector3::from(v))
}

impl Table {
    fn into_force(self, n_joints: usize) -> Result<ExternalForce, (String, String)> {
        fn bad<T>(k: &str, m: String) -> Result<T, (String, String)> {
            Err((k.to_string(), m))
        }
        if !(1..=n_joints).contains(&self.link) {
            return bad(
                "link",
                format!("must be 1 to {n_joints}, got {}", self.link),
            );
        }
        let Some(point) = finite3(self.point) else {
            return bad("point", "must be three finite numbers [m]".into());
        };
        if !(self.at.is_finite() && self.at >= 0.0) {
            return bad(
                "at",
                format!("must be a finite time >= 0 [s], got {}", self.at),
            );
        }
        let duration = self.duration.unwrap_or(f64::INFINITY);
        if duration.is_nan() || duration <= 0.0 {
            return bad("duration", format!("must be > 0 [s], got {duration}"));
        }
        let rise_s = self.rise_s.unwrap_or(0.002);
        if !(rise_s.is_finite() && rise_s >= 0.0) {
            return bad(
                "rise_s",
                format!("must be a finite time >= 0 [s], got {rise_s}"),
            );
        }
        let positive = |k: &str, v: Option<f64>| match v {
            Some(v) if v.is_finite() && v > 0.0 => Ok(v),
            Some(v) => bad(k, format!("must be a finite number > 0, got {v}")),
            None => bad(k, format!("is required for kind {:?}", self.kind)),
        };
        let direction = || match self.direction.and_then(finite3) {
            Some(d) if d.norm() > 0.0 => Ok(d.normalize()),
            _ => bad(
                "direction",
                format!("kind {:?} needs a finite nonzero direction", self.kind),
            ),
        };
        let (kind, direction) = match self.kind.as_str() {
            "push" => (
                ForceKind::Push {
                    force_n: positive("force_n", self.force_n)?,
                    stiffness: positive("stiffness", self.stiffness)?,
                },
                direction()?,
            ),
            "wall" => {
                let Some(origin) = self.origin.and_then(finite3) else {
                    return bad(
                        "origin",
                        "kind \"wall\" needs three finite numbers [m]".into(),
                    );
                };
                (
                    ForceKind::Wall {
                        origin,
                        stiffness: positive("stiffness", self.stiffness)?,
                    },
                    direction()?,
                )
            }
            "clamp" => {
                let Some(force) = self.force.and_then(finite3) else {
                    return bad(
                        "force",
                        "kind \"clamp\" needs three finite numbers [N]".into(),
                    );
                };
                (ForceKind::Clamp { force }, Vector3::zeros())
            }
            other => {
                return bad(
                    "kind",
                    format!("unknown kind {other:?}; one of \"push\", \"wall\", \"clamp\""),
                )
            }
        };
        Ok(ExternalForce {
            kind,
            link: self.link,
            point,
            direction,
            at: self.at,
            duration,
            rise_s,
        })
    }
}

/// The `[[force]]` tables of a scenario file (its `[[fault]]` tables are the injector's,
/// [`crate::faults::parse_scenario`]).
pub fn parse_forces(text: &str, n_joints: usize) -> Result<Vec<ExternalForce>, ForceError> {
    let mut table: toml::Table = toml::from_str(text).map_err(|e| ForceError {
        key: "(file)".into(),
        message: e.message().trim().to_string(),
    })?;
    let Some(items) = table.remove("force") else {
        return Ok(Vec::new());
    };
    let toml::Value::Array(items) = items else {
        return Err(ForceError {
            key: "force".into(),
            message: "must be an array of tables ([[force]])".into(),
        });
    };
    items
        .into_iter()
        .enumerate()
        .map(|(i, v)| {
            let key = format!("force[{i}]");
            let t = Table::deserialize(v).map_err(|e| ForceError {
                key: key.clone(),
                message: e.message().trim().to_string(),
            })?;
            t.into_force(n_joints).map_err(|(k, message)| ForceError {
                key: format!("{key}.{k}"),
                message,
            })
        })
        .collect()
}

/// The events with their state (where each push started).
#[derive(Debug, Clone)]
pub struct Forces {
    events: Vec<(ExternalForce, Option<Vector3<f64>>)>,
}

impl Forces {
    /// The events of a scenario (allocated once, here).
    pub fn new(events: Vec<ExternalForce>) -> Self {
        Self {
            events: events.into_iter().map(|e| (e, None)).collect(),
        }
    }

    /// No events.
    pub fn none() -> Self {
        Self { events: Vec::new() }
    }

    /// The joint torques [Nm] and the summed force [N] (base coordinates) at time `t` [s] on
    /// the arm at pose `q`.
    pub fn evaluate(&mut self, t: f64, arm: &ArmModel, q: &V7) -> (V7, [f64; 3]) {
        let mut tau = V7::zeros();
        let mut total = Vector3::zeros();
        for (e, start) in &mut self.events {
            if t < e.at || t >= e.at + e.duration + e.rise_s {
                continue;
            }
            // 0 -> 1 over rise_s from `at`, 1 -> 0 over rise_s from `at + duration`.
            let ramp = |x: f64| {
                if e.rise_s > 0.0 {
                    (x / e.rise_s).clamp(0.0, 1.0)
                } else if x >= 0.0 {
                    1.0
                } else {
                    0.0
                }
            };
            let s = ramp(t - e.at).min(1.0 - ramp(t - e.at - e.duration));
            let p = arm.link_point(q, e.link, &e.point);
            let f = match e.kind {
                ForceKind::Push { force_n, stiffness } => {
                    let p0 = *start.get_or_insert(p);
                    let depth = s * force_n / stiffness - (p - p0).dot(&e.direction);
                    e.direction * (stiffness * depth.max(0.0))
                }
                ForceKind::Wall { origin, stiffness } => {
                    let penetration = (origin - p).dot(&e.direction);
                    e.direction * (stiffness * penetration.max(0.0))
                }
                ForceKind::Clamp { force } => force * s,
            };
            tau += arm.external_torque(q, e.link, &e.point, &f);
            total += f;
        }
        (tau, total.into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm_and_pose() -> (ArmModel, V7) {
        (
            ArmModel::lwr_default(),
            V7::from_column_slice(&[0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0]),
        )
    }

    #[test]
    fn a_push_reaches_its_force_on_a_rigid_arm_and_gives_way_with_it() {
        let text = r#"
            [[force]]
            kind = "push"
            link = 4
            point = [0.0, 0.0, 0.1]
            direction = [0.0, 1.0, 0.0]
            force_n = 20.0
            stiffness = 2000.0
            at = 1.0
            duration = 0.5
            rise_s = 0.01
        "#;
        let (arm, q) = arm_and_pose();
        let mut f = Forces::new(parse_forces(text, 7).unwrap());
        assert_eq!(f.evaluate(0.99, &arm, &q).1, [0.0; 3]);
        assert!((f.evaluate(1.005, &arm, &q).1[1] - 10.0).abs() < 1e-9);
        assert!((f.evaluate(1.2, &arm, &q).1[1] - 20.0).abs() < 1e-9);
        // The arm gives way by 5 mm along the push (joint 1 turns it about the vertical axis,
        // the arm lies in the x-z plane): 10 N left.
        let dp = |q: &V7| arm.link_point(q, 4, &Vector3::new(0.0, 0.0, 0.1));
        let p0 = dp(&q);
        let mut moved = q;
        for _ in 0..20 {
            moved[0] -= ((dp(&moved) - p0).y - 0.005) / p0.x;
        }
        let away = f.evaluate(1.2, &arm, &moved).1;
        assert!((away[1] - 10.0).abs() < 0.1, "{away:?}");
        assert_eq!(f.evaluate(1.6, &arm, &q).1, [0.0; 3], "withdrawn");
    }

    #[test]
    fn a_wall_pushes_out_only_when_penetrated() {
        let (arm, q) = arm_and_pose();
        let p = arm.link_point(&q, 7, &Vector3::zeros());
        let text = format!(
            "[[force]]\nkind = \"wall\"\nlink = 7\npoint = [0.0, 0.0, 0.0]\norigin = [{}, 0.0, 0.0]\ndirection = [-1.0, 0.0, 0.0]\nstiffness = 5000.0\nat = 0.0\n",
            p.x - 0.002
        );
        let mut f = Forces::new(parse_forces(&text, 7).unwrap());
        let (tau, force) = f.evaluate(0.5, &arm, &q);
        assert!((force[0] + 10.0).abs() < 1e-9, "{force:?}");
        assert!(tau.norm() > 0.0);
    }

    #[test]
    fn bad_tables_are_named_with_key_and_rule() {
        let err = |t: &str| parse_forces(t, 7).unwrap_err().to_string();
        assert!(
            err("[[force]]\nkind = \"push\"\nlink = 8\npoint = [0,0,0]\nat = 0\n")
                .starts_with("force[0].link: must be 1 to 7")
        );
        assert!(
            err("[[force]]\nkind = \"push\"\nlink = 2\npoint = [0.0,0.0,0.0]\nat = 0.0\nstiffness = 1.0\ndirection = [1.0, 0.0, 0.0]\n")
                .contains("force[0].force_n: is required")
        );
        assert!(
            err("[[force]]\nkind = \"poke\"\nlink = 2\npoint = [0.0,0.0,0.0]\nat = 0.0\n")
                .contains("unknown kind")
        );
        assert!(err(
            "[[force]]\nkind = \"wall\"\nlink = 2\npoint = [0.0,0.0,0.0]\nat = 0.0\nbogus = 1\n"
        )
        .contains("force[0]"));
    }
}
