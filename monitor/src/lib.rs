//! frictionmon: the monitor of frictiond.
//!
//! Functional core, imperative shell:
//!
//! - [`model`]: pure fold of received `Telemetry` and `LoopStats` into the view model (windowed
//!   percentiles from two cumulative snapshots, sparkline bins, per-joint values, liveness).
//! - [`ui`]: pure rendering of the view model into a ratatui `Frame` (no clock, no I/O), and the
//!   plain one-line status used when stdout is not a terminal.
//! - [`friction`]: the online friction identification against the calibration (ratios, the
//!   drift mask's motors, the live trend).
//! - [`stats`]: the headless summary and its stable JSON (schema in `monitor/README.md`).
//! - [`record`]: the recording format (crate `frictiond-record`): JSON of every payload, its
//!   schemas, the MCAP writer and reader.
//! - [`plot`]: a recording read back and drawn as SVG plots; the workspace's plotting helper.
//! - [`layout`]: the Foxglove layout of a robot (docs/foxglove/).
//! - [`names`]: contract codes to names, duration formatting.
//! - [`fleet`]: every robot on every host over zenoh: the gateway, the keys, the decimation
//!   window, the events and the fleet view.
//! - [`source`] and [`app`]: the shell: iceoryx2 ports, terminal, signals, files, the Foxglove
//!   WebSocket server.

pub mod app;
pub mod fleet;
pub mod friction;
pub mod layout;
pub mod model;
pub mod names;
pub mod plot;
pub mod source;
pub mod stats;
pub mod ui;

pub use frictiond_ipc::clock::now_ns;
pub use frictiond_record as record;
