//! `frictiond`: the real-time friction-observer control daemon.
//!
//! Exit codes of `run`: 0 stopped by SIGINT, SIGTERM, SIGHUP or SIGQUIT (after the shutdown ramp
//! and a final HOLD); 1 runtime failure (iceoryx2 setup, another daemon for the robot, real-time
//! setup with `timing.require_rt`); 2 bad usage or configuration; 3 the control loop panicked
//! (HOLD was published first). Of `replay`: 0 bit-exact, 1 diverged, 2 unreadable recording or
//! configuration. Of `calibrate`: 0 done, 1 robot or daemon failure, 2 bad usage or
//! configuration, 130 interrupted (at rest, with what it has).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use clap::{Parser, Subcommand};
use frictiond_model::config::{self, CompensationMode, TimingMode};

mod calibrate;
mod daemon;
mod instance;
mod io;
mod loop_alloc;
mod model;
mod rt;
mod run;
mod status;
mod summary;

#[global_allocator]
static ALLOCATOR: loop_alloc::LoopAllocator = loop_alloc::LoopAllocator;

/// Exit code for bad usage or configuration.
const EXIT_CONFIG: u8 = 2;
/// Exit code for every other failure.
const EXIT_FAILURE: u8 = 1;
/// Exit code after a panic of the control loop (HOLD was published).
const EXIT_PANIC: u8 = 3;

#[derive(Parser)]
#[command(
    name = "frictiond",
    version,
    about = "Real-time friction-observer control daemon"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the control loop.
    Run {
        /// The TOML configuration file.
        #[arg(long)]
        config: PathBuf,
        /// Robot name (overrides robot.name, and so every service name).
        #[arg(long)]
        robot: Option<String>,
        /// Compensation mode (overrides compensation.mode).
        #[arg(long, value_parser = ["none", "model", "observer", "hybrid"])]
        compensation: Option<String>,
        /// Timing mode (overrides timing.mode).
        #[arg(long, value_parser = ["period", "sample", "lockstep"])]
        timing: Option<String>,
        /// Print a status line every second (from a thread of its own, not the loop).
        #[arg(long)]
        status: bool,
        /// Test-only fault hook: panic on the loop thread after N cycles.
        #[arg(long, hide = true, value_name = "N")]
        test_panic_after: Option<u64>,
    },
    /// Validate a configuration file and print its summary; creates nothing.
    CheckConfig {
        /// The TOML configuration file.
        file: PathBuf,
    },
    /// Print the arm's chain (joints, axes, masses); with `--eval`, its dynamics for JSON lines
    /// `{"q": [...], "q_dot": [...], "q_ddot": [...]}`, one answer
    /// `{"tau", "g", "M", "c"}` per line (c = C(q, q') q').
    Model {
        /// The TOML configuration file.
        file: PathBuf,
        /// JSON lines to evaluate: a file, or `-` for standard input.
        #[arg(long, value_name = "FILE|-")]
        eval: Option<PathBuf>,
        /// Write the chain as URDF instead (a DH table for Pinocchio, MoveIt, MuJoCo).
        #[arg(long, conflicts_with = "eval")]
        urdf: bool,
    },
    /// Feed a `frictionmon record` file through the control loop's step offline and compare
    /// every command and telemetry field: exit 0 when bit-exact, 1 at the first divergence.
    Replay {
        /// The MCAP recording.
        file: PathBuf,
        /// Configuration to replay with, instead of the one stored in the recording.
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Identify each motor's Coulomb and viscous friction (Stribeck where the data show it) and
    /// the benign E_fric floor on a running robot whose frictiond takes setpoints: prints a TOML
    /// fragment, writes a report directory; Ctrl-C brings the motion to rest (exit 130).
    Calibrate(calibrate::Args),
}

fn main() -> ExitCode {
    match Cli::parse().command {
        Command::CheckConfig { file } => check_config(&file),
        Command::Model { file, eval, urdf } => model(&file, eval.as_deref(), urdf),
        Command::Replay { file, config } => replay(&file, config.as_deref()),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Run {
            config,
            robot,
            compensation,
            timing,
            status,
            test_panic_after,
        } => run(
            &config,
            robot,
            compensation,
            timing,
            status,
            run::RunOptions {
                panic_after_cycles: test_panic_after,
            },
        ),
    }
}

fn config_error(file: &Path, lines: &[String]) -> ExitCode {
    eprintln!("frictiond: invalid configuration {}:", file.display());
    for line in lines {
        eprintln!("  {line}");
    }
    ExitCode::from(EXIT_CONFIG)
}

fn check_config(file: &Path) -> ExitCode {
    match config::load(file) {
        Ok(valid) => {
            print!("{}", summary::summary(file, &valid));
            ExitCode::SUCCESS
        }
        Err(e) => config_error(file, &e.messages()),
    }
}

