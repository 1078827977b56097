//! `frictionmon`: live loop jitter, friction estimates and friction energy of frictiond;
//! headless stats; MCAP recording; SVG plots of a recording; live to Foxglove. Exit codes: 0 success, 2 bad usage,
//! 1 other failures (such as no daemon running), each with one line on stderr.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use clap::{Parser, Subcommand};
use frictiond_ipc::file_size::{bound_file_size, SHM_OBJECT_LIMIT};
use frictionmon::app;
use frictionmon::fleet::gateway::GatewayOptions;
use frictionmon::fleet::remote::parse_remote;
use frictionmon::fleet::session::Endpoints;
use frictionmon::fleet::{host_name, FleetError};

#[derive(Parser)]
#[command(
    name = "frictionmon",
    version,
    about = "Monitor of frictiond: live loop jitter and friction energy, headless stats, MCAP recording, plots, Foxglove live"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// A robot of another host, read through its gateway.
#[derive(clap::Args)]
struct RemoteArgs {
    /// A robot of another host, through its gateway (`frictionmon gateway`): HOST/ROBOT (then
    /// --robot is ignored).
    #[arg(long, value_name = "HOST/ROBOT")]
    remote: Option<String>,
    /// zenoh endpoint of the gateway, with --remote (repeatable).
    #[arg(long, value_name = "ENDPOINT", default_value = frictionmon::fleet::session::DEFAULT_LISTEN)]
    connect: Vec<String>,
}

