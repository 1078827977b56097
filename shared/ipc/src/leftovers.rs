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
//! The garbage ids are recognisable: a port id is a `UniqueSystemId` (seconds, nanoseconds, pid,
//! counter), and these have pid 0, which no process has. A process SIGKILLed while it creates a
//! service leaves the service's static config locked (mode 0600 under
//! `/tmp/iceoryx2/services/`): every later open waits `creation_timeout` and reports
//! `HangsInCreation`, every create reports `AlreadyExists`, for ever, and the dead node's cleanup
//! fails on it. A process SIGKILLed while it writes its node's details or a port or service tag
//! leaves that file locked too: iceoryx2 skips locked files when it lists a dead node's tags, so
//! the node's directory never empties and its cleanup fails on every try
//! (`iceoryx2-0.10.0/src/node/mod.rs`, `remove_stale_resources_impl`); a cleanup that fails
//! half-way also drops the node's monitor, after which iceoryx2 no longer sees the node at all.
//!
//! Every shared memory object of iceoryx2 is created write-only and made readable once it is
//! initialised, and every static config is created 0600 and made read-only once written, within
//! microseconds to milliseconds. A process SIGKILLed while it cleans up a dead node can leave
//! that node's monitor without its context or its state file: iceoryx2 then sees no node, or
//! one forever "cleaning up", and never frees its ports, so the robot's one writer slots stay
//! taken (`iceoryx2-bb-posix-0.10.0/src/process_state.rs`, `ProcessMonitor::state`).
//!
//! What we do: [`sweep`] removes connection files with an
//! impossible port id at once, and the write-only shared memory objects, locked static configs
//! and locked files in node directories once older than [`STALE_AGE`] and open or mapped by no
//! process (their creator died or gave up half-way: a slow or stopped creator still holds its
//! file), and node directories left empty without a monitor; it completes broken monitors as a
//! dead process leaves them, so iceoryx2's own cleanup then removes the node and frees its
//! ports. It runs before our node is created and
//! then every
//! [`SWEEP_PERIOD`] from a janitor thread ([`start_janitor`]), so a thread of ours stuck in that
//! loop is released within about a second. [`StartupGuard`] ends a startup that still cannot
//! complete, with exit code 1 and the files it was stuck on.
//!
//! ```
//! use std::time::Duration;
//! // Nothing is removed that is not a stale, empty, unreadable iceoryx2 file of ours.
//! let removed = frictiond_ipc::leftovers::sweep(Duration::from_secs(1));
//! assert!(removed.iter().all(|p| p.to_string_lossy().contains("iox2")));
//! ```

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, SystemTime};

/// Where POSIX shared memory objects live on Linux.
pub const SHM_DIR: &str = "/dev/shm";
/// iceoryx2's file suffix of a zero-copy connection.
const CONNECTION_SUFFIX: &str = ".connection";
/// iceoryx2's file suffix of a service's static config.
const SERVICE_SUFFIX: &str = ".service";
/// An unreadable iceoryx2 file older than this is a leftover, never a creation under way.
pub const STALE_AGE: Duration = Duration::from_secs(1);
/// How often the janitor thread sweeps.
pub const SWEEP_PERIOD: Duration = Duration::from_millis(200);
/// How often the reaper thread retries the cleanup of dead nodes.
pub const REAP_PERIOD: Duration = Duration::from_secs(1);
/// Longest startup (node, cleanup, services, ports) before [`StartupGuard`] gives up; beyond
/// the retries of the service opens and of a writer slot a dead process still holds.
pub const STARTUP_LIMIT: Duration = Duration::from_secs(10);

/// iceoryx2's file prefix from its global configuration (`iox2_` by default).
fn prefix() -> String {
    iceoryx2::config::Config::global_config()
        .global
        .prefix
        .to_string()
}

/// Whether a port id could have been made by a process: `UniqueSystemId` puts the pid in bits
/// 64..96, and no process has pid 0.
fn is_possible_port_id(id: u128) -> bool {
    (id >> 64) as u32 != 0
}

