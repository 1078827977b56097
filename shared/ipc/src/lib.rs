//! frictiond over iceoryx2: the contract's services opened with its QoS ([`services`]), the
//! ports of both sides of a robot ([`bridge`], [`controller`]), the monotonic clock every stamp
//! is on ([`clock`]), the runtime directory of the instance lock ([`rundir`]), and the workaround
//! for the files iceoryx2 0.10 leaves after a kill -9 ([`leftovers`]), with its threads, and the
//! bound on file sizes that keeps a connection of garbage size from hanging a startup
//! ([`file_size`]).

pub mod bridge;
pub mod clock;
pub mod controller;
pub mod file_size;
pub mod leftovers;
pub mod port;
pub mod rundir;
pub mod services;
