//! The zenoh session of the gateway and of the fleet view: a peer that listens and connects only
//! on the endpoints given (no multicast or gossip scouting), so it is reachable exactly where it
//! is configured.

use zenoh::{Config, Session, Wait};

use super::FleetError;

/// The gateway's default: this host only.
pub const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:7447";

/// Where a session listens and which peers it connects to (zenoh endpoints, `tcp/<ip>:<port>`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Endpoints {
    /// Endpoints to listen on (none: accept no connection).
    pub listen: Vec<String>,
    /// Endpoints of peers to connect to.
    pub connect: Vec<String>,
}

/// The zenoh configuration of `endpoints`.
pub fn config(endpoints: &Endpoints) -> Result<Config, FleetError> {
    let list = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    let mut c = Config::default();
    for (key, value) in [
        ("mode", "\"peer\"".to_string()),
        ("listen/endpoints", list(&endpoints.listen)),
        ("connect/endpoints", list(&endpoints.connect)),
        ("scouting/multicast/enabled", "false".into()),
        ("scouting/gossip/enabled", "false".into()),
    ] {
        c.insert_json5(key, &value)
            .map_err(|e| FleetError::Usage(format!("zenoh configuration {key} = {value}: {e}")))?;
    }
    Ok(c)
}

/// Opens a session on `endpoints`.
pub fn open(endpoints: &Endpoints) -> Result<Session, FleetError> {
    zenoh::open(config(endpoints)?).wait().map_err(|e| {
        FleetError::Zenoh(format!(
            "cannot open the zenoh session on {endpoints:?}: {e}"
        ))
    })
}