/// Whether a connection file name (`<prefix><hash>_<sender>_<receiver>.connection`) carries a
/// port id no process can have.
fn names_impossible_port(name: &str) -> bool {
    let Some(stem) = name.strip_suffix(CONNECTION_SUFFIX) else {
        return false;
    };
    let mut ids = stem.rsplit('_').take(2).map(str::parse::<u128>);
    match (ids.next(), ids.next()) {
        (Some(Ok(receiver)), Some(Ok(sender))) => {
            !is_possible_port_id(sender) || !is_possible_port_id(receiver)
        }
        _ => false,
    }
}

/// Which kind of iceoryx2 directory a candidate lives in.
#[derive(Clone, Copy, PartialEq)]
enum Dir {
    /// Shared memory objects: a leftover is write-only.
    Shm,
    /// Static service configs: a leftover is still locked (0600, not yet made read-only).
    Services,
    /// A node's directory (details, port and service tags): a leftover is still locked.
    Node,
    /// The node monitors beside the node directories: a leftover is still write-only (its
    /// node died before its creation completed, so it owns no port or service yet).
    Monitors,
}

/// Whether `m` is this user's and was last modified at least `min_age` before `now`.
fn ours_and_old(m: &std::fs::Metadata, min_age: Duration, now: SystemTime) -> bool {
    m.uid() == rustix::process::geteuid().as_raw()
        && m.modified()
            .ok()
            .and_then(|t| now.duration_since(t).ok())
            .is_some_and(|age| age >= min_age)
}

fn is_leftover(path: &Path, dir: Dir, prefix: &str, min_age: Duration, now: SystemTime) -> bool {
    let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
        return false;
    };
    let Ok(m) = std::fs::symlink_metadata(path) else {
        return false;
    };
    if !name.starts_with(prefix)
        || !m.file_type().is_file()
        || m.uid() != rustix::process::geteuid().as_raw()
    {
        return false;
    }
    let old = ours_and_old(&m, min_age, now);
    let mode = m.permissions().mode() & 0o777;
    match dir {
        Dir::Shm => names_impossible_port(name) || (mode & 0o444 == 0 && old),
        Dir::Services => name.ends_with(SERVICE_SUFFIX) && mode == 0o600 && old,
        Dir::Node => mode == 0o600 && old,
        Dir::Monitors => name.contains(".node_monitor") && mode & 0o444 == 0 && old,
    }
}

/// The node's details file, the one file a node directory holds before the node has ports.
const NODE_DETAILS: &str = "node.details";

fn entries(dir: &Path) -> impl Iterator<Item = PathBuf> {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(Result::ok)
        .map(|e| e.path())
}

/// Node directories at least `min_age` old without a monitor beside them that hold nothing but
/// their details: what a cleanup that failed half-way, or a node killed while it was created,
/// leaves. (One that still holds tags is left: its ports are registered in services.)
fn orphan_node_dirs(
    node_dir: &Path,
    prefix: &str,
    min_age: Duration,
    now: SystemTime,
) -> Vec<PathBuf> {
    let details = format!("{prefix}{NODE_DETAILS}");
    entries(node_dir)
        .filter(|d| {
            let Some(id) = d.file_name().and_then(|n| n.to_str()) else {
                return false;
            };
            let monitor = node_dir.join(format!("{prefix}{id}.node_monitor"));
            std::fs::symlink_metadata(d)
                .is_ok_and(|m| m.file_type().is_dir() && ours_and_old(&m, min_age, now))
                && entries(d).all(|f| f.file_name().is_some_and(|n| *n == *details))
                && !monitor.exists()
        })
        .collect()
}

/// The monitor files of a node (`<prefix><id>.node_monitor`, `..._context`, `..._owner_lock`).
const MONITOR_SUFFIXES: [&str; 3] = [
    ".node_monitor",
    ".node_monitor_context",
    ".node_monitor_owner_lock",
];

