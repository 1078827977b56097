//! Status codes of every call, their names, and the message of the last failure on a thread.

use std::cell::RefCell;
use std::ffi::{c_char, CStr, CString};

use frictiond_ipc::port::PortError;
use frictiond_ipc::services::OpenServiceError;

/// Success.
pub const FRICTIOND_BRIDGE_OK: i32 = 0;
/// `frictiond_bridge_wait_command`: no command answering the sample came within the timeout.
pub const FRICTIOND_BRIDGE_TIMEOUT: i32 = 1;
/// `frictiond_bridge_newest_command`: no command came since the last call.
pub const FRICTIOND_BRIDGE_NO_COMMAND: i32 = 2;
/// `frictiond_bridge_newest_command`: the newest command is an ACTIVE one for an older sample
/// than the two newest published; it must not act (docs/CONTRACT.md, "Fresh commands").
pub const FRICTIOND_BRIDGE_STALE: i32 = 3;
/// `frictiond_bridge_wait_command`: a signal interrupted the wait.
pub const FRICTIOND_BRIDGE_INTERRUPTED: i32 = 4;
/// A null pointer, an invalid robot name or mode, or a sample of another ABI version.
pub const FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT: i32 = -1;
/// A service of the robot exists with another payload type, size or QoS than the contract's
/// (another ABI version, or a process that created it by hand).
pub const FRICTIOND_BRIDGE_ERR_INCOMPATIBLE: i32 = -2;
/// The robot's sensor stream already has its one writer: another bridge or hal-sim runs for it.
pub const FRICTIOND_BRIDGE_ERR_WRITER_TAKEN: i32 = -3;
/// The iceoryx2 node could not be created (permissions of /dev/shm or /tmp/iceoryx2?).
pub const FRICTIOND_BRIDGE_ERR_NODE: i32 = -4;
/// A service could not be opened or created in time.
pub const FRICTIOND_BRIDGE_ERR_OPEN_TIMEOUT: i32 = -5;
/// iceoryx2 failed to create a port, or to send, receive or wait.
pub const FRICTIOND_BRIDGE_ERR_PORT: i32 = -6;
/// An internal error of the SDK (a bug: please report the message).
pub const FRICTIOND_BRIDGE_ERR_INTERNAL: i32 = -7;

/// The name of status `status`, such as `"FRICTIOND_BRIDGE_ERR_WRITER_TAKEN"`, or
/// `"FRICTIOND_BRIDGE_UNKNOWN_STATUS"`; a static string.
pub fn name(status: i32) -> &'static CStr {
    match status {
        FRICTIOND_BRIDGE_OK => c"FRICTIOND_BRIDGE_OK",
        FRICTIOND_BRIDGE_TIMEOUT => c"FRICTIOND_BRIDGE_TIMEOUT",
        FRICTIOND_BRIDGE_NO_COMMAND => c"FRICTIOND_BRIDGE_NO_COMMAND",
        FRICTIOND_BRIDGE_STALE => c"FRICTIOND_BRIDGE_STALE",
        FRICTIOND_BRIDGE_INTERRUPTED => c"FRICTIOND_BRIDGE_INTERRUPTED",
        FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT => c"FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT",
        FRICTIOND_BRIDGE_ERR_INCOMPATIBLE => c"FRICTIOND_BRIDGE_ERR_INCOMPATIBLE",
        FRICTIOND_BRIDGE_ERR_WRITER_TAKEN => c"FRICTIOND_BRIDGE_ERR_WRITER_TAKEN",
        FRICTIOND_BRIDGE_ERR_NODE => c"FRICTIOND_BRIDGE_ERR_NODE",
        FRICTIOND_BRIDGE_ERR_OPEN_TIMEOUT => c"FRICTIOND_BRIDGE_ERR_OPEN_TIMEOUT",
        FRICTIOND_BRIDGE_ERR_PORT => c"FRICTIOND_BRIDGE_ERR_PORT",
        FRICTIOND_BRIDGE_ERR_INTERNAL => c"FRICTIOND_BRIDGE_ERR_INTERNAL",
        _ => c"FRICTIOND_BRIDGE_UNKNOWN_STATUS",
    }
}

