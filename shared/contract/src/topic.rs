//! The services of the contract: their names, payloads and QoS (docs/CONTRACT.md, "Services").
//! Plain values: `frictiond-ipc` applies them to iceoryx2.
//!
//! ```
//! use frictiond_contract::topic::{service_name, Topic};
//! assert_eq!(service_name("sim", Topic::Sensor), "frictiond/sim/sensor");
//! assert!(Topic::Command.single_writer());
//! ```

use crate::fields::{Described, Table};
use crate::payloads::{
    Ack, DaemonConfig, Keyframe, Load, LoopStats, SensorSample, Setpoint, SimTruth, Telemetry,
    TorqueCommand,
};

/// Every service name starts with this.
pub const SERVICE_ROOT: &str = "frictiond";

/// The publish-subscribe services of the contract.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    /// `SensorSample`, bridge -> frictiond, monitor (paired with an event).
    Sensor,
    /// `TorqueCommand`, frictiond -> bridge, monitor (paired with an event).
    Command,
    /// `Telemetry`, every cycle, frictiond -> monitor.
    Telemetry,
    /// `LoopStats`, >= 10 Hz, frictiond -> monitor.
    Stats,
    /// `Setpoint`, external planner -> frictiond.
    Setpoint,
    /// `SimTruth`, hal-sim -> monitor, tests.
    SimTruth,
    /// `Keyframe`, frictiond -> recorders.
    Keyframe,
    /// `DaemonConfig`, frictiond -> recorders, once per run.
    Config,
    /// `Load`, application -> frictiond: the payload on the tip.
    Load,
    /// `Ack`, operator -> frictiond: ends a collision reaction that waits for it.
    Ack,
}

/// QoS of a publish-subscribe service, applied when the service is created.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PubSubQos {
    /// Samples a late-joining subscriber receives.
    pub history_size: usize,
    /// Largest buffer a subscriber may request.
    pub subscriber_max_buffer_size: usize,
    /// Samples a subscriber may hold at once.
    pub subscriber_max_borrowed_samples: usize,
    /// Publishers at once.
    pub max_publishers: usize,
    /// Subscribers at once.
    pub max_subscribers: usize,
    /// Nodes at once.
    pub max_nodes: usize,
    /// A full subscriber buffer drops its oldest sample instead of blocking the publisher.
    pub enable_safe_overflow: bool,
}

/// QoS of an event service, applied when the service is created.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EventQos {
    /// Notifiers at once.
    pub max_notifiers: usize,
    /// Listeners at once.
    pub max_listeners: usize,
    /// Nodes at once.
    pub max_nodes: usize,
    /// Largest event id.
    pub event_id_max_value: usize,
}

/// Newest-value streams: history 1 for late joiners, safe overflow so a slow reader never blocks
/// the real-time writer, one writer per stream. The buffer bound lets a recorder take every
/// sample at 3 kHz while it polls at 10 Hz; real-time readers request a buffer of 1
/// ([`REALTIME_SUBSCRIBER_BUFFER`]).
const STREAM_QOS: PubSubQos = PubSubQos {
    history_size: 1,
    subscriber_max_buffer_size: 1024,
    subscriber_max_borrowed_samples: 2,
    max_publishers: 1,
    max_subscribers: 8,
    max_nodes: 20,
    enable_safe_overflow: true,
};

/// Buffer size of real-time subscribers (frictiond on sensor and setpoint, bridges on command):
/// they only ever want the newest sample.
pub const REALTIME_SUBSCRIBER_BUFFER: usize = 1;

/// QoS of both event services.
pub const EVENT_QOS: EventQos = EventQos {
    max_notifiers: 4,
    max_listeners: 8,
    max_nodes: 20,
    event_id_max_value: 1,
};

/// Event id notified after each sensor sample and after each command.
pub const EVENT_NEW_SAMPLE: usize = 1;

impl Topic {
    /// All topics, in contract order.
    pub const ALL: [Topic; 10] = [
        Topic::Sensor,
        Topic::Command,
        Topic::Telemetry,
        Topic::Stats,
        Topic::Setpoint,
        Topic::SimTruth,
        Topic::Keyframe,
        Topic::Config,
        Topic::Load,
        Topic::Ack,
    ];

