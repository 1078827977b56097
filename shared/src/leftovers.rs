//! Leftovers of killed iceoryx2 processes that would hang ours, and a bounded startup.
//!
//! iceoryx2 0.10.0 can leave write-only `iox2_*.connection` files in /dev/shm: a process that
//! connects, around a SIGKILL, to a half-registered port of the killed process (a publisher
//! entry whose id and sizes are garbage) creates the connection's shared memory, `ftruncate`s it
//! to a garbage size and returns the error without removing the file: zero bytes when the
//! truncate failed (EINVAL), or a sparse file of exabytes when it succeeded and the mapping
//! failed. Every later open of a zero-size one spins forever: node creation (dead-node cleanup),
//! `try_cleanup_dead_nodes` and `update_connections` all open it; a huge one makes the dead-node
//! cleanup of its receiver fail on every try, and neither is ever removed by iceoryx2.
//! Upstream sources, for removing this workaround once fixed:
//!
//! - `iceoryx2-bb-posix-0.10.0/src/shared_memory.rs`, `SharedMemoryCreationBuilder::create`:
//!   a failed `fd.truncate` leaves the created file behind;
//! - `iceoryx2-cal-0.10.0/src/dynamic_storage/posix_shared_memory.rs`, `Builder::open_impl`:
//!   the `MappingSizeIsZero` arm retries without checking its timeout.
//!
//! Every shared memory object of iceoryx2 is created write-only and made readable once it is
//! initialised, within microseconds to milliseconds. What we do: [`sweep`] removes the
//! write-only ones older than [`STALE_AGE`], whatever their size (their creator died or gave up
//! half-way), before our node is created and then every
//! [`SWEEP_PERIOD`] from a janitor thread ([`start_janitor`]), so a thread of ours stuck in that
//! loop is released within about a second. [`StartupGuard`] ends a startup that still cannot
//! complete, with exit code 1 and the files it was stuck on.
//!
//! ```
//! use std::time::Duration;
//! // Nothing is removed that is not a stale, empty, unreadable iceoryx2 file of ours.
//! let removed = frictiond_shared::leftovers::sweep(Duration::from_secs(1));
//! assert!(removed.iter().all(|p| p.to_string_lossy().contains("iox2")));
//! ```

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, SystemTime};

/// Where POSIX shared memory objects live on Linux.
pub const SHM_DIR: &str = "/dev/shm";
/// An unreadable iceoryx2 file older than this is a leftover, never a creation under way.
pub const STALE_AGE: Duration = Duration::from_secs(1);
/// How often the janitor thread sweeps.
pub const SWEEP_PERIOD: Duration = Duration::from_millis(200);
/// Longest startup (node, cleanup, services, ports) before [`StartupGuard`] gives up.
pub const STARTUP_LIMIT: Duration = Duration::from_secs(5);

/// iceoryx2's file prefix from its global configuration (`iox2_` by default).
fn prefix() -> String {
    iceoryx2::config::Config::global_config()
        .global
        .prefix
        .to_string()
}

fn is_leftover(path: &Path, prefix: &str, min_age: Duration, now: SystemTime) -> bool {
    let named = path
        .file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with(prefix));
    let Ok(m) = std::fs::symlink_metadata(path) else {
        return false;
    };
    let age = m
        .modified()
        .ok()
        .and_then(|t| now.duration_since(t).ok())
        .unwrap_or_default();
    named
        && m.file_type().is_file()
        && m.permissions().mode() & 0o444 == 0
        && m.uid() == rustix::process::geteuid().as_raw()
        && age >= min_age
}

/// The leftovers in [`SHM_DIR`] (ours, unreadable, named with iceoryx2's prefix) at least
/// `min_age` old.
pub fn find(min_age: Duration) -> Vec<PathBuf> {
    let prefix = prefix();
    let now = SystemTime::now();
    std::fs::read_dir(SHM_DIR)
        .map(|dir| {
            dir.filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| is_leftover(p, &prefix, min_age, now))
                .collect()
        })
        .unwrap_or_default()
}

/// Removes the leftovers at least `min_age` old; returns what was removed.
pub fn sweep(min_age: Duration) -> Vec<PathBuf> {
    find(min_age)
        .into_iter()
        .filter(|p| std::fs::remove_file(p).is_ok())
        .collect()
}

