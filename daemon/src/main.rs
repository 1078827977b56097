//! `frictiond`: the real-time friction-observer control daemon (SPEC sections 5, 6 and 11).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod summary;

/// Exit code for bad usage or configuration (SPEC section 11).
const EXIT_CONFIG: u8 = 2;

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
    /// Validate a configuration file and print its summary; creates nothing.
    CheckConfig {
        /// The TOML configuration file.
        file: PathBuf,
    },
}

fn main() -> ExitCode {
    match Cli::parse().command {
        Command::CheckConfig { file } => check_config(&file),
    }
}

fn check_config(file: &std::path::Path) -> ExitCode {
    match frictiond_shared::config::load(file) {
        Ok(valid) => {
            print!("{}", summary::summary(file, &valid));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("frictiond: invalid configuration {}:", file.display());
            for line in e.messages() {
                eprintln!("  {line}");
            }
            ExitCode::from(EXIT_CONFIG)
        }
    }
}