/// A node monitor that lost some of its files, all of them at least `min_age` old: the
/// monitor's path (`<prefix><id>.node_monitor`, its state file) and the files it has.
struct BrokenMonitor {
    state: PathBuf,
    files: Vec<PathBuf>,
}

/// Node monitors without their state file, owner lock or context. A cleanup of a dead node that
/// was killed half-way leaves them (seen after kill -9 during startup: the context alone, or
/// the state file and owner lock without the context). iceoryx2 then sees the node as not
/// existing or forever "cleaning up" (`iceoryx2-bb-posix-0.10.0/src/process_state.rs`,
/// `ProcessMonitor::state`), so it never cleans it, and the node's ports keep their slots in
/// the services: a robot's one writer slot stays taken for good. [`sweep`] repairs them.
fn broken_monitors(
    node_dir: &Path,
    prefix: &str,
    min_age: Duration,
    now: SystemTime,
) -> Vec<BrokenMonitor> {
    let mut groups: std::collections::BTreeMap<String, Vec<PathBuf>> = Default::default();
    for p in entries(node_dir) {
        let Some(rest) = p
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_prefix(prefix))
        else {
            continue;
        };
        if let Some(id) = MONITOR_SUFFIXES.iter().find_map(|s| rest.strip_suffix(s)) {
            groups.entry(id.to_string()).or_default().push(p.clone());
        }
    }
    let old_file = |p: &Path| {
        std::fs::symlink_metadata(p)
            .is_ok_and(|m| m.file_type().is_file() && ours_and_old(&m, min_age, now))
    };
    groups
        .into_iter()
        .filter(|(_, files)| {
            files.len() < MONITOR_SUFFIXES.len() && files.iter().all(|f| old_file(f))
        })
        .map(|(id, files)| BrokenMonitor {
            state: node_dir.join(format!("{prefix}{id}{}", MONITOR_SUFFIXES[0])),
            files,
        })
        .collect()
}

/// Completes a broken monitor as a dead process's: state file and owner lock empty and
/// unlocked (0600), context with a process id that is no one's (0400, as iceoryx2 leaves it
/// once initialised). iceoryx2 then sees the node dead and its own cleanup removes the node,
/// its ports' slots and the monitor (the reaper thread retries it every second).
fn repair_monitor(m: &BrokenMonitor) -> Vec<PathBuf> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let mut created = Vec::new();
    for (suffix, mode, content) in [
        (MONITOR_SUFFIXES[0], 0o600, &[][..]),
        (MONITOR_SUFFIXES[2], 0o600, &[][..]),
        (MONITOR_SUFFIXES[1], 0o400, &[0u8; 16][..]),
    ] {
        let mut path = m.state.clone().into_os_string();
        path.push(&suffix[MONITOR_SUFFIXES[0].len()..]);
        let path = PathBuf::from(path);
        if m.files.contains(&path) {
            continue;
        }
        let made = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(mode)
            .open(&path)
            .and_then(|mut f| f.write_all(content));
        if made.is_ok() {
            created.push(path);
        }
    }
    created
}

/// The leftovers (ours, named with iceoryx2's prefix): in [`SHM_DIR`] connection files with an
/// impossible port id, and write-only objects at least `min_age` old; in iceoryx2's service
/// directory, static configs still locked at least `min_age` after their creation; in its node
/// directory, write-only monitors and locked files in node directories.
pub fn find(min_age: Duration) -> Vec<PathBuf> {
    let prefix = prefix();
    let now = SystemTime::now();
    let global = &iceoryx2::config::Config::global_config().global;
    let services = PathBuf::from(global.service_dir().to_string());
    let nodes = PathBuf::from(global.node_dir().to_string());
    let mut dirs = vec![
        (PathBuf::from(SHM_DIR), Dir::Shm),
        (services, Dir::Services),
        (nodes.clone(), Dir::Monitors),
    ];
    dirs.extend(entries(&nodes).map(|d| (d, Dir::Node)));
    dirs.into_iter()
        .flat_map(|(path, dir)| {
            entries(&path)
                .filter(|p| is_leftover(p, dir, &prefix, min_age, now))
                .collect::<Vec<_>>()
        })
        .collect()
}

