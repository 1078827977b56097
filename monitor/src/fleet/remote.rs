//! A robot of another host, read through its gateway: its `LoopStats` as a local subscriber
//! would give them (`frictionmon stats --remote HOST/ROBOT`).

use frictiond_contract::topic::Topic;
use frictiond_contract::LoopStats;
use frictiond_record::decode::decode;
use frictiond_record::Payload;
use zenoh::handlers::{RingChannel, RingChannelHandler};
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

use super::keys::{chunk, topic_key, FleetTopic};
use super::session::{open, Endpoints};
use super::FleetError;

/// Stats buffered between polls (about 3 s at 20 Hz); older ones are dropped.
const BUFFER: usize = 64;

/// `HOST/ROBOT` of `--remote`.
pub fn parse_remote(s: &str) -> Result<(String, String), FleetError> {
    let (host, robot) = s
        .split_once('/')
        .ok_or_else(|| FleetError::Usage(format!("--remote {s:?}: expected HOST/ROBOT")))?;
    chunk("host", host)?;
    chunk("robot", robot)?;
    Ok((host.to_string(), robot.to_string()))
}

/// The stats of one remote robot.
pub struct RemoteStats {
    sub: Subscriber<RingChannelHandler<Sample>>,
    _session: Session,
    /// Messages that were not a `LoopStats`.
    pub bad: u64,
}

impl RemoteStats {
    /// Subscribes to `frictiond/<host>/<robot>/stats` through `endpoints`.
    pub fn open(host: &str, robot: &str, endpoints: &Endpoints) -> Result<Self, FleetError> {
        let session = open(endpoints)?;
        let sub = session
            .declare_subscriber(topic_key(host, robot, FleetTopic::Stats))
            .with(RingChannel::new(BUFFER))
            .wait()
            .map_err(FleetError::zenoh)?;
        Ok(Self {
            sub,
            _session: session,
            bad: 0,
        })
    }

    /// Calls `f` with every `LoopStats` received since the last call; returns how many.
    pub fn drain(&mut self, mut f: impl FnMut(&LoopStats)) -> usize {
        let mut n = 0;
        while let Ok(Some(sample)) = self.sub.try_recv() {
            match decode(Topic::Stats, &sample.payload().to_bytes()) {
                Ok(Payload::Stats(s)) => {
                    f(&s);
                    n += 1;
                }
                _ => self.bad += 1,
            }
        }
        n
    }
}
