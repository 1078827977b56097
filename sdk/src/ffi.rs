//! The C functions of `sdk/include/frictiond_bridge.h`: null checks, status codes, no unwinding
//! into C.

use std::ffi::{c_char, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Duration;

use frictiond_contract::{SensorSample, TorqueCommand, ABI_VERSION};

use crate::handle::{Bridge, Mode, Newest, Waited};
use crate::status::{self, Failure, *};

/// `frictiond_bridge_open` mode: one command per sample, awaited with
/// `frictiond_bridge_wait_command` (pair with `frictiond run --timing lockstep`).
pub const FRICTIOND_BRIDGE_LOCKSTEP: u32 = 0;
/// `frictiond_bridge_open` mode: a fixed hardware period, the newest command each tick with
/// `frictiond_bridge_newest_command` (pair with `--timing sample` or `period`).
pub const FRICTIOND_BRIDGE_REALTIME: u32 = 1;
/// `frictiond_bridge_wait_command` timeout: wait without limit.
pub const FRICTIOND_BRIDGE_WAIT_FOREVER: u64 = u64::MAX;

/// An open bridge of one robot (opaque). Use it from the thread that opened it only.
pub struct FrictiondBridge(Bridge);

/// Runs `f`, turning a failure into its status (and this thread's last error) and a panic into
/// `FRICTIOND_BRIDGE_ERR_INTERNAL`.
fn guarded(f: impl FnOnce() -> Result<i32, Failure>) -> i32 {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(s)) => s,
        Ok(Err(failure)) => status::record(failure),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            status::record(Failure::new(FRICTIOND_BRIDGE_ERR_INTERNAL, what))
        }
    }
}

fn null(what: &str) -> Failure {
    Failure::new(
        FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT,
        format!("{what} is NULL"),
    )
}

/// The handle behind `bridge`, when neither it nor `out` is NULL.
///
/// # Safety
/// `bridge` is NULL or a handle from `frictiond_bridge_open` that is not closed.
unsafe fn handle_with_out<'a>(
    bridge: *mut FrictiondBridge,
    out: *mut TorqueCommand,
) -> Result<&'a mut FrictiondBridge, Failure> {
    // SAFETY: NULL or valid, as the caller promises.
    let b = unsafe { bridge.as_mut() }.ok_or_else(|| null("bridge"))?;
    if out.is_null() {
        return Err(null("out"));
    }
    Ok(b)
}

/// Opens the bridge ports of robot `robot` (service names `frictiond/<robot>/*`) in `mode`
/// (`FRICTIOND_BRIDGE_LOCKSTEP` or `FRICTIOND_BRIDGE_REALTIME`) and stores the handle in `*out`.
/// frictiond may start before or after. Fails with `FRICTIOND_BRIDGE_ERR_WRITER_TAKEN` while
/// another bridge runs for the robot.
///
/// # Safety
/// `robot` is a NUL-terminated string, `out` points to writable storage for a pointer.
#[no_mangle]
pub unsafe extern "C" fn frictiond_bridge_open(
    robot: *const c_char,
    mode: u32,
    out: *mut *mut FrictiondBridge,
) -> i32 {
    guarded(|| {
        if out.is_null() {
            return Err(null("out"));
        }
        if robot.is_null() {
            return Err(null("robot"));
        }
        // SAFETY: non-null and NUL-terminated, as the caller promises.
        let robot = unsafe { CStr::from_ptr(robot) }.to_str().map_err(|_| {
            Failure::new(FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT, "robot is not UTF-8")
        })?;
        let valid = (1..=64).contains(&robot.len())
            && robot
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !valid {
            return Err(Failure::new(
                FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT,
                format!("robot {robot:?} is not 1 to 64 characters of A-Z a-z 0-9 - _"),
            ));
        }
        let mode = match mode {
            FRICTIOND_BRIDGE_LOCKSTEP => Mode::Lockstep,
            FRICTIOND_BRIDGE_REALTIME => Mode::RealTime,
            other => {
                return Err(Failure::new(
                    FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT,
                    format!("mode {other} is neither FRICTIOND_BRIDGE_LOCKSTEP (0) nor FRICTIOND_BRIDGE_REALTIME (1)"),
                ))
            }
        };
        let bridge = Box::new(FrictiondBridge(Bridge::open(robot, mode)?));
        // SAFETY: `out` is writable, as the caller promises.
        unsafe { out.write(Box::into_raw(bridge)) };
        Ok(FRICTIOND_BRIDGE_OK)
    })
}

