//! The key expressions of the fleet: `frictiond/<host>/<robot>/<topic>`, one chunk per name.

/// First chunk of every fleet key.
pub const ROOT: &str = "frictiond";

/// What the gateway publishes per robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FleetTopic {
    /// Every `LoopStats`, as recorded (the record crate's JSON).
    Stats,
    /// The newest `Telemetry` of each decimation window, as recorded.
    Telemetry,
    /// The window's extremes ([`crate::fleet::window::WindowSummary`], JSON).
    Window,
    /// State changes, faults, contacts and the robot appearing or leaving (JSON).
    Events,
}

impl FleetTopic {
    /// All, in key order.
    pub const ALL: [FleetTopic; 4] = [
        FleetTopic::Stats,
        FleetTopic::Telemetry,
        FleetTopic::Window,
        FleetTopic::Events,
    ];

    /// Last chunk of the key.
    pub const fn suffix(self) -> &'static str {
        match self {
            FleetTopic::Stats => "stats",
            FleetTopic::Telemetry => "telemetry",
            FleetTopic::Window => "window",
            FleetTopic::Events => "events",
        }
    }

    /// The topic whose key ends in `suffix`.
    pub fn from_suffix(suffix: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.suffix() == suffix)
    }
}

/// Why a name cannot be a chunk of a key expression.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{what} {name:?} cannot name a zenoh key chunk: it must be non-empty, without '/', '*', '$', '#' or '?'")]
pub struct ChunkError {
    /// "host" or "robot".
    pub what: &'static str,
    /// The name.
    pub name: String,
}

/// Checks that `name` is one verbatim chunk of a key expression.
pub fn chunk(what: &'static str, name: &str) -> Result<(), ChunkError> {
    if name.is_empty() || name.contains(['/', '*', '$', '#', '?']) {
        return Err(ChunkError {
            what,
            name: name.to_string(),
        });
    }
    Ok(())
}

/// `frictiond/<host>/<robot>`: the robot's liveliness token.
pub fn robot_key(host: &str, robot: &str) -> String {
    format!("{ROOT}/{host}/{robot}")
}

/// `frictiond/<host>/<robot>/<topic>`.
pub fn topic_key(host: &str, robot: &str, topic: FleetTopic) -> String {
    format!("{ROOT}/{host}/{robot}/{}", topic.suffix())
}

/// `(host, robot, topic)` of a fleet key, if it is one.
pub fn parse(key: &str) -> Option<(&str, &str, Option<FleetTopic>)> {
    let mut parts = key.split('/');
    if parts.next()? != ROOT {
        return None;
    }
    let host = parts.next()?;
    let robot = parts.next()?;
    let topic = match parts.next() {
        None => None,
        Some(s) => Some(FleetTopic::from_suffix(s)?),
    };
    parts.next().is_none().then_some((host, robot, topic))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_round_trip_and_bad_chunks_are_named() {
        for t in FleetTopic::ALL {
            let k = topic_key("cell-a", "arm1", t);
            assert_eq!(parse(&k), Some(("cell-a", "arm1", Some(t))));
        }
        assert_eq!(
            parse(&robot_key("cell-a", "arm1")),
            Some(("cell-a", "arm1", None))
        );
        assert_eq!(parse("frictiond/a/b/command"), None);
        assert_eq!(parse("other/a/b/stats"), None);
        assert_eq!(parse("frictiond/a/b/stats/x"), None);
        for bad in ["", "a/b", "a*", "$x", "a#", "a?"] {
            let e = chunk("robot", bad).unwrap_err();
            assert!(e.to_string().contains("robot"));
        }
        assert!(chunk("host", "lab-pc.1").is_ok());
    }
}
