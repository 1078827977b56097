//! The frictiond contract (docs/CONTRACT.md): the payloads every process exchanges, their codes,
//! the histogram's bucket edges, the reasons a sample is rejected, and the services with their
//! names and QoS. Plain data and arithmetic: no iceoryx2 ports (those are `frictiond-ipc`), no
//! robot model (`frictiond-model`).
//!
//! ```
//! use frictiond_contract::{SensorSample, ABI_VERSION, MAX_JOINTS};
//! let mut s = SensorSample::zeroed();
//! s.n_joints = MAX_JOINTS as u32;
//! assert_eq!(s.abi_version, ABI_VERSION);
//! ```

// The derive names paths from the crate root, also inside this crate.
extern crate self as frictiond_contract;

pub mod fields;
pub mod histogram;
pub mod names;
mod payloads;
mod reject;
pub mod topic;

pub use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
pub use payloads::*;
pub use reject::{LoadReject, RejectReason, SetpointReject};
