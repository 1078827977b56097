//! [`Bridge`]: one robot's bridge ports and the contract's rules for commands, in safe Rust.

use std::time::{Duration, Instant};

use frictiond_contract::topic::REALTIME_SUBSCRIBER_BUFFER;
use frictiond_contract::{SensorSample, TorqueCommand, ABI_VERSION, MODE_ACTIVE};
use frictiond_ipc::bridge::{BridgePorts, WaitEnd, LOCKSTEP_COMMAND_BUFFER};
use frictiond_ipc::leftovers::{StartupGuard, STARTUP_LIMIT};
use frictiond_ipc::services::create_node;
use iceoryx2::prelude::*;

use crate::status::*;

/// Longest single wait on the command event: between slices the sensor stream reaches readers
/// that joined late (history), and a controller that has not answered yet is notified again.
const WAIT_SLICE: Duration = Duration::from_millis(50);

/// How a bridge takes its commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// One command per sample, awaited with [`Bridge::wait_command`] (commands are queued).
    Lockstep,
    /// A fixed hardware period; [`Bridge::newest_command`] takes the newest each tick.
    RealTime,
}

/// What [`Bridge::newest_command`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Newest {
    /// No command came since the last call.
    None,
    /// The newest command, fresh: it may act.
    Fresh(TorqueCommand),
    /// The newest command is an ACTIVE one for an older sample: it must not act.
    Stale(TorqueCommand),
}

/// What [`Bridge::wait_command`] ended with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Waited {
    /// The command answering the sample, or a HOLD or FAULT of another seq (they act at once).
    Command(TorqueCommand),
    /// Nothing that answers came in time.
    Timeout,
    /// A signal interrupted the wait.
    Interrupted,
}

/// One robot's bridge: the sensor writer and the command reader of the contract.
pub struct Bridge {
    ports: BridgePorts,
    // Dropped after the ports.
    _node: Node<ipc::Service>,
    /// seq of the newest published sample.
    newest_seq: Option<u64>,
    /// Whether frictiond has answered a sample of this bridge: before that, a HOLD of another seq
    /// is the last word of an earlier controller, delivered as history.
    answered: bool,
}

impl Bridge {
    /// Opens robot `robot`'s bridge ports. The first process creates the services with the
    /// contract's QoS, so frictiond may start before or after. Leftovers of killed iceoryx2
    /// processes are removed first; a startup that still cannot complete within 10 s ends the
    /// process with exit code 1 and names the files it hangs on (iceoryx2 0.10 cannot be
    /// interrupted there).
    pub fn open(robot: &str, mode: Mode) -> Result<Self, Failure> {
        set_log_level_from_env_or(LogLevel::Error);
        let _guard = StartupGuard::arm("frictiond-bridge", STARTUP_LIMIT);
        let node = create_node("frictiond-c-bridge")?;
        let buffer = match mode {
            Mode::Lockstep => LOCKSTEP_COMMAND_BUFFER,
            Mode::RealTime => REALTIME_SUBSCRIBER_BUFFER,
        };
        Ok(Self {
            ports: BridgePorts::open(&node, robot, buffer)?,
            _node: node,
            newest_seq: None,
            answered: false,
        })
    }

    /// Publishes `sample` and raises the sensor event; a sample of another ABI version is refused
    /// (frictiond would reject it).
    pub fn publish(&mut self, sample: &SensorSample) -> Result<(), Failure> {
        if sample.abi_version != ABI_VERSION {
            return Err(Failure::new(
                FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT,
                format!(
                    "sample.abi_version is {}, the contract's is {ABI_VERSION} \
                     (FRICTIOND_ABI_VERSION)",
                    sample.abi_version
                ),
            ));
        }
        self.ports.publish(sample)?;
        self.newest_seq = Some(sample.seq);
        Ok(())
    }

    /// Waits until `timeout` (none: without limit) for the command answering sample `seq`.
    /// Once frictiond has answered this bridge, a HOLD or FAULT of another seq ends the wait too;
    /// ACTIVE commands for other samples are skipped.
    pub fn wait_command(&mut self, seq: u64, timeout: Option<Duration>) -> Result<Waited, Failure> {
        let deadline = timeout.and_then(|t| Instant::now().checked_add(t));
        loop {
            while let Some(c) = self.ports.next_command()? {
                if c.seq == seq || (self.answered && c.mode != MODE_ACTIVE) {
                    self.answered |= c.seq == seq;
                    return Ok(Waited::Command(c));
                }
            }
            let slice = match deadline {
                Some(d) => match d.checked_duration_since(Instant::now()) {
                    Some(left) if !left.is_zero() => left.min(WAIT_SLICE),
                    _ => return Ok(Waited::Timeout),
                },
                // Without limit, or beyond Instant's range.
                None => WAIT_SLICE,
            };
            match self.ports.wait_command(slice)? {
                WaitEnd::Event => {}
                WaitEnd::Timeout => {
                    self.ports.update_connections()?;
                    if !self.answered {
                        self.ports.notify()?;
                    }
                }
                WaitEnd::Signal => return Ok(Waited::Interrupted),
            }
        }
    }

    /// The newest command received since the last call, and whether it may act: HOLD and FAULT
    /// always, ACTIVE only when it answers the newest or the previous published sample
    /// (docs/CONTRACT.md, "Fresh commands").
    pub fn newest_command(&mut self) -> Result<Newest, Failure> {
        let mut newest = None;
        while let Some(c) = self.ports.next_command()? {
            newest = Some(c);
        }
        let Some(c) = newest else {
            return Ok(Newest::None);
        };
        let fresh = c.mode != MODE_ACTIVE
            || self
                .newest_seq
                .is_some_and(|n| c.seq == n || n.checked_sub(1) == Some(c.seq));
        self.answered |= fresh;
        Ok(if fresh {
            Newest::Fresh(c)
        } else {
            Newest::Stale(c)
        })
    }
}
