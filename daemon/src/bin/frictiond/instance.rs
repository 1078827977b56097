//! One daemon per robot: an exclusive `flock` on a per-robot lock file, released by the kernel
//! when the process ends in any way (so a SIGKILLed daemon never blocks its successor).
//!
//! The lock lives in a directory that no environment variable moves and nobody else can write:
//! `/run/frictiond` for root, `/tmp/frictiond-<uid>` otherwise, created owner-only (0700) and
//! refused when it is a symbolic link, belongs to another user or is writable by others. The
//! file is opened with `O_NOFOLLOW`.

use std::fs::File;
use std::io::{Read, Seek, Write};
use std::os::unix::fs::{DirBuilderExt, MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::Path;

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
    /// The lock directory is not safe to use.
    #[error("lock directory {path}: {reason}")]
    UnsafeDirectory {
        /// The directory.
        path: String,
        /// What is wrong with it.
        reason: String,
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

/// Creates `dir` owner-only if missing and checks that only this user can write into it.
fn ensure_private_dir(dir: &Path) -> Result<(), InstanceError> {
    let shown = dir.display().to_string();
    let unsafe_dir = |reason: String| InstanceError::UnsafeDirectory {
        path: shown.clone(),
        reason,
    };
    match std::fs::DirBuilder::new().mode(0o700).create(dir) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(unsafe_dir(format!("cannot create it: {e}"))),
    }
    let m = std::fs::symlink_metadata(dir).map_err(|e| unsafe_dir(e.to_string()))?;
    if !m.file_type().is_dir() {
        return Err(unsafe_dir("is not a directory (a symbolic link?)".into()));
    }
    let me = rustix::process::geteuid().as_raw();
    if m.uid() != me {
        return Err(unsafe_dir(format!(
            "belongs to uid {}, not to this user (uid {me})",
            m.uid()
        )));
    }
    if m.permissions().mode() & 0o022 != 0 {
        return Err(unsafe_dir(format!(
            "is writable by others (mode {:o}); it must be 0700",
            m.permissions().mode() & 0o777
        )));
    }
    Ok(())
}

/// Takes the lock of `robot` in [`frictiond_ipc::rundir::run_dir`].
pub fn acquire(robot: &str) -> Result<InstanceLock, InstanceError> {
    acquire_in(&frictiond_ipc::rundir::run_dir(), robot)
}

fn acquire_in(dir: &Path, robot: &str) -> Result<InstanceLock, InstanceError> {
    ensure_private_dir(dir)?;
    let path = dir.join(format!("{robot}.lock"));
    let shown = path.display().to_string();
    let io = |source| InstanceError::Io {
        path: shown.clone(),
        source,
    };
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .mode(0o600)
        .custom_flags(rustix::fs::OFlags::NOFOLLOW.bits() as i32)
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn scratch(tag: &str) -> PathBuf {
        std::env::temp_dir().join(format!("frictiond-instance-{}-{tag}", std::process::id()))
    }

    #[test]
    fn a_second_lock_of_the_same_robot_is_refused_and_released_on_drop() {
        let dir = scratch("twice");
        let first = acquire_in(&dir, "r").unwrap();
        let second = acquire_in(&dir, "r");
        assert!(
            matches!(&second, Err(InstanceError::Running { pid, .. }) if *pid == std::process::id().to_string()),
            "{:?}",
            second.err()
        );
        drop(first);
        assert!(acquire_in(&dir, "r").is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn links_and_open_directories_are_refused() {
        let dir = scratch("open");
        std::fs::create_dir(&dir).unwrap();
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o777)).unwrap();
        assert!(matches!(
            acquire_in(&dir, "r"),
            Err(InstanceError::UnsafeDirectory { .. })
        ));
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).unwrap();
        // A lock file that is a symbolic link is not followed.
        std::os::unix::fs::symlink("/etc/hostname", dir.join("r.lock")).unwrap();
        assert!(matches!(
            acquire_in(&dir, "r"),
            Err(InstanceError::Io { .. })
        ));
        let link = scratch("link");
        std::os::unix::fs::symlink(&dir, &link).unwrap();
        assert!(matches!(
            acquire_in(&link, "x"),
            Err(InstanceError::UnsafeDirectory { .. })
        ));
        std::fs::remove_file(&link).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
