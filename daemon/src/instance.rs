//! One daemon per robot: an exclusive `flock` on a per-robot lock file, released by the kernel
//! when the process ends in any way (so a SIGKILLed daemon never blocks its successor).

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::PathBuf;

use rustix::fs::{flock, FlockOperation};

/// Held for the life of the daemon.
pub struct InstanceLock {
    _file: File,
}

/// Why the lock could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum InstanceError {
    /// Another daemon holds it.
    #[error("another frictiond is already running for robot {robot:?} (pid {pid}, lock {path})")]
    Running {
        /// Robot name.
        robot: String,
        /// Pid written by the holder.
        pid: String,
        /// Lock file.
        path: String,
    },
    /// The lock file could not be used.
    #[error("cannot use lock file {path}: {source}")]
    Io {
        /// Lock file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
}

fn lock_path(robot: &str) -> PathBuf {
    std::env::temp_dir().join(format!("frictiond-{robot}.lock"))
}

/// Takes the lock of `robot`.
pub fn acquire(robot: &str) -> Result<InstanceLock, InstanceError> {
    let path = lock_path(robot);
    let shown = path.display().to_string();
    let io = |source| InstanceError::Io {
        path: shown.clone(),
        source,
    };
    let mut file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(io)?;
    if flock(&file, FlockOperation::NonBlockingLockExclusive).is_err() {
        let mut pid = String::new();
        let _ = file.read_to_string(&mut pid);
        return Err(InstanceError::Running {
            robot: robot.into(),
            pid: pid.trim().to_string(),
            path: shown,
        });
    }
    file.set_len(0).map_err(io)?;
    file.rewind().map_err(io)?;
    writeln!(file, "{}", std::process::id()).map_err(io)?;
    Ok(InstanceLock { _file: file })
}