/// Every status, for tests and documentation.
pub const ALL: [i32; 12] = [
    FRICTIOND_BRIDGE_OK,
    FRICTIOND_BRIDGE_TIMEOUT,
    FRICTIOND_BRIDGE_NO_COMMAND,
    FRICTIOND_BRIDGE_STALE,
    FRICTIOND_BRIDGE_INTERRUPTED,
    FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT,
    FRICTIOND_BRIDGE_ERR_INCOMPATIBLE,
    FRICTIOND_BRIDGE_ERR_WRITER_TAKEN,
    FRICTIOND_BRIDGE_ERR_NODE,
    FRICTIOND_BRIDGE_ERR_OPEN_TIMEOUT,
    FRICTIOND_BRIDGE_ERR_PORT,
    FRICTIOND_BRIDGE_ERR_INTERNAL,
];

/// Why a call failed: a status below 0 and a message for people.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Failure {
    /// One of the `FRICTIOND_BRIDGE_ERR_*` codes.
    pub status: i32,
    /// What failed, with the service and iceoryx2's words.
    pub message: String,
}

impl Failure {
    /// A failure of `status` saying `message`.
    pub fn new(status: i32, message: impl Into<String>) -> Self {
        Self {
            status,
            message: message.into(),
        }
    }
}

impl From<PortError> for Failure {
    fn from(e: PortError) -> Self {
        let status = match &e {
            PortError::Service(s) => match s {
                OpenServiceError::InvalidName { .. } => FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT,
                OpenServiceError::Incompatible { .. } => FRICTIOND_BRIDGE_ERR_INCOMPATIBLE,
                OpenServiceError::WriterTaken { .. } => FRICTIOND_BRIDGE_ERR_WRITER_TAKEN,
                OpenServiceError::Node { .. } => FRICTIOND_BRIDGE_ERR_NODE,
                OpenServiceError::Timeout { .. } => FRICTIOND_BRIDGE_ERR_OPEN_TIMEOUT,
                OpenServiceError::Writer { .. } => FRICTIOND_BRIDGE_ERR_PORT,
            },
            PortError::Port { .. } => FRICTIOND_BRIDGE_ERR_PORT,
        };
        Self::new(status, e.to_string())
    }
}

impl From<OpenServiceError> for Failure {
    fn from(e: OpenServiceError) -> Self {
        PortError::from(e).into()
    }
}

thread_local! {
    static LAST: RefCell<CString> = RefCell::new(CString::default());
}

/// Keeps `f`'s message as this thread's last error and returns its status.
pub fn record(f: Failure) -> i32 {
    let text = format!("{}: {}", name(f.status).to_string_lossy(), f.message).replace('\0', " ");
    LAST.with(|l| *l.borrow_mut() = CString::new(text).unwrap_or_default());
    f.status
}

/// This thread's last error message; valid until the next failing call on this thread.
pub fn last() -> *const c_char {
    LAST.with(|l| l.borrow().as_ptr())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test code
    use super::*;

    #[test]
    fn every_status_has_its_own_name() {
        let names: std::collections::BTreeSet<&str> =
            ALL.iter().map(|&s| name(s).to_str().unwrap()).collect();
        assert_eq!(names.len(), ALL.len());
        assert!(!names.contains("FRICTIOND_BRIDGE_UNKNOWN_STATUS"));
        assert_eq!(name(42), c"FRICTIOND_BRIDGE_UNKNOWN_STATUS");
        assert!(ALL
            .iter()
            .all(|&s| (s < 0) == name(s).to_str().unwrap().contains("_ERR_")));
    }
}