    /// Position in [`Topic::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Last element of the service name.
    pub const fn suffix(self) -> &'static str {
        match self {
            Topic::Sensor => "sensor",
            Topic::Command => "command",
            Topic::Telemetry => "telemetry",
            Topic::Stats => "stats",
            Topic::Setpoint => "setpoint",
            Topic::SimTruth => "sim-truth",
            Topic::Keyframe => "keyframe",
            Topic::Config => "config",
            Topic::Load => "load",
            Topic::Ack => "ack",
        }
    }

    /// The topic whose service name ends in `suffix`.
    pub fn from_suffix(suffix: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.suffix() == suffix)
    }

    /// QoS of this service.
    pub const fn qos(self) -> PubSubQos {
        match self {
            // Large: LoopStats and Keyframe are ~8 KiB and arrive at 4 to 20 Hz; 64 covers
            // seconds of reader stall.
            Topic::Stats | Topic::Keyframe => PubSubQos {
                subscriber_max_buffer_size: 64,
                ..STREAM_QOS
            },
            // One per daemon run, 16 KiB; history 1 keeps the running daemon's for late readers.
            Topic::Config => PubSubQos {
                subscriber_max_buffer_size: 4,
                ..STREAM_QOS
            },
            _ => STREAM_QOS,
        }
    }

    /// Whether an event service of the same name accompanies the stream.
    pub const fn has_event(self) -> bool {
        matches!(self, Topic::Sensor | Topic::Command)
    }

    /// Whether the stream moves the robot, so that exactly one writer may exist: a second
    /// bridge or a foreign command publisher is refused by iceoryx2 itself.
    pub const fn single_writer(self) -> bool {
        matches!(self, Topic::Sensor | Topic::Command)
    }

    /// What an existing service of this topic must satisfy: safe overflow (otherwise a reader
    /// that stops reading blocks the writer) and, on the control streams, one publisher at most.
    pub fn check(self, safe_overflow: bool, max_publishers: usize) -> Result<(), String> {
        if !safe_overflow {
            return Err(
                "exists with enable_safe_overflow = false; the contract requires true \
                 (a reader that stops reading would block the real-time writer)"
                    .into(),
            );
        }
        if self.single_writer() && max_publishers != 1 {
            return Err(format!(
                "exists with max_publishers = {max_publishers}; the contract requires 1 \
                 (one writer per control stream)"
            ));
        }
        Ok(())
    }
}

/// `frictiond/<robot>/<suffix>`: the service name of `topic` for `robot`.
pub fn service_name(robot: &str, topic: Topic) -> String {
    format!("{SERVICE_ROOT}/{robot}/{}", topic.suffix())
}

/// A payload type of the contract and the service it travels on.
pub trait Message: crate::ZeroCopySend + Described + core::fmt::Debug + Copy + 'static {
    /// The service of this payload.
    const TOPIC: Topic;
}

/// Pairs each topic with its payload: [`Message::TOPIC`] one way, [`Topic::table`] the other.
macro_rules! messages {
    ($($t:ident => $topic:ident),*) => {
        $(impl Message for $t { const TOPIC: Topic = Topic::$topic; })*

        impl Topic {
            /// The field table of this topic's payload.
            pub const fn table(self) -> &'static Table {
                match self {
                    $(Topic::$topic => <$t as Described>::TABLE,)*
                }
            }
        }
    };
}
messages!(
    SensorSample => Sensor,
    TorqueCommand => Command,
    Telemetry => Telemetry,
    LoopStats => Stats,
    Setpoint => Setpoint,
    SimTruth => SimTruth,
    Keyframe => Keyframe,
    DaemonConfig => Config,
    Load => Load,
    Ack => Ack
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_the_contract() {
        let names: Vec<String> = Topic::ALL
            .iter()
            .map(|t| service_name("arm-1", *t))
            .collect();
        assert_eq!(
            names,
            [
                "frictiond/arm-1/sensor",
                "frictiond/arm-1/command",
                "frictiond/arm-1/telemetry",
                "frictiond/arm-1/stats",
                "frictiond/arm-1/setpoint",
                "frictiond/arm-1/sim-truth",
                "frictiond/arm-1/keyframe",
                "frictiond/arm-1/config",
                "frictiond/arm-1/load",
                "frictiond/arm-1/ack"
            ]
        );
        for (i, t) in Topic::ALL.into_iter().enumerate() {
            assert_eq!(Topic::from_suffix(t.suffix()), Some(t));
            assert_eq!(t.index(), i);
        }
    }

    #[test]
    fn existing_services_must_not_block_and_control_streams_take_one_writer() {
        for t in Topic::ALL {
            assert!(t
                .check(false, 1)
                .unwrap_err()
                .contains("enable_safe_overflow"));
            assert_eq!(t.check(true, 1), Ok(()));
            let q = t.qos();
            assert_eq!(
                t.check(q.enable_safe_overflow, q.max_publishers),
                Ok(()),
                "{t:?}"
            );
        }
        assert!(Topic::Sensor
            .check(true, 2)
            .unwrap_err()
            .contains("max_publishers = 2"));
        assert!(Topic::Command.check(true, 2).is_err());
        assert_eq!(Topic::Telemetry.check(true, 2), Ok(()));
    }

    #[test]
    fn newest_value_streams_keep_one_sample_for_late_joiners_and_never_block() {
        for t in Topic::ALL {
            let q = t.qos();
            assert_eq!(q.history_size, 1, "{t:?}");
            assert!(q.enable_safe_overflow, "{t:?}");
            assert!(q.subscriber_max_buffer_size >= REALTIME_SUBSCRIBER_BUFFER);
        }
    }
}
