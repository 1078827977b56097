//! The configuration schema (TOML, unknown keys rejected) and its loading.
//!
//! [`load`] parses and validates a file; every rule lives in [`rules`]. A parse
//! error names the key it happened at, a validation error names the key and the rule broken.
//! Per-joint values are written as one number per joint or as one number for all joints.
//!
//! ```
//! use frictiond_model::config::parse;
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/dlr-medical.toml")).unwrap();
//! let valid = parse(&text).unwrap();
//! assert_eq!(valid.config.robot.name, "sim");
//! assert_eq!(valid.config.timing.rate_hz, 3000.0);
//! ```

mod load;
pub mod resolve;
pub mod rules;
mod schema;

pub use load::*;
pub use schema::*;
