//! The command line and how it turns into a validated setup.
//!
//! `hal-sim --config FILE [--robot NAME] [--lockstep] [--seed N] [--scenario FILE]
//! [--duration SECONDS]`, plus overrides of the `[plant]` section (`--friction`, `--drift`,
//! `--substeps`, `--watchdog-periods`), `--lockstep-timeout`, `--cpu` and `--inject` events. Overrides are
//! applied to the file's configuration, which is then validated again, so a bad override is
//! reported with its configuration key like a bad file.
//!
//! ```
//! use clap::Parser;
//! use hal_sim::cli::{setup, Args};
//! let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/dlr-medical.toml");
//! let args = Args::try_parse_from(["hal-sim", "--config", config, "--lockstep", "--friction", "lugre",
//!     "--inject", "freeze@1+0.5"]).unwrap();
//! let s = setup(&args).unwrap();
//! assert_eq!(s.config.config.plant.friction.name(), "lugre");
//! assert_eq!(s.faults.len(), 1);
//! let bad = Args::try_parse_from(["hal-sim", "--config", config, "--drift", "-1"]).unwrap();
//! assert!(setup(&bad).unwrap_err().to_string().starts_with("plant.drift_factor"));
//! ```

use std::path::PathBuf;
use std::time::Duration;

use clap::Parser;
use frictiond_model::config::{self, FrictionModel, Joints, ValidConfig};

use crate::faults::{self, Fault};
use crate::forces::{self, ExternalForce};

/// Command-line arguments.
#[derive(Debug, Clone, Parser)]
#[command(
    name = "hal-sim",
    version,
    about = "Simulated hardware bridge for frictiond: a flexible-joint robot with motor friction, \
             sensors and fault injection, over the iceoryx2 contract"
)]
pub struct Args {
    /// Configuration file (TOML, as frictiond's).
    #[arg(long, value_name = "FILE")]
    pub config: PathBuf,
    /// Robot name, overriding robot.name (and so every service name).
    #[arg(long, value_name = "NAME")]
    pub robot: Option<String>,
    /// Publish sample k, wait for command k, step: deterministic, as fast as the controller.
    #[arg(long)]
    pub lockstep: bool,
    /// Seed of the sensor noise and of the drop decisions (plant.seed).
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Fault scenario file (TOML, `[[fault]]` tables).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Stop after this much simulated time (seconds); default: run until Ctrl-C.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Friction law (plant.friction): coulomb-viscous, stribeck or lugre.
    #[arg(long, value_name = "MODEL", value_parser = parse_friction)]
    pub friction: Option<FrictionModel>,
    /// Drift factor on Table I friction for every motor (plant.drift_factor).
    #[arg(long, value_name = "FACTOR", allow_negative_numbers = true)]
    pub drift: Option<f64>,
    /// Integration substeps per control period (plant.substeps).
    #[arg(long, value_name = "N")]
    pub substeps: Option<u32>,
    /// Brake after this many periods without a valid command (plant.watchdog_periods).
    #[arg(long, value_name = "N")]
    pub watchdog_periods: Option<u32>,
    /// Lockstep: seconds to wait for a command before it counts as missing
    /// (timing.lockstep_timeout_s).
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub lockstep_timeout: Option<f64>,
    /// Pin hal-sim to this CPU. In lockstep, put the controller on the same CPU: the two run
    /// strictly in turn, and a wake-up across CPUs can cost far more than the step itself.
    #[arg(long, value_name = "N")]
    pub cpu: Option<usize>,
    /// One fault event, `KIND@AT[+DURATION][,KEY=VALUE...]`, e.g. drop@1+2,fraction=0.1
    /// (kinds and keys: see the scenario format). Repeatable.
    #[arg(long, value_name = "EVENT")]
    pub inject: Vec<String>,
}

