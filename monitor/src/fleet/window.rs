//! Decimation without loss: the gateway forwards the newest `Telemetry` of each window and, with
//! it, the window's extremes (largest |error| and E_fric, smallest rho per joint), so a peak
//! between two forwarded samples is still seen, and how many cycles' telemetry the gateway did
//! not get to read (a gap in `cycle`: its subscriber buffer overflowed).
//!
//! ```
//! use frictiond_contract::Telemetry;
//! use frictionmon::fleet::window::Window;
//! let mut w = Window::default();
//! let mut t = Telemetry::zeroed();
//! t.n_joints = 2;
//! t.cycle = 10;
//! t.q_err[1] = -0.003;
//! t.rho = [1.0; 7];
//! w.push(&t);
//! t.cycle = 13; // cycles 11 and 12 were lost before the gateway read them
//! t.q_err[1] = 0.001;
//! t.rho[0] = 0.25;
//! w.push(&t);
//! let s = w.take().unwrap();
//! assert_eq!((s.samples, s.lost), (2, 2));
//! assert_eq!(s.q_err_max_abs, vec![0.0, 0.003]);
//! assert_eq!(s.rho_min, vec![0.25, 1.0]);
//! assert!(w.take().is_none(), "a window is taken once");
//! ```

use frictiond_contract::{Telemetry, MAX_JOINTS};
use serde::{Deserialize, Serialize};

/// One window's extremes, per joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowSummary {
    /// Telemetry samples folded.
    pub samples: u64,
    /// Stamp of the first and the last [ns, CLOCK_MONOTONIC of the robot's host].
    pub first_stamp_ns: u64,
    /// See `first_stamp_ns`.
    pub last_stamp_ns: u64,
    /// Largest |q_err| [rad].
    pub q_err_max_abs: Vec<f64>,
    /// Largest friction energy E_fric [J].
    pub e_fric_max: Vec<f64>,
    /// Smallest compensation factor rho.
    pub rho_min: Vec<f64>,
    /// Cycles whose telemetry the gateway lost before reading it (gaps in `cycle`).
    pub lost: u64,
}

/// The fold of one window (no allocation until [`Window::take`]).
#[derive(Debug, Clone, Default)]
pub struct Window {
    samples: u64,
    n: usize,
    first_stamp_ns: u64,
    last_stamp_ns: u64,
    q_err_max_abs: [f64; MAX_JOINTS],
    e_fric_max: [f64; MAX_JOINTS],
    rho_min: [f64; MAX_JOINTS],
    lost: u64,
    /// The last cycle folded, across windows (a restart of the daemon starts it again).
    last_cycle: Option<u64>,
}

impl Window {
    /// Folds one sample.
    pub fn push(&mut self, t: &Telemetry) {
        let n = (t.n_joints as usize).min(MAX_JOINTS);
        if let Some(last) = self.last_cycle.filter(|&l| t.cycle > l) {
            self.lost += t.cycle - last - 1;
        }
        self.last_cycle = Some(t.cycle);
        if self.samples == 0 {
            self.first_stamp_ns = t.stamp_ns;
            self.q_err_max_abs = [0.0; MAX_JOINTS];
            self.e_fric_max = [f64::NEG_INFINITY; MAX_JOINTS];
            self.rho_min = [f64::INFINITY; MAX_JOINTS];
        }
        self.samples += 1;
        self.n = self.n.max(n);
        self.last_stamp_ns = t.stamp_ns;
        for j in 0..n {
            self.q_err_max_abs[j] = self.q_err_max_abs[j].max(t.q_err[j].abs());
            self.e_fric_max[j] = self.e_fric_max[j].max(t.e_fric[j]);
            self.rho_min[j] = self.rho_min[j].min(t.rho[j]);
        }
    }

    /// The window's extremes, and a new window; `None` when nothing was folded.
    pub fn take(&mut self) -> Option<WindowSummary> {
        if self.samples == 0 {
            return None;
        }
        let n = self.n;
        let s = WindowSummary {
            samples: self.samples,
            first_stamp_ns: self.first_stamp_ns,
            last_stamp_ns: self.last_stamp_ns,
            q_err_max_abs: self.q_err_max_abs[..n].to_vec(),
            e_fric_max: self.e_fric_max[..n].to_vec(),
            rho_min: self.rho_min[..n].to_vec(),
            lost: self.lost,
        };
        *self = Self {
            last_cycle: self.last_cycle,
            ..Self::default()
        };
        Some(s)
    }
}