/// Starts the janitor thread of this process (once; later calls do nothing). It sweeps every
/// [`SWEEP_PERIOD`] and never touches iceoryx2 itself, so it cannot be caught by the hang.
pub fn start_janitor() {
    static STARTED: AtomicBool = AtomicBool::new(false);
    if STARTED.swap(true, Ordering::SeqCst) {
        return;
    }
    let spawned = std::thread::Builder::new()
        .name("iox2-janitor".into())
        .spawn(|| loop {
            sweep(STALE_AGE);
            std::thread::sleep(SWEEP_PERIOD);
        });
    if spawned.is_err() {
        STARTED.store(false, Ordering::SeqCst);
    }
}

/// The iceoryx2 files this process has open (what a stuck startup is stuck on).
fn open_iceoryx2_files() -> Vec<PathBuf> {
    let prefix = prefix();
    std::fs::read_dir("/proc/self/fd")
        .map(|dir| {
            dir.filter_map(Result::ok)
                .filter_map(|e| std::fs::read_link(e.path()).ok())
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with(&prefix))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// Ends the process with exit code 1 if it is not disarmed (dropped) within the limit, naming
/// the iceoryx2 files open and the leftovers present at that moment.
pub struct StartupGuard {
    done: Arc<AtomicBool>,
}

impl StartupGuard {
    /// Sweeps, starts the janitor and arms a guard of `limit` for `process` (used in messages).
    pub fn arm(process: &'static str, limit: Duration) -> Self {
        for p in sweep(STALE_AGE) {
            eprintln!(
                "{process}: removed a leftover of a killed iceoryx2 process: {}",
                p.display()
            );
        }
        start_janitor();
        let done = Arc::new(AtomicBool::new(false));
        let flag = done.clone();
        let spawned = std::thread::Builder::new()
            .name("startup-guard".into())
            .spawn(move || {
                let start = std::time::Instant::now();
                while start.elapsed() < limit {
                    if flag.load(Ordering::SeqCst) {
                        return;
                    }
                    std::thread::sleep(Duration::from_millis(10));
                }
                if flag.load(Ordering::SeqCst) {
                    return;
                }
                let mut stuck: Vec<String> = open_iceoryx2_files()
                    .iter()
                    .chain(&find(Duration::ZERO))
                    .map(|p| p.display().to_string())
                    .collect();
                stuck.dedup();
                eprintln!(
                    "{process}: iceoryx2 startup did not complete within {limit:?}; files: {}",
                    if stuck.is_empty() {
                        "none open".to_string()
                    } else {
                        stuck.join(", ")
                    }
                );
                std::process::exit(1);
            });
        if let Err(e) = spawned {
            eprintln!("{process}: cannot start the startup guard: {e}");
        }
        Self { done }
    }
}

impl Drop for StartupGuard {
    fn drop(&mut self) {
        self.done.store(true, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::OpenOptionsExt;

    fn file(name: &str, mode: u32, len: u64) -> PathBuf {
        let p = Path::new(SHM_DIR).join(name);
        let f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(mode)
            .open(&p)
            .unwrap();
        f.set_len(len).unwrap();
        p
    }

    #[test]
    fn only_old_unreadable_files_with_the_prefix_are_leftovers() {
        let tag = format!("{}leftover-test-{}", prefix(), std::process::id());
        let empty = file(&format!("{tag}-a.connection"), 0o200, 0);
        // What a truncate to a garbage size that succeeded leaves: sparse, unreadable.
        let huge = file(&format!("{tag}-b.connection"), 0o200, 1 << 60);
        let readable = file(&format!("{tag}-c.connection"), 0o600, 0);
        let other = file(&format!("x{tag}-d.connection"), 0o200, 0);
        let now = SystemTime::now();
        let later = now + Duration::from_secs(2);
        assert!(!is_leftover(&empty, &prefix(), STALE_AGE, now), "too young");
        assert!(is_leftover(&empty, &prefix(), STALE_AGE, later));
        assert!(is_leftover(&huge, &prefix(), STALE_AGE, later));
        for p in [&readable, &other] {
            assert!(!is_leftover(p, &prefix(), STALE_AGE, later), "{}", p.display());
        }
        for p in [empty, huge, readable, other] {
            // A janitor of a process running beside the test may have taken it already.
            let _ = std::fs::remove_file(p);
        }
    }
}