/// The files some process has open or mapped (from /proc; what this user may see).
fn files_in_use() -> std::collections::HashSet<PathBuf> {
    let mut used = std::collections::HashSet::new();
    for proc_dir in entries(Path::new("/proc")) {
        let is_pid = proc_dir
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.bytes().all(|b| b.is_ascii_digit()));
        if !is_pid {
            continue;
        }
        used.extend(entries(&proc_dir.join("fd")).filter_map(|fd| std::fs::read_link(fd).ok()));
        if let Ok(maps) = std::fs::read_to_string(proc_dir.join("maps")) {
            used.extend(
                maps.lines()
                    .filter_map(|l| l.split_whitespace().nth(5))
                    .map(PathBuf::from),
            );
        }
    }
    used
}

/// Removes the leftovers at least `min_age` old that no process has open or mapped (those with
/// an impossible port id whatever), then the node directories that were left empty and
/// unmonitored, and repairs broken node monitors no process holds ([`broken_monitors`]);
/// returns what was removed or created.
pub fn sweep(min_age: Duration) -> Vec<PathBuf> {
    let candidates = find(min_age);
    let nodes = PathBuf::from(
        iceoryx2::config::Config::global_config()
            .global
            .node_dir()
            .to_string(),
    );
    let broken = broken_monitors(&nodes, &prefix(), min_age, SystemTime::now());
    let in_use = if candidates.is_empty() && broken.is_empty() {
        Default::default()
    } else {
        files_in_use()
    };
    let mut removed: Vec<PathBuf> = candidates
        .into_iter()
        .filter(|p| {
            let impossible = p
                .file_name()
                .and_then(|n| n.to_str())
                .is_some_and(names_impossible_port);
            impossible || !in_use.contains(p)
        })
        .filter(|p| std::fs::remove_file(p).is_ok())
        .collect();
    for m in &broken {
        if m.files.iter().all(|f| !in_use.contains(f)) {
            removed.extend(repair_monitor(m));
        }
    }
    let details = format!("{}{NODE_DETAILS}", prefix());
    removed.extend(
        orphan_node_dirs(&nodes, &prefix(), min_age, SystemTime::now())
            .into_iter()
            .filter(|d| {
                let _ = std::fs::remove_file(d.join(&details));
                std::fs::remove_dir(d).is_ok()
            }),
    );
    removed
}

/// Starts the janitor and the reaper threads of this process (once; later calls do nothing).
/// The janitor sweeps every [`SWEEP_PERIOD`] and never calls iceoryx2, so it cannot be caught
/// by the hang (and frees a thread that is). The reaper retries the cleanup of dead nodes every
/// [`REAP_PERIOD`]: iceoryx2 cleans dead nodes only when a node is created, and a cleanup that
/// met a leftover fails and must be tried again once the janitor removed it.
pub fn start_janitor() {
    static STARTED: AtomicBool = AtomicBool::new(false);
    if STARTED.swap(true, Ordering::SeqCst) {
        return;
    }
    let janitor = spawn_background("iox2-janitor", || loop {
        sweep(STALE_AGE);
        std::thread::sleep(SWEEP_PERIOD);
    });
    let reaper = spawn_background("iox2-reaper", || loop {
        std::thread::sleep(REAP_PERIOD);
        reap_dead_nodes();
    });
    for (name, spawned) in [("janitor", janitor.err()), ("reaper", reaper.err())] {
        if let Some(e) = spawned {
            eprintln!("cannot start the iceoryx2 {name} thread: {e}");
        }
    }
}

