//! `hal-sim`: the simulated hardware bridge (see the library docs). Exit codes: 0 success, 2 bad
//! usage or configuration, 1 other failures, each with a one-line reason on stderr.

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use clap::Parser;
use hal_sim::cli::{setup, Args};

fn main() -> ExitCode {
    let args = Args::parse();
    let setup = match setup(&args) {
        Ok(s) => s,
        Err(e) => {
            for line in e.to_string().lines() {
                eprintln!("hal-sim: {line}");
            }
            return ExitCode::from(2);
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)) {
        eprintln!("hal-sim: cannot install the Ctrl-C handler: {e}");
        return ExitCode::from(1);
    }
    match hal_sim::bridge::run(&setup, &stop) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hal-sim: {e}");
            ExitCode::from(1)
        }
    }
}
