//! What hal-sim tells its user: the startup line (robot, rate, mode, friction model) and the
//! counter summary at exit.
//!
//! ```
//! use hal_sim::report::summary;
//! use hal_sim::sim::Counters;
//! let c = Counters { cycles: 3000, samples_published: 3000, ..Counters::default() };
//! let line = summary(&c, 3000.0, 0.1);
//! assert!(line.contains("simulated 1.000 s in 0.100 s (10.0x real time)"));
//! assert!(line.contains("samples published 3000"));
//! ```

use frictiond_contract::topic::SERVICE_ROOT;

use crate::cli::Setup;
use crate::sim::Counters;

fn range(v: &[f64]) -> String {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if lo == hi {
        format!("{lo}")
    } else {
        format!("{lo}..{hi}")
    }
}

/// The startup line.
pub fn banner(s: &Setup) -> String {
    let c = &s.config.config;
    let p = &c.plant;
    let rate = c.timing.rate_hz;
    let mode = if s.lockstep {
        format!("lockstep (command timeout {:?})", s.lockstep_timeout)
    } else {
        "real time".to_string()
    };
    format!(
        "robot {name} ({joints} joints, services {SERVICE_ROOT}/{name}/*), {rate} Hz control, \
         {sub} substeps ({step} kHz integration), {mode}, friction {model} (drift {drift}, \
         f_s/f_c {ratio}, v_s {v_s} rad/s, load {load} 1/Nm), encoder {enc:e} rad, torque noise \
         {noise} Nm (seed {seed}), delay {delay} samples, watchdog {wd} periods, {faults} fault \
         events, {duration}, {cpu}",
        name = c.robot.name,
        joints = c.robot.joints,
        sub = p.substeps,
        step = rate * f64::from(p.substeps) / 1000.0,
        model = p.friction.name(),
        drift = range(&p.drift_factor.0),
        ratio = p.stribeck_ratio,
        v_s = p.stribeck_velocity,
        load = p.load_coefficient,
        enc = p.encoder_resolution,
        noise = p.torque_noise,
        seed = p.seed,
        delay = p.delay_samples,
        wd = p.watchdog_periods,
        faults = s.faults.len(),
        duration = match s.cycles {
            Some(n) => format!("for {} s", n as f64 / rate),
            None => "until Ctrl-C".to_string(),
        },
        cpu = match s.cpu {
            Some(c) => format!("pinned to CPU {c}"),
            None => "not pinned".to_string(),
        },
    )
}

/// The exit summary of counters `c` at control rate `rate_hz` after `wall_s` seconds.
pub fn summary(c: &Counters, rate_hz: f64, wall_s: f64) -> String {
    let sim_s = c.cycles as f64 / rate_hz;
    format!(
        "summary: cycles {}, simulated {sim_s:.3} s in {wall_s:.3} s ({:.1}x real time), samples \
         published {}, commands applied {}, holds {}, late {}, missing {}, malformed {}, \
         watchdog trips {}, overruns {}, fault events {}, samples injected {}",
        c.cycles,
        sim_s / wall_s.max(1e-9),
        c.samples_published,
        c.commands_applied,
        c.holds,
        c.late,
        c.missing,
        c.malformed,
        c.watchdog_trips,
        c.overruns,
        c.fault_events,
        c.samples_injected,
    )
}