impl RemoteArgs {
    /// The robot to read (--robot, or ROBOT of --remote) and, with --remote, its host and the
    /// endpoints to reach it.
    fn resolve(self, robot: String) -> Result<(String, Option<(String, Endpoints)>), FleetError> {
        match self.remote.as_deref().map(parse_remote).transpose()? {
            None => Ok((robot, None)),
            Some((host, robot)) => Ok((
                robot,
                Some((
                    host,
                    Endpoints {
                        listen: Vec::new(),
                        connect: self.connect,
                    },
                )),
            )),
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Terminal UI (q quit, p pause, j/k joint); one status line per second when stdout is not
    /// a terminal. Waits for the daemon and reconnects when it restarts.
    Live {
        /// Robot name (service names frictiond/NAME/*).
        #[arg(long, default_value = "sim", value_parser = parse_robot)]
        robot: String,
        #[command(flatten)]
        remote: RemoteArgs,
    },
    /// One summary of the loop after SECONDS (text, or stable JSON with --json).
    Stats {
        /// Robot name (service names frictiond/NAME/*).
        #[arg(long, default_value = "sim", value_parser = parse_robot)]
        robot: String,
        /// Length of the window [s].
        #[arg(long, value_name = "SECONDS", default_value = "5", value_parser = parse_seconds)]
        duration: Duration,
        /// Print the JSON documented in monitor/README.md.
        #[arg(long)]
        json: bool,
        /// How long to wait for a running daemon [s].
        #[arg(long, value_name = "SECONDS", default_value = "2", value_parser = parse_seconds)]
        wait: Duration,
        #[command(flatten)]
        remote: RemoteArgs,
    },
    /// Record sensor, command, telemetry, stats and sim-truth to an MCAP file (JSON messages
    /// with JSON schemas, opens in Foxglove) until SECONDS or Ctrl-C.
    Record {
        /// Output file.
        file: PathBuf,
        /// Robot name (service names frictiond/NAME/*).
        #[arg(long, default_value = "sim", value_parser = parse_robot)]
        robot: String,
        /// Stop after this long [s]; default: until Ctrl-C.
        #[arg(long, value_name = "SECONDS", value_parser = parse_seconds)]
        duration: Option<Duration>,
        /// How long to wait for a running daemon before giving up [s].
        #[arg(long, value_name = "SECONDS", default_value = "2", value_parser = parse_seconds)]
        wait: Duration,
        #[command(flatten)]
        remote: RemoteArgs,
    },
    /// SVG plots of a recording: tracking error, friction estimate against model and truth,
    /// E_fric and rho per joint, wake-latency histogram (file names in monitor/README.md).
    Plot {
        /// An MCAP file of `frictionmon record`.
        file: PathBuf,
        /// Output directory, created if missing [default: beside FILE, named after it:
        /// run.mcap -> run-plots/].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Live to Foxglove: every stream over the Foxglove WebSocket protocol, with the
    /// recording's JSON schemas, until Ctrl-C (layout: docs/foxglove/, or `layout`).
    Serve {
        /// Robot name (service names frictiond/NAME/*).
        #[arg(long, default_value = "sim", value_parser = parse_robot)]
        robot: String,
        /// Address to listen on (0.0.0.0 for other hosts).
        #[arg(long, default_value = "127.0.0.1")]
        host: String,
        /// Port to listen on (0: any free port, printed at start).
        #[arg(long, default_value = "8765")]
        port: u16,
        #[command(flatten)]
        remote: RemoteArgs,
    },
    /// Publish every robot of this host over zenoh (read-only): stats, decimated telemetry
    /// with the window's extremes, events, under frictiond/HOST/ROBOT/*, until Ctrl-C.
    Gateway {
        /// This host's name in the keys [default: the kernel's hostname].
        #[arg(long)]
        host: Option<String>,
        /// Telemetry rate [Hz].
        #[arg(long, value_name = "HZ", default_value = "100")]
        rate: f64,
        /// zenoh endpoint to listen on (repeatable).
        #[arg(long, value_name = "ENDPOINT", default_value = frictionmon::fleet::session::DEFAULT_LISTEN)]
        listen: Vec<String>,
        /// zenoh endpoint of a peer to connect to (repeatable).
        #[arg(long, value_name = "ENDPOINT")]
        connect: Vec<String>,
    },
    /// One row per robot on every host a gateway publishes, refreshed every second: a screen on
    /// a terminal (q quits), text lines otherwise, or one JSON line per refresh with --json.
    Fleet {
        /// zenoh endpoint of a gateway to connect to (repeatable).
        #[arg(long, value_name = "ENDPOINT", default_value = frictionmon::fleet::session::DEFAULT_LISTEN)]
        connect: Vec<String>,
        /// zenoh endpoint to listen on for gateways that connect here (repeatable).
        #[arg(long, value_name = "ENDPOINT")]
        listen: Vec<String>,
        /// Print the JSON (schema frictionmon.fleet/1, monitor/README.md).
        #[arg(long)]
        json: bool,
        /// Refresh interval [s].
        #[arg(long, value_name = "SECONDS", default_value = "1", value_parser = parse_seconds)]
        interval: Duration,
        /// Stop after this long [s]; default: until Ctrl-C.
        #[arg(long, value_name = "SECONDS", value_parser = parse_seconds)]
        duration: Option<Duration>,
    },
    /// Print the Foxglove layout for a robot (JSON; Foxglove: Layouts, Import from file).
    Layout {
        /// Robot name (service names frictiond/NAME/*).
        #[arg(long, default_value = "sim", value_parser = parse_robot)]
        robot: String,
    },
}

/// 1 to 64 characters of `A-Z a-z 0-9 - _` (docs/CONTRACT.md).
fn parse_robot(s: &str) -> Result<String, String> {
    let ok = (1..=64).contains(&s.len())
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok {
        Ok(s.to_string())
    } else {
        Err(format!(
            "{s:?} is not 1 to 64 characters of A-Z a-z 0-9 - _"
        ))
    }
}

fn parse_seconds(s: &str) -> Result<Duration, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v < 1e9 => Ok(Duration::from_secs_f64(v)),
        _ => Err(format!("{s:?} is not a positive number of seconds")),
    }
}

/// The borrowed form of a resolved remote.
fn as_ref(r: &Option<(String, Endpoints)>) -> Option<(&str, &Endpoints)> {
    r.as_ref().map(|(h, e)| (h.as_str(), e))
}

/// Exit code of the fleet commands: 2 for bad options, 1 for other failures.
fn fleet_exit(result: Result<(), FleetError>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("frictionmon: {e}");
            ExitCode::from(if e.is_usage() { 2 } else { 1 })
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)) {
        eprintln!("frictionmon: cannot install the SIGINT/SIGTERM handler: {e}");
        return ExitCode::from(1);
    }
    // Commands that write no large files take the bound on file sizes that keeps a connection of
    // garbage size from hanging iceoryx2 (frictiond_ipc::file_size); a recording may exceed it.
    if matches!(
        cli.command,
        Command::Live { .. } | Command::Stats { .. } | Command::Serve { .. }
    ) {
        if let Err(e) = bound_file_size(SHM_OBJECT_LIMIT) {
            eprintln!(
                "frictionmon: warning: {e}; a connection of garbage size could hang the start"
            );
        }
    }
    let result = match cli.command {
        Command::Live { robot, remote } => match remote.resolve(robot) {
            Err(e) => return fleet_exit(Err(e)),
            Ok((robot, r)) => app::live(&robot, as_ref(&r), &stop),
        },
        Command::Stats {
            robot,
            duration,
            json,
            wait,
            remote,
        } => match remote.resolve(robot) {
            Err(e) => return fleet_exit(Err(e)),
            Ok((robot, r)) => app::stats(&robot, as_ref(&r), duration, wait, json, &stop),
        },
        Command::Record {
            file,
            robot,
            duration,
            wait,
            remote,
        } => match remote.resolve(robot) {
            Err(e) => return fleet_exit(Err(e)),
            Ok((robot, r)) => app::record(&file, &robot, r, duration, wait, &stop),
        },
        Command::Plot { file, out } => app::plot(&file, out.as_deref()),
        Command::Serve {
            robot,
            host,
            port,
            remote,
        } => match remote.resolve(robot) {
            Err(e) => return fleet_exit(Err(e)),
            Ok((robot, r)) => app::serve(&robot, as_ref(&r), &host, port, &stop),
        },
        Command::Layout { robot } => {
            println!("{:#}", frictionmon::layout::layout(&robot));
            Ok(())
        }
        Command::Gateway {
            host,
            rate,
            listen,
            connect,
        } => {
            let options = GatewayOptions {
                host: host.unwrap_or_else(host_name),
                rate_hz: rate,
                endpoints: Endpoints { listen, connect },
            };
            return fleet_exit(app::gateway(&options, &stop));
        }
        Command::Fleet {
            connect,
            listen,
            json,
            interval,
            duration,
        } => {
            let endpoints = Endpoints { listen, connect };
            return fleet_exit(app::fleet(&endpoints, json, interval, duration, &stop));
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("frictionmon: {e}");
            ExitCode::from(1)
        }
    }
}
