//! `frictionmon plot`: SVG plots of a recorded run, one file per plot ([`figures`] lists the
//! names), titled with the run's robot, rate, timing, compensation, span and file name, axes
//! labelled with units. Lines are decimated to the plot's pixel columns ([`decimate`]: the
//! smallest and largest point of each column, so a one-cycle spike survives 90 000 points).
//!
//! - [`load`]: an MCAP file of `frictionmon record` into a [`Run`] and its `LoopStats`
//!   ([`Recorded`]);
//! - [`render_with_stats`]: a [`Run`] and its `LoopStats` into the SVG files; [`render`], the
//!   same without the series of `LoopStats`, is the code path the experiment report takes (it
//!   builds its [`Run`]s from its own subscribers, `tests/src/experiment.rs`);
//! - [`lines`], [`panels`], [`histogram`]: the workspace's one plotting helper.
//!
//! ```
//! use frictiond_contract::{Telemetry, LoopStats};
//! use frictionmon::plot::{render_with_stats, Run};
//! let mut stats = LoopStats::zeroed();
//! stats.period_ns = 333_333;
//! stats.f_c_calibrated = [2.0; 7];
//! stats.f_c_hat = [2.0; 7];
//! // A LoopStats every 100 ms of the second of telemetry.
//! let series: Vec<LoopStats> = (1..=10u64)
//!     .map(|k| {
//!         let mut s = stats;
//!         s.cycles = 300 * k;
//!         s
//!     })
//!     .collect();
//! let telemetry = (0..3000u64)
//!     .map(|k| {
//!         let mut t = Telemetry::zeroed();
//!         t.n_joints = 7;
//!         t.cycle = k;
//!         t.seq = k + 1;
//!         t.q_err[0] = (k as f64 * 1e-2).sin() * 1e-5;
//!         t.rho = [1.0; 7];
//!         t
//!     })
//!     .collect();
//! let run = Run {
//!     source: "example".into(),
//!     robot: "sim".into(),
//!     telemetry,
//!     stats: series.last().map(|s| Box::new(*s)),
//!     ..Run::default()
//! };
//! let dir = std::env::temp_dir().join(format!("frictionmon-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let rendered = render_with_stats(&run, &series, &dir).unwrap();
//! // Tracking error, external torque, friction per joint, the friction tracking, energy per
//! // joint; wake_latency.svg needs counted wakes.
//! assert_eq!(rendered.files.len(), 2 + 7 + 1 + 7);
//! assert!(dir.join("friction_tracking.svg").exists());
//! let svg = std::fs::read_to_string(dir.join("tracking_error.svg")).unwrap();
//! assert!(svg.contains("robot sim, 3000 Hz") && svg.contains("q_d - q [mdeg]"));
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```

use std::path::{Path, PathBuf};

mod chart;
mod decimate;
pub mod figures;
mod friction_tracking;
mod load;
mod run;

pub use chart::{histogram, lines, panels, Band, Bar, Panel, Series, PANEL_HEIGHT, WIDTH};
pub use decimate::decimate;
pub use figures::{render, render_with_stats, Rendered};
pub use load::{from_mcap, load, Recorded};
pub use run::Run;

/// Why `frictionmon plot` failed (exit code 1, this one line on stderr).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlotError {
    /// The file could not be read as a recording.
    #[error("{path}: {reason}")]
    Read {
        /// The file.
        path: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The recording holds no telemetry (or none of a cycle that ran the controller).
    #[error("{path}: no Telemetry of a cycle that ran the controller recorded (nothing to plot)")]
    NoTelemetry {
        /// The file.
        path: String,
    },
    /// A plot or the output directory could not be written.
    #[error("{path}: {reason}")]
    Write {
        /// The file or directory.
        path: String,
        /// What failed.
        reason: String,
    },
}

/// The default output directory of `file`: beside it, named after it with `-plots`
/// (`runs/a.mcap` -> `runs/a-plots`).
pub fn default_out_dir(file: &Path) -> PathBuf {
    let stem = file
        .file_stem()
        .map_or_else(|| "recording".into(), |s| s.to_string_lossy().into_owned());
    file.with_file_name(format!("{stem}-plots"))
}

/// `frictionmon plot FILE [--out DIR]`: reads `file`, creates `out` (default
/// [`default_out_dir`]) and writes the plots into it.
pub fn plot_file(file: &Path, out: Option<&Path>) -> Result<Rendered, PlotError> {
    let Recorded { run, stats } = load(file)?;
    let dir = out.map_or_else(|| default_out_dir(file), Path::to_path_buf);
    std::fs::create_dir_all(&dir).map_err(|e| PlotError::Write {
        path: dir.display().to_string(),
        reason: format!("cannot create the output directory: {e}"),
    })?;
    let mut rendered = render_with_stats(&run, &stats, &dir)?;
    if run.truth.is_empty() {
        rendered
            .skipped
            .push("friction_jN.svg: no SimTruth recorded, so no true friction".into());
    }
    Ok(rendered)
}