fn model(file: &Path, eval: Option<&Path>, urdf: bool) -> ExitCode {
    let valid = match config::load(file) {
        Ok(v) => v,
        Err(e) => return config_error(file, &e.messages()),
    };
    let arm = &valid.model.arm;
    if urdf {
        let limits: Vec<(f64, f64)> = (0..arm.n())
            .map(|i| {
                (
                    valid.config.robot.tau_max.0[i],
                    valid.config.robot.speed_max.0[i],
                )
            })
            .collect();
        print!(
            "{}",
            frictiond_model::urdf::to_urdf(&valid.config.robot.name, arm.nominal_chain(), &limits)
        );
        return ExitCode::SUCCESS;
    }
    let Some(input) = eval else {
        print!("{}", model::describe(&valid));
        return ExitCode::SUCCESS;
    };
    let stdout = std::io::stdout().lock();
    let result = if input == Path::new("-") {
        model::eval(arm, std::io::stdin().lock(), stdout)
    } else {
        match std::fs::File::open(input) {
            Ok(f) => model::eval(arm, std::io::BufReader::new(f), stdout),
            Err(e) => Err(format!("cannot read: {e}")),
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("frictiond model: {}: {e}", input.display());
            ExitCode::from(EXIT_CONFIG)
        }
    }
}

fn replay(file: &Path, config_file: Option<&Path>) -> ExitCode {
    use frictiond::replay::{replay, Outcome, Recording};
    let bytes = match std::fs::read(file) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("frictiond: cannot read {}: {e}", file.display());
            return ExitCode::from(EXIT_CONFIG);
        }
    };
    let fail = |e: &dyn std::fmt::Display| {
        eprintln!("frictiond: {}: {e}", file.display());
        ExitCode::from(EXIT_CONFIG)
    };
    let rec = match Recording::parse(&bytes) {
        Ok(r) => r,
        Err(e) => return fail(&e),
    };
    let valid = match config_file.map(config::load) {
        None => None,
        Some(Ok(v)) => Some(v),
        Some(Err(e)) => return config_error(config_file.unwrap_or(file), &e.messages()),
    };
    match replay(valid.as_ref(), &rec) {
        Ok(outcome) => {
            println!("{outcome}");
            match outcome {
                Outcome::BitExact(_) => ExitCode::SUCCESS,
                Outcome::Diverged(_) => ExitCode::from(EXIT_FAILURE),
            }
        }
        Err(e) => fail(&e),
    }
}

fn run(
    file: &Path,
    robot: Option<String>,
    compensation: Option<String>,
    timing: Option<String>,
    status: bool,
    options: run::RunOptions,
) -> ExitCode {
    let mut c = match config::read(file) {
        Ok(c) => c,
        Err(e) => return config_error(file, &e.messages()),
    };
    if let Some(r) = robot {
        c.robot.name = r;
    }
    if let Some(m) = compensation
        .as_deref()
        .and_then(CompensationMode::from_name)
    {
        c.compensation.mode = m;
    }
    if let Some(t) = timing.as_deref().and_then(TimingMode::from_name) {
        c.timing.mode = t;
    }
    let valid = match config::validate(c) {
        Ok(v) => v,
        Err(e) => return config_error(file, &e.messages()),
    };
    for w in &valid.warnings {
        eprintln!("frictiond: warning: {w}");
    }
    let _lock = match instance::acquire(&valid.config.robot.name) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("frictiond: {e}");
            return ExitCode::from(EXIT_FAILURE);
        }
    };
    let shutdown = Arc::new(AtomicBool::new(false));
    let flag = shutdown.clone();
    // SIGINT, SIGTERM and SIGHUP (ctrlc's "termination"), and SIGQUIT: each one stops the loop
    // through the shutdown ramp and a final HOLD.
    if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)) {
        eprintln!("frictiond: cannot install the SIGINT/SIGTERM/SIGHUP handler: {e}");
        return ExitCode::from(EXIT_FAILURE);
    }
    if let Err(e) = signal_hook::flag::register(signal_hook::consts::SIGQUIT, shutdown.clone()) {
        eprintln!("frictiond: cannot install the SIGQUIT handler: {e}");
        return ExitCode::from(EXIT_FAILURE);
    }
    let shared = Arc::new(status::Shared::default());
    if status {
        status::spawn(shared.clone(), shutdown.clone());
    }
    match run::run(&valid, &shutdown, shared, options) {
        Ok(summary) => {
            for line in summary {
                eprintln!("frictiond: {line}");
            }
            ExitCode::SUCCESS
        }
        Err(e @ run::RunError::Panicked(_)) => {
            eprintln!("frictiond: {e}");
            ExitCode::from(EXIT_PANIC)
        }
        Err(e) => {
            eprintln!("frictiond: {e}");
            ExitCode::from(EXIT_FAILURE)
        }
    }
}
