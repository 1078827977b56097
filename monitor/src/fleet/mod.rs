//! A fleet: every robot on every host, read-only, over zenoh.
//!
//! On each host `frictionmon gateway` ([`gateway`]) publishes, for every robot it finds, under
//! `frictiond/<host>/<robot>/<topic>` ([`keys`]): every `LoopStats` and, decimated to a rate
//! (100 Hz by default), the newest `Telemetry` with the window's extremes ([`window`]) so nothing
//! is lost by decimation; events ([`event`]); and a liveliness token per robot whose stats are
//! fresh. `frictionmon fleet` folds all of it into one row per robot ([`view`]), drawn as a
//! terminal screen ([`screen`]), as text lines or as JSON. Payloads are
//! the recording's JSON (crate `frictiond-record`), so a remote consumer decodes exactly what a
//! local recording holds.
//!
//! Why plain `zenoh` (1.10, `transport_tcp` only: ~280 crates) and not iceoryx2's own zenoh link
//! (`iceoryx2-integrations-zenoh-link-carrier`, ~376 crates with QUIC and TLS): the link carries
//! iceoryx2 services as they are, so a remote reader would open the robot's services themselves,
//! command and setpoint included, and the decimation and the window extremes would have to live
//! elsewhere; the gateway instead publishes only what it derives from the read-only streams.
//!
//! No effect on the loop: the gateway runs at normal priority, keeps off the CPUs the host's
//! frictionds are pinned to ([`affinity`]), reads like any monitor (bounded iceoryx2 buffers)
//! and never waits on the network (zenoh drops what it cannot send; the drops are counted).
//!
//! Bound and guarded ([`session`]): a session listens and connects only on the endpoints given
//! (the gateway's default is `tcp/127.0.0.1:7447`), with zenoh's multicast and gossip scouting
//! off. Read-only by construction: the gateway declares no zenoh subscriber, queryable or
//! querier, so nothing from the network is ever received by it, and it opens no iceoryx2
//! publisher (docs/CONTRACT.md, "The fleet").

pub mod affinity;
pub mod event;
pub mod gateway;
pub mod keys;
pub mod remote;
pub mod screen;
pub mod session;
pub mod view;
pub mod window;

use crate::source::SourceError;

/// Why the gateway or the fleet view failed.
#[derive(Debug, thiserror::Error)]
pub enum FleetError {
    /// Bad options (exit code 2).
    #[error("{0}")]
    Usage(String),
    /// A host or robot name that cannot be a key chunk (exit code 2).
    #[error(transparent)]
    Chunk(#[from] keys::ChunkError),
    /// zenoh failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// A robot's iceoryx2 ports could not be opened.
    #[error(transparent)]
    Source(#[from] SourceError),
}

impl FleetError {
    /// A zenoh error, as text (zenoh's errors are boxed trait objects).
    pub fn zenoh(e: impl std::fmt::Display) -> Self {
        FleetError::Zenoh(e.to_string())
    }

    /// Whether the failure is the user's input (exit code 2).
    pub fn is_usage(&self) -> bool {
        matches!(self, FleetError::Usage(_) | FleetError::Chunk(_))
    }
}

/// This host's name ("localhost" when it cannot be read), for the keys.
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| keys::chunk("host", s).is_ok())
        .unwrap_or_else(|| "localhost".to_string())
}
