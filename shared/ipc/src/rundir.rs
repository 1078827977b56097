//! Where frictiond keeps its per-robot runtime files: the instance lock.
//!
//! The directory is one that no environment variable moves and nobody else can write:
//! `/run/frictiond` for root, `/tmp/frictiond-<uid>` otherwise (created owner-only by the
//! daemon).

use std::path::PathBuf;

/// The runtime directory of this user.
pub fn run_dir() -> PathBuf {
    let uid = rustix::process::geteuid();
    if uid.is_root() {
        PathBuf::from("/run/frictiond")
    } else {
        PathBuf::from(format!("/tmp/frictiond-{}", uid.as_raw()))
    }
}