/// Spawns a housekeeping thread at normal priority (SCHED_OTHER, nice 0). A thread inherits
/// the policy and CPU of its creator: under `chrt -f` or after the creator went real time, a
/// sweep of /proc would otherwise hold off the control loop on its own CPU for milliseconds.
fn spawn_background<F>(name: &str, body: F) -> std::io::Result<std::thread::JoinHandle<()>>
where
    F: FnOnce() + Send + 'static,
{
    use thread_priority::{
        set_thread_priority_and_policy, thread_native_id, NormalThreadSchedulePolicy,
        ThreadPriority, ThreadSchedulePolicy,
    };
    // The thread blocks every signal (it inherits its creator's mask, set here around the
    // spawn): a SIGINT for the process then reaches a thread of the application, such as a C
    // bridge's that waits in `frictiond_bridge_wait_command`, not the janitor.
    // SAFETY: sigfillset fills a local set; pthread_sigmask changes the calling thread's mask
    // and is restored right after the spawn.
    let mut all: libc::sigset_t = unsafe { std::mem::zeroed() };
    let mut old: libc::sigset_t = unsafe { std::mem::zeroed() };
    unsafe {
        libc::sigfillset(&mut all);
        libc::pthread_sigmask(libc::SIG_BLOCK, &all, &mut old);
    }
    let spawned = std::thread::Builder::new()
        .name(name.into())
        .spawn(move || {
            // Lowering one's own policy needs no privilege; should it fail anyway, the thread
            // still does its work, only at its creator's priority.
            let _ = set_thread_priority_and_policy(
                thread_native_id(),
                ThreadPriority::Min,
                ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Other),
            );
            body()
        });
    // SAFETY: restores the mask saved above on the same thread.
    unsafe {
        libc::pthread_sigmask(libc::SIG_SETMASK, &old, std::ptr::null_mut());
    }
    spawned
}