fn parse_friction(s: &str) -> Result<FrictionModel, String> {
    [
        FrictionModel::CoulombViscous,
        FrictionModel::Stribeck,
        FrictionModel::Lugre,
    ]
    .into_iter()
    .find(|m| m.name() == s)
    .ok_or_else(|| format!("{s:?} is not coulomb-viscous, stribeck or lugre"))
}

/// Everything the bridge runs with.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The validated configuration, overrides applied.
    pub config: ValidConfig,
    /// Fault events of the scenario file and of `--inject`, in that order.
    pub faults: Vec<Fault>,
    /// External forces on the links, from the scenario file's `[[force]]` tables.
    pub forces: Vec<ExternalForce>,
    /// Lockstep or real time.
    pub lockstep: bool,
    /// Periods to run; none: until Ctrl-C.
    pub cycles: Option<u64>,
    /// Lockstep: how long to wait for a command.
    pub lockstep_timeout: Duration,
    /// CPU to pin to.
    pub cpu: Option<usize>,
}

/// A bad configuration, scenario or flag: one line per problem, each naming its key.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The configuration (with overrides) is unusable.
    #[error("{}", .0.messages().join("\n"))]
    Config(#[from] config::ConfigError),
    /// A scenario file or an `--inject` event is unusable.
    #[error("{0}")]
    Fault(#[from] faults::FaultError),
    /// A scenario file's `[[force]]` table is unusable.
    #[error("{0}")]
    Force(#[from] forces::ForceError),
    /// A flag with no configuration key is out of range, or a file is unreadable.
    #[error("{0}")]
    Flag(String),
}

/// Loads and validates the configuration, applies the overrides, reads the faults.
pub fn setup(args: &Args) -> Result<Setup, SetupError> {
    let mut c = config::load(&args.config)?.config;
    if let Some(name) = &args.robot {
        c.robot.name = name.clone();
    }
    if let Some(seed) = args.seed {
        c.plant.seed = seed;
    }
    if let Some(model) = args.friction {
        c.plant.friction = model;
    }
    if let Some(d) = args.drift {
        c.plant.drift_factor = Joints::splat(d);
    }
    if let Some(n) = args.substeps {
        c.plant.substeps = n;
    }
    if let Some(n) = args.watchdog_periods {
        c.plant.watchdog_periods = n;
    }
    if let Some(t) = args.lockstep_timeout {
        c.timing.lockstep_timeout_s = t;
    }
    let valid = config::validate(c)?;
    let n = valid.config.robot.joints as usize;
    let (mut faults, forces) = match &args.scenario {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| SetupError::Flag(format!("--scenario {}: {e}", path.display())))?;
            let faults = faults::parse_scenario(&text, n).map_err(|e| faults::FaultError {
                key: format!("{} {}", path.display(), e.key),
                message: e.message,
            })?;
            let forces = forces::parse_forces(&text, n).map_err(|e| forces::ForceError {
                key: format!("{} {}", path.display(), e.key),
                message: e.message,
            })?;
            (faults, forces)
        }
        None => (Vec::new(), Vec::new()),
    };
    for spec in &args.inject {
        faults.push(faults::parse_inject(spec, n)?);
    }
    let rate = valid.config.timing.rate_hz;
    let cycles = match args.duration {
        Some(d) if d.is_finite() && d > 0.0 => Some((d * rate).round() as u64),
        Some(d) => {
            return Err(SetupError::Flag(format!(
                "--duration: must be a positive number of seconds, got {d}"
            )))
        }
        None => None,
    };
    let timeout = valid.config.timing.lockstep_timeout_s;
    if !(timeout.is_finite() && timeout > 0.0) {
        return Err(SetupError::Flag(format!(
            "timing.lockstep_timeout_s: must be a positive number of seconds, got {timeout}"
        )));
    }
    Ok(Setup {
        lockstep: args.lockstep,
        cycles,
        lockstep_timeout: Duration::from_secs_f64(timeout),
        cpu: args.cpu,
        faults,
        forces,
        config: valid,
    })
}