/// Publishes `*sample` on the sensor stream and raises the sensor event: frictiond wakes.
/// `sample->abi_version` must be `FRICTIOND_ABI_VERSION`; seqs count up by one per hardware
/// cycle from 1. Copies 152 bytes; no allocation.
///
/// # Safety
/// `bridge` comes from `frictiond_bridge_open` and is not closed; `sample` points to a sample.
#[no_mangle]
pub unsafe extern "C" fn frictiond_bridge_publish(
    bridge: *mut FrictiondBridge,
    sample: *const SensorSample,
) -> i32 {
    guarded(|| {
        // SAFETY: valid pointers or NULL, as the caller promises.
        let (Some(b), Some(s)) = (unsafe { bridge.as_mut() }, unsafe { sample.as_ref() }) else {
            return Err(null(if bridge.is_null() { "bridge" } else { "sample" }));
        };
        b.0.publish(s)?;
        Ok(FRICTIOND_BRIDGE_OK)
    })
}

/// Lockstep: waits up to `timeout_ns` (`FRICTIOND_BRIDGE_WAIT_FOREVER`: without limit) for the
/// command answering sample `seq` and copies it to `*out`: `FRICTIOND_BRIDGE_OK`. Once frictiond
/// has answered this bridge, a HOLD or FAULT of another seq also ends the wait with
/// `FRICTIOND_BRIDGE_OK` (`out->seq` then differs: apply it, they act at once). ACTIVE commands
/// of other samples are skipped. `FRICTIOND_BRIDGE_TIMEOUT` when nothing answered in time,
/// `FRICTIOND_BRIDGE_INTERRUPTED` when a signal ended the wait.
///
/// # Safety
/// `bridge` comes from `frictiond_bridge_open` and is not closed; `out` points to writable
/// storage for a command.
#[no_mangle]
pub unsafe extern "C" fn frictiond_bridge_wait_command(
    bridge: *mut FrictiondBridge,
    seq: u64,
    timeout_ns: u64,
    out: *mut TorqueCommand,
) -> i32 {
    guarded(|| {
        // SAFETY: a valid handle or NULL, as the caller promises.
        let b = unsafe { handle_with_out(bridge, out) }?;
        let timeout =
            (timeout_ns != FRICTIOND_BRIDGE_WAIT_FOREVER).then(|| Duration::from_nanos(timeout_ns));
        Ok(match b.0.wait_command(seq, timeout)? {
            Waited::Command(c) => {
                // SAFETY: `out` is writable, as the caller promises.
                unsafe { out.write(c) };
                FRICTIOND_BRIDGE_OK
            }
            Waited::Timeout => FRICTIOND_BRIDGE_TIMEOUT,
            Waited::Interrupted => FRICTIOND_BRIDGE_INTERRUPTED,
        })
    })
}

/// Real time: copies the newest command received since the last call to `*out`, never blocks.
/// `FRICTIOND_BRIDGE_OK`: it is fresh and may act (HOLD and FAULT always; ACTIVE when it answers
/// the newest or the previous published sample). `FRICTIOND_BRIDGE_STALE`: an ACTIVE command of
/// an older sample, copied for logging; it must not act. `FRICTIOND_BRIDGE_NO_COMMAND`: none came,
/// `*out` is untouched.
///
/// # Safety
/// `bridge` comes from `frictiond_bridge_open` and is not closed; `out` points to writable
/// storage for a command.
#[no_mangle]
pub unsafe extern "C" fn frictiond_bridge_newest_command(
    bridge: *mut FrictiondBridge,
    out: *mut TorqueCommand,
) -> i32 {
    guarded(|| {
        // SAFETY: a valid handle or NULL, as the caller promises.
        let b = unsafe { handle_with_out(bridge, out) }?;
        let (status, command) = match b.0.newest_command()? {
            Newest::None => return Ok(FRICTIOND_BRIDGE_NO_COMMAND),
            Newest::Fresh(c) => (FRICTIOND_BRIDGE_OK, c),
            Newest::Stale(c) => (FRICTIOND_BRIDGE_STALE, c),
        };
        // SAFETY: `out` is writable, as the caller promises.
        unsafe { out.write(command) };
        Ok(status)
    })
}

