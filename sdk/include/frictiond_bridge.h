/*
 * frictiond bridge SDK: open a robot's bridge ports, publish samples, wait for commands
 * (libfrictiond_bridge.so / libfrictiond_bridge.a). sdk/README.md is the guide.
 *
 * GENERATED FILE, DO NOT EDIT. cbindgen generates it from sdk/src/ffi.rs and sdk/src/status.rs;
 * regenerate with
 *
 *     FRICTIOND_UPDATE_GENERATED=1 cargo test -p frictiond-bridge --test header
 *
 * Thread safety: a handle belongs to the thread that opened it; handles of different robots
 * are independent; frictiond_bridge_status_name and frictiond_bridge_last_error may be called
 * from any thread.
 */

#ifndef FRICTIOND_BRIDGE_H
#define FRICTIOND_BRIDGE_H

#include <stdint.h>
#include "frictiond.h"

// Success.
#define FRICTIOND_BRIDGE_OK 0

// `frictiond_bridge_wait_command`: no command answering the sample came within the timeout.
#define FRICTIOND_BRIDGE_TIMEOUT 1

// `frictiond_bridge_newest_command`: no command came since the last call.
#define FRICTIOND_BRIDGE_NO_COMMAND 2

// `frictiond_bridge_newest_command`: the newest command is an ACTIVE one for an older sample
// than the two newest published; it must not act (docs/CONTRACT.md, "Fresh commands").
#define FRICTIOND_BRIDGE_STALE 3

// `frictiond_bridge_wait_command`: a signal interrupted the wait.
#define FRICTIOND_BRIDGE_INTERRUPTED 4

// A null pointer, an invalid robot name or mode, or a sample of another ABI version.
#define FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT -1

// A service of the robot exists with another payload type, size or QoS than the contract's
// (another ABI version, or a process that created it by hand).
#define FRICTIOND_BRIDGE_ERR_INCOMPATIBLE -2

// The robot's sensor stream already has its one writer: another bridge or hal-sim runs for it.
#define FRICTIOND_BRIDGE_ERR_WRITER_TAKEN -3

// The iceoryx2 node could not be created (permissions of /dev/shm or /tmp/iceoryx2?).
#define FRICTIOND_BRIDGE_ERR_NODE -4

// A service could not be opened or created in time.
#define FRICTIOND_BRIDGE_ERR_OPEN_TIMEOUT -5

// iceoryx2 failed to create a port, or to send, receive or wait.
#define FRICTIOND_BRIDGE_ERR_PORT -6

// An internal error of the SDK (a bug: please report the message).
#define FRICTIOND_BRIDGE_ERR_INTERNAL -7

// `frictiond_bridge_open` mode: one command per sample, awaited with
// `frictiond_bridge_wait_command` (pair with `frictiond run --timing lockstep`).
#define FRICTIOND_BRIDGE_LOCKSTEP 0

// `frictiond_bridge_open` mode: a fixed hardware period, the newest command each tick with
// `frictiond_bridge_newest_command` (pair with `--timing sample` or `period`).
#define FRICTIOND_BRIDGE_REALTIME 1

// `frictiond_bridge_wait_command` timeout: wait without limit.
#define FRICTIOND_BRIDGE_WAIT_FOREVER UINT64_MAX

// An open bridge of one robot (opaque). Use it from the thread that opened it only.
typedef struct frictiond_bridge frictiond_bridge;

#ifdef __cplusplus
extern "C" {
#endif // __cplusplus

// Opens the bridge ports of robot `robot` (service names `frictiond/<robot>/*`) in `mode`
// (`FRICTIOND_BRIDGE_LOCKSTEP` or `FRICTIOND_BRIDGE_REALTIME`) and stores the handle in `*out`.
// frictiond may start before or after. Fails with `FRICTIOND_BRIDGE_ERR_WRITER_TAKEN` while
// another bridge runs for the robot.
//
// # Safety
// `robot` is a NUL-terminated string, `out` points to writable storage for a pointer.
int32_t frictiond_bridge_open(const char *robot, uint32_t mode, frictiond_bridge **out);

// Publishes `*sample` on the sensor stream and raises the sensor event: frictiond wakes.
// `sample->abi_version` must be `FRICTIOND_ABI_VERSION`; seqs count up by one per hardware
// cycle from 1. Copies 152 bytes; no allocation.
//
// # Safety
// `bridge` comes from `frictiond_bridge_open` and is not closed; `sample` points to a sample.
int32_t frictiond_bridge_publish(frictiond_bridge *bridge, const frictiond_SensorSample *sample);

// Lockstep: waits up to `timeout_ns` (`FRICTIOND_BRIDGE_WAIT_FOREVER`: without limit) for the
// command answering sample `seq` and copies it to `*out`: `FRICTIOND_BRIDGE_OK`. Once frictiond
// has answered this bridge, a HOLD or FAULT of another seq also ends the wait with
// `FRICTIOND_BRIDGE_OK` (`out->seq` then differs: apply it, they act at once). ACTIVE commands
// of other samples are skipped. `FRICTIOND_BRIDGE_TIMEOUT` when nothing answered in time,
// `FRICTIOND_BRIDGE_INTERRUPTED` when a signal ended the wait.
//
// # Safety
// `bridge` comes from `frictiond_bridge_open` and is not closed; `out` points to writable
// storage for a command.
int32_t frictiond_bridge_wait_command(frictiond_bridge *bridge,
                                      uint64_t seq,
                                      uint64_t timeout_ns,
                                      frictiond_TorqueCommand *out);

// Real time: copies the newest command received since the last call to `*out`, never blocks.
// `FRICTIOND_BRIDGE_OK`: it is fresh and may act (HOLD and FAULT always; ACTIVE when it answers
// the newest or the previous published sample). `FRICTIOND_BRIDGE_STALE`: an ACTIVE command of
// an older sample, copied for logging; it must not act. `FRICTIOND_BRIDGE_NO_COMMAND`: none came,
// `*out` is untouched.
//
// # Safety
// `bridge` comes from `frictiond_bridge_open` and is not closed; `out` points to writable
// storage for a command.
int32_t frictiond_bridge_newest_command(frictiond_bridge *bridge, frictiond_TorqueCommand *out);

// Closes the bridge and frees the handle; NULL is ignored. frictiond sees the sensor stream
// end (a new bridge may then open the robot).
//
// # Safety
// `bridge` comes from `frictiond_bridge_open`, or is NULL; it is not used afterwards.
void frictiond_bridge_close(frictiond_bridge *bridge);

// The name of a status code, such as `"FRICTIOND_BRIDGE_ERR_WRITER_TAKEN"` (a static string).
const char *frictiond_bridge_status_name(int32_t status);

// What the last failing call on this thread reported, with the service and iceoryx2's words
// (empty before any failure). Valid until the next failing call on this thread.
const char *frictiond_bridge_last_error(void);

// The contract version the library was built for; compare it with `FRICTIOND_ABI_VERSION`.
uint32_t frictiond_bridge_abi_version(void);

#ifdef __cplusplus
}  // extern "C"
#endif  // __cplusplus

#endif  /* FRICTIOND_BRIDGE_H */
