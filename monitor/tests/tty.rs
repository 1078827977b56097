//! `frictionmon live` on a real pseudo-terminal: it draws the screen, reacts to keys, leaves the
//! alternate screen on `q`, and exits when its terminal hangs up (crossterm alone would spin
//! reading the dead terminal forever).
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

mod common;

use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::FromRawFd;
use std::time::{Duration, Instant};

use common::FakeDaemon;
use frictiond_tests::{unique_robot, Proc};

/// A pty pair of `cols` x `rows`: (master, non-blocking; slave).
fn pty(cols: u16, rows: u16) -> (File, File) {
    let (mut master, mut slave) = (0, 0);
    let ws = libc::winsize {
        ws_row: rows,
        ws_col: cols,
        ws_xpixel: 0,
        ws_ypixel: 0,
    };
    // SAFETY: openpty writes two fds; the winsize is valid; the fds are owned by the Files.
    unsafe {
        assert_eq!(
            libc::openpty(
                &mut master,
                &mut slave,
                std::ptr::null_mut(),
                std::ptr::null(),
                &ws
            ),
            0
        );
        let flags = libc::fcntl(master, libc::F_GETFL);
        libc::fcntl(master, libc::F_SETFL, flags | libc::O_NONBLOCK);
        // The child must not inherit the master, or closing ours would not hang up.
        libc::fcntl(master, libc::F_SETFD, libc::FD_CLOEXEC);
        libc::fcntl(slave, libc::F_SETFD, libc::FD_CLOEXEC);
        (File::from_raw_fd(master), File::from_raw_fd(slave))
    }
}

/// Reads the master into `out` until it contains `what` (true) or `timeout` passes.
fn read_until(master: &mut File, out: &mut Vec<u8>, what: &str, timeout: Duration) -> bool {
    let start = Instant::now();
    let mut buf = [0u8; 65536];
    loop {
        if String::from_utf8_lossy(out).contains(what) {
            return true;
        }
        match master.read(&mut buf) {
            Ok(n) if n > 0 => out.extend_from_slice(&buf[..n]),
            _ => std::thread::sleep(Duration::from_millis(10)),
        }
        if start.elapsed() > timeout {
            return false;
        }
    }
}

const T: Duration = Duration::from_secs(15);

#[test]
fn draws_reacts_to_keys_and_restores_the_terminal_on_q() {
    let robot = unique_robot("tty");
    let (mut master, slave) = pty(120, 40);
    let mut p = Proc::spawn_tty("frictionmon", &["live", "--robot", &robot], &slave);
    drop(slave);
    let mut out = Vec::new();
    assert!(
        read_until(&mut master, &mut out, "waiting for frictiond", T),
        "waiting screen: {}",
        String::from_utf8_lossy(&out)
    );
    assert!(
        out.windows(8).any(|w| w == b"\x1b[?1049h"),
        "alternate screen entered"
    );
    let daemon = FakeDaemon::start(&robot, true);
    assert!(
        read_until(&mut master, &mut out, "ACTIVE", T),
        "live screen: {}",
        String::from_utf8_lossy(&out)
    );
    master.write_all(b"p").unwrap();
    assert!(
        read_until(&mut master, &mut out, "PAUSED", T),
        "pause: {}",
        String::from_utf8_lossy(&out)
    );
    master.write_all(b"q").unwrap();
    let st = p.expect_exit(T);
    assert_eq!(st.code(), Some(0));
    read_until(&mut master, &mut out, "\x1b[?1049l", Duration::from_secs(2));
    assert!(
        out.windows(8).any(|w| w == b"\x1b[?1049l"),
        "alternate screen left"
    );
    drop(daemon);
}

#[test]
fn exits_when_its_terminal_hangs_up() {
    let robot = unique_robot("hup");
    let (mut master, slave) = pty(80, 24);
    let mut p = Proc::spawn_tty("frictionmon", &["live", "--robot", &robot], &slave);
    drop(slave);
    let mut out = Vec::new();
    assert!(
        read_until(&mut master, &mut out, "waiting for frictiond", T),
        "{}",
        String::from_utf8_lossy(&out)
    );
    drop(master);
    let st = p.wait_timeout(Duration::from_secs(10));
    assert!(
        st.is_some(),
        "frictionmon kept running after its terminal hung up"
    );
}