/// Closes the bridge and frees the handle; NULL is ignored. frictiond sees the sensor stream
/// end (a new bridge may then open the robot).
///
/// # Safety
/// `bridge` comes from `frictiond_bridge_open`, or is NULL; it is not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn frictiond_bridge_close(bridge: *mut FrictiondBridge) {
    if !bridge.is_null() {
        guarded(|| {
            // SAFETY: made by Box::into_raw in frictiond_bridge_open and not freed yet.
            drop(unsafe { Box::from_raw(bridge) });
            Ok(FRICTIOND_BRIDGE_OK)
        });
    }
}

/// The name of a status code, such as `"FRICTIOND_BRIDGE_ERR_WRITER_TAKEN"` (a static string).
#[no_mangle]
pub extern "C" fn frictiond_bridge_status_name(status: i32) -> *const c_char {
    status::name(status).as_ptr()
}

/// What the last failing call on this thread reported, with the service and iceoryx2's words
/// (empty before any failure). Valid until the next failing call on this thread.
#[no_mangle]
pub extern "C" fn frictiond_bridge_last_error() -> *const c_char {
    status::last()
}

/// The contract version the library was built for; compare it with `FRICTIOND_ABI_VERSION`.
#[no_mangle]
pub extern "C" fn frictiond_bridge_abi_version() -> u32 {
    ABI_VERSION
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test code
    use super::*;

    fn last_error() -> String {
        // SAFETY: a NUL-terminated string of this thread.
        unsafe { CStr::from_ptr(frictiond_bridge_last_error()) }
            .to_string_lossy()
            .into_owned()
    }

    #[test]
    fn null_pointers_and_bad_arguments_are_refused_with_a_message() {
        let mut handle = std::ptr::null_mut();
        // SAFETY: every pointer is NULL or valid.
        unsafe {
            assert_eq!(
                frictiond_bridge_open(std::ptr::null(), FRICTIOND_BRIDGE_LOCKSTEP, &mut handle),
                FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT
            );
            assert!(last_error().contains("robot is NULL"), "{}", last_error());
            assert_eq!(
                frictiond_bridge_open(c"sim".as_ptr(), 7, &mut handle),
                FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT
            );
            assert!(last_error().contains("mode 7"), "{}", last_error());
            assert_eq!(
                frictiond_bridge_open(c"a/b".as_ptr(), FRICTIOND_BRIDGE_REALTIME, &mut handle),
                FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT
            );
            assert!(last_error().contains("\"a/b\""), "{}", last_error());
            assert!(handle.is_null(), "no handle after a failure");
            let sample = SensorSample::default();
            assert_eq!(
                frictiond_bridge_publish(std::ptr::null_mut(), &sample),
                FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT
            );
            assert!(last_error().contains("bridge is NULL"));
            let mut cmd = std::mem::MaybeUninit::<TorqueCommand>::uninit();
            assert_eq!(
                frictiond_bridge_wait_command(std::ptr::null_mut(), 1, 0, cmd.as_mut_ptr()),
                FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT
            );
            assert_eq!(
                frictiond_bridge_newest_command(std::ptr::null_mut(), cmd.as_mut_ptr()),
                FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT
            );
            frictiond_bridge_close(std::ptr::null_mut());
        }
        assert_eq!(frictiond_bridge_abi_version(), ABI_VERSION);
        let robot = std::ffi::CString::new(format!("ffi-abi-{}", std::process::id())).unwrap();
        // SAFETY: valid pointers; the handle is closed once.
        unsafe {
            assert_eq!(
                frictiond_bridge_open(robot.as_ptr(), FRICTIOND_BRIDGE_REALTIME, &mut handle),
                FRICTIOND_BRIDGE_OK
            );
            let old = SensorSample {
                abi_version: ABI_VERSION - 1,
                ..SensorSample::default()
            };
            assert_eq!(
                frictiond_bridge_publish(handle, &old),
                FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT
            );
            assert!(last_error().contains("abi_version"), "{}", last_error());
            let mut cmd = std::mem::MaybeUninit::<TorqueCommand>::uninit();
            assert_eq!(
                frictiond_bridge_newest_command(handle, cmd.as_mut_ptr()),
                FRICTIOND_BRIDGE_NO_COMMAND
            );
            assert_eq!(
                frictiond_bridge_wait_command(handle, 1, 1_000_000, cmd.as_mut_ptr()),
                FRICTIOND_BRIDGE_TIMEOUT
            );
            frictiond_bridge_close(handle);
        }
        // SAFETY: a static NUL-terminated string.
        let name = unsafe { CStr::from_ptr(frictiond_bridge_status_name(-3)) };
        assert_eq!(name, c"FRICTIOND_BRIDGE_ERR_WRITER_TAKEN");
    }
}
