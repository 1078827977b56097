//! frictiond's bridge SDK: a C library (`libfrictiond_bridge.so` and `.a`, header
//! `sdk/include/frictiond_bridge.h`) that hides iceoryx2 from a hardware bridge written in C or
//! C++. Five calls: open a robot's bridge ports with the contract's QoS, publish a sample (and
//! notify), wait for the command answering a seq, read the newest command, close. Every call
//! returns a status code (`frictiond_bridge_status_name` names it,
//! `frictiond_bridge_last_error` says what failed); no call panics into C.
//!
//! Thread safety: a handle belongs to the thread that opened it (iceoryx2's `ipc` ports are
//! single-threaded); handles of different robots are independent. `frictiond_bridge_status_name`
//! and `frictiond_bridge_last_error` may be called from any thread.
//!
//! The same in Rust, on the types behind the C functions:
//!
//! ```no_run
//! use frictiond_bridge::handle::{Bridge, Mode, Waited};
//! use frictiond_contract::{SensorSample, ABI_VERSION, MAX_JOINTS};
//! let mut bridge = Bridge::open("sim", Mode::Lockstep).unwrap();
//! let sample = SensorSample {
//!     abi_version: ABI_VERSION,
//!     n_joints: MAX_JOINTS as u32,
//!     seq: 1,
//!     ..SensorSample::default()
//! };
//! bridge.publish(&sample).unwrap();
//! match bridge.wait_command(1, Some(std::time::Duration::from_secs(1))).unwrap() {
//!     Waited::Command(c) => println!("mode {} u_m {:?}", c.mode, c.u_m),
//!     Waited::Timeout | Waited::Interrupted => println!("no answer"),
//! }
//! ```
//!
//! sdk/README.md is the vendor's guide; examples/c/bridge.c a complete bridge.

pub mod ffi;
pub mod handle;
pub mod status;
