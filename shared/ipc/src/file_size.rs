//! A bound on the size of every file the process creates, so that iceoryx2 0.10 cannot hang it
//! by initialising a zero-copy connection of garbage size.
//!
//! Seen in CI and in 2 of about 470 local runs of a `daemon_realtime` test (no process killed):
//! frictiond's load subscriber found a publisher entry nobody made in the service's publisher
//! list (a port id with pid 0 whose low bits look like an address, a sample count in the
//! billions) and created the connection to it:
//! `ftruncate` of the `.connection` object to that size succeeds on tmpfs (sparse), the mapping
//! succeeds, and the used-chunk list is then initialised byte by byte for ever, filling RAM page
//! by page (the janitor removes the file, but not the mapping). Where the entry comes from is not
//! found yet. Upstream sources:
//!
//! - `iceoryx2-0.10.0/src/port/subscriber.rs`, `Subscriber::new`: `force_update_connections`
//!   over the publisher list's state;
//! - `iceoryx2-cal-0.10.0/src/zero_copy_connection/used_chunk_list.rs`, `init`: one write per
//!   sample of the sender's `number_of_chunks`, unchecked.
//!
//! With `RLIMIT_FSIZE` at [`SHM_OBJECT_LIMIT`] (and `SIGXFSZ` ignored, so the call fails with
//! `EFBIG` instead of ending the process) the `ftruncate` fails at once: iceoryx2 reports the
//! connection as not established, the port is created, and the zero-size file left behind is a
//! leftover with an impossible port id, removed by the next sweep
//! ([`crate::leftovers::sweep`]). `shared/ipc/tests/file_size.rs` injects such an entry (2^31
//! samples): without the bound the new subscriber took 1.9 s and left a 2 GiB connection, with
//! it the subscriber was created in 0.7 ms. The largest object the contract's services create is a
//! publisher's data segment of about 6 MB (`subscriber_max_buffer_size` 1024 x 8 subscribers x
//! 648 B of Telemetry), far below the bound. Only processes that write no large regular files
//! take it: frictiond's loop, hal-sim, and frictionmon where it does not record.
//!
//! ```
//! use frictiond_ipc::file_size::{bound_file_size, SHM_OBJECT_LIMIT};
//! // In a process of its own (the bound holds for the whole process):
//! let bound = bound_file_size(SHM_OBJECT_LIMIT).expect("RLIMIT_FSIZE");
//! assert!(bound <= SHM_OBJECT_LIMIT);
//! ```

/// Largest file the bounded processes may create [bytes]: 40 x the largest shared memory object
/// of the contract's services, small enough that initialising it takes well under a second.
pub const SHM_OBJECT_LIMIT: u64 = 256 << 20;

/// Why the bound could not be set.
#[derive(Debug, thiserror::Error)]
pub enum BoundFileSizeError {
    /// `SIGXFSZ` could not be ignored (without it, the bound would end the process).
    #[error("cannot ignore SIGXFSZ: {0}")]
    Signal(std::io::Error),
    /// `getrlimit` or `setrlimit(RLIMIT_FSIZE)` failed.
    #[error("cannot set RLIMIT_FSIZE: {0}")]
    Limit(std::io::Error),
}

/// Ignores `SIGXFSZ` and lowers the soft `RLIMIT_FSIZE` to `limit` (or keeps a lower one
/// already set; the hard limit is left, so the process may raise it again). Returns the soft
/// limit now in force [bytes].
pub fn bound_file_size(limit: u64) -> Result<u64, BoundFileSizeError> {
    // SAFETY: SIG_IGN for SIGXFSZ installs no handler code; the previous disposition is not
    // needed.
    if unsafe { libc::signal(libc::SIGXFSZ, libc::SIG_IGN) } == libc::SIG_ERR {
        return Err(BoundFileSizeError::Signal(std::io::Error::last_os_error()));
    }
    let mut current = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes the struct it is given.
    if unsafe { libc::getrlimit(libc::RLIMIT_FSIZE, &mut current) } != 0 {
        return Err(BoundFileSizeError::Limit(std::io::Error::last_os_error()));
    }
    let soft = current.rlim_cur.min(current.rlim_max).min(limit);
    let bounded = libc::rlimit {
        rlim_cur: soft,
        rlim_max: current.rlim_max,
    };
    // SAFETY: setrlimit reads the struct it is given; a soft limit at or below the hard one
    // needs no privilege.
    if unsafe { libc::setrlimit(libc::RLIMIT_FSIZE, &bounded) } != 0 {
        return Err(BoundFileSizeError::Limit(std::io::Error::last_os_error()));
    }
    Ok(soft)
}