/// Removes what dead nodes left, as node creation does; returns how many were cleaned.
pub fn reap_dead_nodes() -> usize {
    use iceoryx2::node::{Node, NodeState};
    use iceoryx2::prelude::{ipc, CallbackProgression};
    let mut cleaned = 0;
    let _ = Node::<ipc::Service>::list(iceoryx2::config::Config::global_config(), |state| {
        if let NodeState::Dead(view) = state {
            cleaned += usize::from(view.try_remove_stale_resources().is_ok());
        }
        CallbackProgression::Continue
    });
    cleaned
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
    /// Starts the janitor and arms a guard of `limit` for `process` (named in the message).
    pub fn arm(process: &'static str, limit: Duration) -> Self {
        start_janitor();
        let done = Arc::new(AtomicBool::new(false));
        let flag = done.clone();
        let spawned = spawn_background("startup-guard", move || {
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
    #[test]
    fn background_threads_leave_signals_to_the_application() {
        fn blocked_here() -> u64 {
            let status = std::fs::read_to_string("/proc/thread-self/status").unwrap_or_default();
            let mask = status.lines().find_map(|l| l.strip_prefix("SigBlk:"));
            mask.and_then(|m| u64::from_str_radix(m.trim(), 16).ok())
                .unwrap_or(0)
        }
        let (tx, rx) = std::sync::mpsc::channel();
        super::spawn_background("sigmask-test", move || {
            let _ = tx.send(blocked_here());
        })
        .expect("spawn");
        let mask = rx.recv().expect("the thread reports its mask");
        let (sigint, sigterm) = (1u64 << (libc::SIGINT - 1), 1u64 << (libc::SIGTERM - 1));
        assert_eq!(mask & (sigint | sigterm), sigint | sigterm, "{mask:#x}");
        // The creator's own mask is restored.
        assert_eq!(blocked_here() & (sigint | sigterm), 0);
    }

    #[test]
    fn port_ids_with_pid_0_are_impossible() {
        let real = 396141138714016119109231576769u128; // seen in /dev/shm: pid in bits 64..96
        assert!(is_possible_port_id(real));
        assert!(!is_possible_port_id(94545938396773)); // a heap address read as an id
        let name = |s: u128, r: u128| format!("iox2_b9fc73e5c1f6_{s}_{r}.connection");
        assert!(names_impossible_port(&name(94545938396773, real)));
        assert!(names_impossible_port(&name(real, 7)));
        assert!(!names_impossible_port(&name(real, real)));
        assert!(!names_impossible_port("iox2_b9fc73e5c1f6_x_y.connection"));
        assert!(!names_impossible_port("iox2_1234_5.data_segment"));
    }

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
    fn broken_monitors_are_completed_as_a_dead_process_would_leave_them() {
        let dir = std::env::temp_dir().join(format!("monitors-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let pre = prefix();
        let touch = |id: &str, suffix: &str| {
            let p = dir.join(format!("{pre}{id}{suffix}"));
            std::fs::write(&p, b"").unwrap();
            p
        };
        // Complete (a dead node iceoryx2 can clean, or a live one): left alone.
        for s in MONITOR_SUFFIXES {
            touch("111", s);
        }
        // The context alone; state file and owner lock without the context.
        touch("222", ".node_monitor_context");
        touch("333", ".node_monitor");
        touch("333", ".node_monitor_owner_lock");
        let now = SystemTime::now();
        assert!(
            broken_monitors(&dir, &pre, STALE_AGE, now).is_empty(),
            "too young"
        );
        let broken = broken_monitors(&dir, &pre, STALE_AGE, now + Duration::from_secs(2));
        let ids: Vec<String> = broken
            .iter()
            .map(|m| m.state.display().to_string())
            .collect();
        assert_eq!(broken.len(), 2, "{ids:?}");
        for m in &broken {
            repair_monitor(m);
        }
        for id in ["222", "333"] {
            for s in MONITOR_SUFFIXES {
                let p = dir.join(format!("{pre}{id}{s}"));
                assert!(p.exists(), "{} created", p.display());
            }
        }
        let context =
            std::fs::metadata(dir.join(format!("{pre}333.node_monitor_context"))).unwrap();
        assert_eq!(context.len(), 16, "a process id no one has");
        assert_eq!(context.permissions().mode() & 0o777, 0o400, "initialised");
        let later = now + Duration::from_secs(2);
        assert!(
            broken_monitors(&dir, &pre, STALE_AGE, later).is_empty(),
            "complete now"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_file_a_process_still_holds_is_not_swept() {
        let p = file(
            &format!("{}held-test-{}.connection", prefix(), std::process::id()),
            0o200,
            0,
        );
        let held = std::fs::OpenOptions::new().write(true).open(&p).unwrap();
        held.set_modified(SystemTime::now() - Duration::from_secs(10))
            .unwrap();
        assert!(find(STALE_AGE).contains(&p), "old enough");
        assert!(!sweep(STALE_AGE).contains(&p), "but held open");
        drop(held);
        assert!(sweep(STALE_AGE).contains(&p), "no longer held");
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
        let leftover = |p: &Path, at| is_leftover(p, Dir::Shm, &prefix(), STALE_AGE, at);
        assert!(!leftover(&empty, now), "too young");
        assert!(leftover(&empty, later));
        assert!(leftover(&huge, later));
        for p in [&readable, &other] {
            assert!(!leftover(p, later), "{}", p.display());
        }
        // In the service directory: a static config still locked (0600), not a final one.
        let locked = file(&format!("{tag}-e.service"), 0o600, 0);
        let done = file(&format!("{tag}-f.service"), 0o400, 0);
        let service = |p: &Path, at| is_leftover(p, Dir::Services, &prefix(), STALE_AGE, at);
        assert!(service(&locked, later) && !service(&locked, now));
        assert!(!service(&done, later) && !service(&readable, later));
        for p in [locked, done] {
            let _ = std::fs::remove_file(p);
        }
        for p in [empty, huge, readable, other] {
            // A janitor of a process running beside the test may have taken it already.
            let _ = std::fs::remove_file(p);
        }
    }
}
