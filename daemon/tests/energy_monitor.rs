//! The energy monitor of Sec. II.C in closed loop with the observer, on a 1-DOF motor plant
//! written here (J_m theta'' = u - tau_f, friction with true sticking, fine integration steps):
//! it never triggers for Coulomb + viscous friction, and in a Stribeck overcompensation (Fig. 5)
//! E_fric crosses the threshold, rho goes down no faster than the fall rate, then recovers at
//! the configured rate. The system-level counterpart, with hal-sim and the daemon, is E3 in
//! tests/tests/experiments.rs.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use frictiond::energy::{EnergyMonitor, EnergyParams};
use frictiond::observer::FrictionObserver;
use frictiond_model::config::FrictionModel;
use frictiond_model::config::Reaction;
use frictiond_model::dynamics::V7;
use hal_sim::friction::Friction;

const J: f64 = 0.3;
const L: f64 = 700.0;
const DT: f64 = 1.0 / 3000.0;
const SUBSTEPS: usize = 30;
const F_C: f64 = 4.0;
const F_V: f64 = 2.0;
/// A threshold between what Coulomb + viscous friction gives (~1e-6 J, numerical noise) and what
/// one stick-slip overcompensation of this small motor generates (~1e-3 J).
const THRESHOLD: f64 = 5e-4;
const RECOVERY_RATE: f64 = 2.0;
const FALL_RATE: f64 = 50.0;

/// Stribeck friction of the plant (hal-sim's law), Coulomb when `f_s == F_C`.
fn friction(f_s: f64, v_s: f64) -> Friction {
    Friction::uniform(FrictionModel::Stribeck, F_C, F_V, f_s / F_C, v_s)
}

/// A motor with Karnopp sticking: at rest it stays at rest while |u| <= breakaway.
struct Motor {
    theta: f64,
    v: f64,
    stuck: bool,
}

impl Motor {
    fn step(&mut self, u: f64, f: &Friction) {
        let h = DT / SUBSTEPS as f64;
        for _ in 0..SUBSTEPS {
            if self.stuck {
                if u.abs() <= f.breakaway(0, 0.0) {
                    continue;
                }
                self.stuck = false;
            }
            let dir = if self.v != 0.0 {
                self.v.signum()
            } else {
                u.signum()
            };
            let tau_f = dir * f.level(0, self.v, 0.0) + f.f_v[0] * self.v;
            let v_new = self.v + h * (u - tau_f) / J;
            if self.v != 0.0 && v_new.signum() != self.v.signum() {
                self.v = 0.0;
                self.stuck = true;
            } else {
                self.theta += h * 0.5 * (self.v + v_new);
                self.v = v_new;
            }
        }
    }
}

struct Run {
    e_max: f64,
    rho_min: f64,
    /// (time, E_fric, rho) per cycle.
    trace: Vec<(f64, f64, f64)>,
}

/// PD tracking of a slow sinusoid for `move_s`, then hold, with observer compensation scaled by
/// the monitor's rho.
fn run(friction: Friction, move_s: f64, total_s: f64) -> Run {
    run_with(friction, move_s, total_s, 400.0, 0.5, 0.05)
}

fn run_with(friction: Friction, move_s: f64, total_s: f64, kp: f64, kd: f64, amp: f64) -> Run {
    let p = EnergyParams {
        j_m: V7::repeat(J),
        f_v: V7::repeat(F_V),
        l: V7::repeat(L),
        window: (0.2 / DT) as usize,
        threshold: V7::repeat(THRESHOLD),
        reaction: Reaction::ScaleDown,
        hysteresis: 0.5,
        fall_rate: FALL_RATE,
        recovery_rate: RECOVERY_RATE,
        // The paper's monitor: the rest rules (energy.rs) are not asked for here.
        rest_threshold: V7::repeat(THRESHOLD),
        retrip_factor: 1.0,
    };
    let mut mon = EnergyMonitor::new(&p, DT);
    let mut obs = FrictionObserver::new(&V7::repeat(L), &V7::repeat(J), DT);
    let mut m = Motor {
        theta: 0.0,
        v: 0.0,
        stuck: true,
    };
    mon.reset(&V7::zeros(), &V7::zeros(), &V7::zeros());
    obs.reset(&V7::zeros(), &V7::zeros(), &V7::zeros());
    let (mut u, mut u_cm) = (0.0, 0.0);
    let mut theta_prev = 0.0;
    let mut out = Run {
        e_max: f64::MIN,
        rho_min: 1.0,
        trace: Vec::new(),
    };
    for k in 1..=(total_s / DT) as usize {
        m.step(u, &friction);
        let t = k as f64 * DT;
        // The velocity the daemon would compute: the encoder difference.
        let v = (m.theta - theta_prev) / DT;
        theta_prev = m.theta;
        let vv = V7::repeat(v);
        let th = V7::repeat(m.theta);
        let est = obs.update(&V7::repeat(u), &V7::zeros(), &vv, DT)[0];
        mon.update(&th, &vv, &V7::repeat(u_cm), &V7::zeros(), 0, DT);
        let (e, rho) = (mon.e_fric()[0], mon.rho()[0]);
        out.e_max = out.e_max.max(e);
        out.rho_min = out.rho_min.min(rho);
        out.trace.push((t, e, rho));
        let tm = t.min(move_s);
        let q_d = amp * (2.0 * core::f64::consts::PI * tm / 2.0).sin();
        let qd_dot = if t < move_s {
            amp * core::f64::consts::PI * (core::f64::consts::PI * tm).cos()
        } else {
            0.0
        };
        u_cm = kp * (q_d - m.theta) + kd * (qd_dot - v);
        u = u_cm + rho * est;
    }
    out
}

#[test]
fn coulomb_and_viscous_friction_never_trigger_the_monitor() {
    let r = run(friction(F_C, 0.02), 6.0, 6.0);
    println!("Coulomb + viscous: max E_fric {:.3e} J", r.e_max);
    assert!(r.e_max < THRESHOLD, "max E_fric {}", r.e_max);
    assert_eq!(r.rho_min, 1.0);
}

#[test]
fn stribeck_overcompensation_scales_down_then_recovers_at_the_configured_rate() {
    let r = run(friction(3.0 * F_C, 0.1), 4.0, 8.0);
    println!(
        "Stribeck: max E_fric {:.3e} J, min rho {:.3}",
        r.e_max, r.rho_min
    );
    assert!(r.e_max > THRESHOLD, "max E_fric {}", r.e_max);
    assert!(r.rho_min < 0.9, "rho went down: {}", r.rho_min);
    // Whenever E_fric is below hysteresis x threshold, rho climbs at exactly the recovery rate
    // (consecutive cycles); after the motion stops it recovers fully.
    let mut recovering = 0;
    for w in r.trace.windows(2) {
        let ((_, _, rho0), (_, e1, rho1)) = (w[0], w[1]);
        assert!(
            rho1 - rho0 >= -FALL_RATE * DT * (1.0 + 1e-9),
            "rho fell faster than the fall rate: {rho0} -> {rho1}"
        );
        if e1 < 0.5 * THRESHOLD && rho0 < 1.0 - RECOVERY_RATE * DT {
            let slope = (rho1 - rho0) / DT;
            assert!((slope - RECOVERY_RATE).abs() < 1e-6, "slope {slope}");
            recovering += 1;
        }
    }
    assert!(recovering > 10, "rho recovered over {recovering} cycles");
    assert!(
        (r.trace.last().unwrap().2 - 1.0).abs() < 1e-12,
        "fully recovered"
    );
}
