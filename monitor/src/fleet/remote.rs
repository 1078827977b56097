//! A robot of another host, read through its gateway (`--remote HOST/ROBOT`): its `LoopStats`
//! and its decimated `Telemetry` as a [`Feed`], so `live`, `stats`, `record` and `serve` run on it
//! as on a local robot.

use std::cell::Cell;

use frictiond_record::decode::decode;
use frictiond_record::Payload;
use zenoh::handlers::{RingChannel, RingChannelHandler};
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

use super::keys::{chunk, parse, ROOT};
use super::session::{open, Endpoints};
use super::FleetError;
use crate::source::Feed;
use frictiond_contract::topic::Topic;

/// Messages buffered between polls (10 s of 100 Hz telemetry and 20 Hz stats); older ones are
/// dropped, never waited for.
const BUFFER: usize = 1200;

/// `HOST/ROBOT` of `--remote`.
pub fn parse_remote(s: &str) -> Result<(String, String), FleetError> {
    let (host, robot) = s
        .split_once('/')
        .ok_or_else(|| FleetError::Usage(format!("--remote {s:?}: expected HOST/ROBOT")))?;
    chunk("host", host)?;
    chunk("robot", robot)?;
    Ok((host.to_string(), robot.to_string()))
}

/// One remote robot's stats and telemetry.
pub struct RemoteFeed {
    sub: Subscriber<RingChannelHandler<Sample>>,
    _session: Session,
    bad: Cell<u64>,
}

impl RemoteFeed {
    /// Subscribes to `frictiond/<host>/<robot>/*` through `endpoints`.
    pub fn open(host: &str, robot: &str, endpoints: &Endpoints) -> Result<Self, FleetError> {
        let session = open(endpoints)?;
        let sub = session
            .declare_subscriber(format!("{ROOT}/{host}/{robot}/*"))
            .with(RingChannel::new(BUFFER))
            .wait()
            .map_err(FleetError::zenoh)?;
        Ok(Self {
            sub,
            _session: session,
            bad: Cell::new(0),
        })
    }

    /// Messages of the stats or telemetry keys that did not decode.
    pub fn bad_messages(&self) -> u64 {
        self.bad.get()
    }
}

impl Feed for RemoteFeed {
    fn drain_payloads(&self, f: &mut dyn FnMut(Payload, Option<u128>)) -> usize {
        let mut n = 0;
        while let Ok(Some(sample)) = self.sub.try_recv() {
            let topic = match parse(sample.key_expr().as_str()) {
                Some((_, _, Some(super::keys::FleetTopic::Stats))) => Topic::Stats,
                Some((_, _, Some(super::keys::FleetTopic::Telemetry))) => Topic::Telemetry,
                _ => continue,
            };
            match decode(topic, &sample.payload().to_bytes()) {
                Ok(p) => {
                    f(p, None);
                    n += 1;
                }
                Err(_) => self.bad.set(self.bad.get() + 1),
            }
        }
        n
    }
}
