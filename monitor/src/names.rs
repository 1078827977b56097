//! Formatting of durations, and the names of the contract's codes
//! ([`frictiond_contract::names`]).
//!
//! ```
//! use frictionmon::names::{state_name, fmt_ns, degraded_reasons};
//! assert_eq!(state_name(1), "ACTIVE");
//! assert_eq!(state_name(9), "?9");
//! assert_eq!(fmt_ns(12_345), "12.3 µs");
//! assert_eq!(degraded_reasons(0b101), ["no_mlock", "no_fifo"]);
//! ```

pub use frictiond_contract::names::*;

/// A duration [ns] with three significant digits: `850 ns`, `12.3 µs`, `1.23 ms`, `2.00 s`.
pub fn fmt_ns(ns: u64) -> String {
    fmt_ns_unit(ns, "µs")
}

/// As [`fmt_ns`] with `us` for microseconds (plain ASCII, for logs).
pub fn fmt_ns_ascii(ns: u64) -> String {
    fmt_ns_unit(ns, "us")
}

fn fmt_ns_unit(ns: u64, micro: &str) -> String {
    let v = ns as f64;
    let three = |x: f64, unit: &str| {
        if x >= 99.95 {
            format!("{x:.0} {unit}")
        } else if x >= 9.995 {
            format!("{x:.1} {unit}")
        } else {
            format!("{x:.2} {unit}")
        }
    };
    if ns < 1_000 {
        format!("{ns} ns")
    } else if ns < 1_000_000 {
        three(v / 1e3, micro)
    } else if ns < 1_000_000_000 {
        three(v / 1e6, "ms")
    } else {
        three(v / 1e9, "s")
    }
}

/// An optional duration, `-` when absent.
pub fn fmt_opt_ns(ns: Option<u64>) -> String {
    ns.map_or_else(|| "-".to_string(), fmt_ns)
}

/// An uptime [ns] as `1d02h03m`, `2h03m04s`, `3m04s` or `4.2s`.
pub fn fmt_uptime(ns: u64) -> String {
    let s = ns / 1_000_000_000;
    let (d, h, m, sec) = (s / 86_400, s / 3600 % 24, s / 60 % 60, s % 60);
    if d > 0 {
        format!("{d}d{h:02}h{m:02}m")
    } else if h > 0 {
        format!("{h}h{m:02}m{sec:02}s")
    } else if m > 0 {
        format!("{m}m{sec:02}s")
    } else {
        format!("{:.1}s", ns as f64 / 1e9)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_keep_three_significant_digits() {
        assert_eq!(fmt_ns(0), "0 ns");
        assert_eq!(fmt_ns(999), "999 ns");
        assert_eq!(fmt_ns(1_000), "1.00 µs");
        assert_eq!(fmt_ns(99_949), "99.9 µs");
        assert_eq!(fmt_ns(123_456), "123 µs");
        assert_eq!(fmt_ns(1_234_567), "1.23 ms");
        assert_eq!(fmt_ns(2_000_000_000), "2.00 s");
        assert_eq!(fmt_ns_ascii(5_500), "5.50 us");
        assert_eq!(fmt_opt_ns(None), "-");
    }

    #[test]
    fn uptimes() {
        assert_eq!(fmt_uptime(4_200_000_000), "4.2s");
        assert_eq!(fmt_uptime(184_000_000_000), "3m04s");
        assert_eq!(fmt_uptime(7_384_000_000_000), "2h03m04s");
        assert_eq!(fmt_uptime(93_780_000_000_000), "1d02h03m");
    }

    #[test]
    fn unknown_codes_and_bits_are_shown_not_trusted() {
        assert_eq!(compensation_name(2), "observer");
        assert_eq!(timing_name(7), "?7");
        assert_eq!(mode_name(0), "HOLD");
        assert_eq!(policy_name(1), "SCHED_FIFO");
        assert_eq!(degraded_reasons(0b1010), ["not_pinned", "bit3"]);
        assert_eq!(
            fault_names(frictiond_contract::FAULT_STALE | frictiond_contract::FAULT_DRIVE),
            ["stale", "drive"]
        );
    }
}
