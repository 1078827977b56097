//! The live screen renders known telemetry correctly: ratatui `TestBackend` snapshots of a model
//! fed with known `LoopStats` and `Telemetry`, at 120 x 40 and 80 x 24, plus the waiting screen
//! at both sizes, and checks of the values and styles that matter (degraded flag, selection,
//! pause).
//!
//! Snapshots live in `tests/snapshots/*.txt`; after an intended change of the screen, regenerate
//! them with `FRICTIONMON_UPDATE_SNAPSHOTS=1 cargo test -p frictionmon --test ui_snapshots` and
//! review the diff.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::path::PathBuf;

use frictiond_contract::histogram::bucket_index;
use frictiond_contract::{
    Histogram, LoopStats, Telemetry, COMPENSATION_HYBRID, COMPENSATION_OBSERVER, DEGRADED_NO_FIFO,
    DEGRADED_NO_MLOCK, POLICY_FIFO, STATE_ACTIVE, TIMING_PERIOD,
};
use frictionmon::model::Model;
use frictionmon::ui::{self, UiState};
use ratatui::backend::TestBackend;
use ratatui::buffer::Buffer;
use ratatui::style::Color;
use ratatui::Terminal;

const S: u64 = 1_000_000_000;
/// The daemon's loop started at 40 s; the model's clock ends at 110 s.
const START_NS: u64 = 40 * S;
const NOW_NS: u64 = 110 * S;
const PERIOD_NS: u64 = 333_333;

/// A LoopStats at `t_ns` of a 3 kHz loop whose wake latency is 20 us except every 50th cycle
/// (40 us) and every 500th (400 us), compute 5 us, sample age 30 us. Identified friction:
/// motor 2's f_c drifts from 1.00x its calibrated value at 100 s to 1.30x at 110 s (its drift
/// bit set from 1.2x, the alert at 20 %), motor 4's is at 0.90x, motor 7 is not calibrated.
fn loop_stats(seq: u64, t_ns: u64, degraded: u32, compensation: u32) -> LoopStats {
    let mut s = LoopStats::zeroed();
    s.n_joints = 7;
    s.seq = seq;
    s.stamp_ns = t_ns;
    s.start_ns = START_NS;
    s.period_ns = PERIOD_NS;
    s.cycles = (t_ns - START_NS) / PERIOD_NS;
    s.overruns = 3 + seq / 50;
    s.missed_samples = 12;
    s.stale_episodes = 1;
    s.faults = 1;
    s.allocations = 0;
    s.port_allocations = 38;
    s.rejected[2] = 4;
    s.rt_cpu = if degraded == 0 { 1 } else { -1 };
    s.rt_policy = if degraded == 0 { POLICY_FIFO } else { 0 };
    s.rt_priority = if degraded == 0 { 80 } else { 0 };
    s.rt_memory_locked = u32::from(degraded == 0);
    s.rt_degraded = degraded;
    s.state = STATE_ACTIVE;
    s.compensation = compensation;
    s.timing = TIMING_PERIOD;
    s.e_fric_threshold = [0.01; 7];
    s.friction_drift_fraction = 0.2;
    for i in 0..6 {
        s.f_c_calibrated[i] = 0.5 + 0.25 * i as f64;
        s.f_v_calibrated[i] = 1.0;
    }
    s.f_c_hat = s.f_c_calibrated;
    s.f_v_hat = s.f_v_calibrated;
    let drift = 1.0 + 0.03 * (t_ns.saturating_sub(100 * S) as f64 / 1e9);
    s.f_c_hat[1] *= drift;
    s.f_c_hat[3] *= 0.9;
    if drift > 1.2 {
        s.friction_drift = 1 << 1;
        s.friction_drift_alerts = 1;
    }
    let n = s.cycles;
    let (slow, mid) = (n / 500, n / 50 - n / 500);
    fill(
        &mut s.wake_latency,
        &[(20_000, n - slow - mid), (40_000, mid), (400_000, slow)],
    );
    fill(&mut s.compute, &[(5_000, n)]);
    fill(&mut s.sample_age, &[(30_000, n)]);
    s
}

/// Records `count` copies of each value at once.
fn fill(h: &mut Histogram, values: &[(i64, u64)]) {
    for &(v, count) in values.iter().filter(|(_, c)| *c > 0) {
        if h.count == 0 {
            h.min_ns = v;
            h.max_ns = v;
        }
        h.min_ns = h.min_ns.min(v);
        h.max_ns = h.max_ns.max(v);
        h.count += count;
        h.sum_ns += v * count as i64;
        h.buckets[bucket_index(v)] += count;
    }
}

/// Telemetry of cycle `c` at `t_ns`: joint i (0-based) has tau_f_hat = i + 0.5 Nm, model
/// friction -(i + 0.25) Nm, friction energy (i + 1) x 1.2 mJ x (1 + sin(2 pi t / 4 s)) / 2,
/// rho 1 except joint 5 (0.5), position error (i + 1) x 0.01 mdeg x sin(2 pi t / 3 s); joint 3's
/// energy sits just over the threshold; one wake latency of 400 us in the window.
fn telemetry(c: u64, t_ns: u64) -> Telemetry {
    let mut t = Telemetry::zeroed();
    t.n_joints = 7;
    t.seq = c + 1;
    t.cycle = c;
    t.stamp_ns = t_ns;
    t.wake_latency_ns = if c == 2900 {
        400_000
    } else {
        20_000 + (c % 7) as i64 * 1000
    };
    t.compute_ns = 5_000;
    t.sample_age_ns = 30_000;
    t.state = STATE_ACTIVE;
    t.compensation = COMPENSATION_OBSERVER;
    t.mode = 1;
    let secs = t_ns as f64 * 1e-9;
    let tau = std::f64::consts::TAU;
    for i in 0..7 {
        let k = i as f64;
        t.tau_f_hat[i] = k + 0.5;
        t.tau_f_model[i] = -(k + 0.25);
        t.e_fric[i] = (k + 1.0) * 0.0012 * (1.0 + (tau * secs / 4.0).sin()) / 2.0;
        t.rho[i] = if i == 4 { 0.5 } else { 1.0 };
        let mdeg = (k + 1.0) * 0.01 * (tau * secs / 3.0).sin();
        t.q_err[i] = mdeg * std::f64::consts::PI / 180_000.0;
    }
    t.e_fric[2] = 0.0101;
    t
}

/// A model after 10 s of telemetry at 300 Hz and LoopStats at 20 Hz from 100 s to 110 s.
fn known_model(degraded: u32, compensation: u32) -> Model {
    let mut m = Model::new("sim");
    let mut seq = 1;
    for c in 0..=3000u64 {
        let t = 100 * S + c * S / 300;
        while 100 * S + (seq - 1) * S / 20 <= t {
            let st = 100 * S + (seq - 1) * S / 20;
            m.on_stats(&loop_stats(seq, st, degraded, compensation), st);
            seq += 1;
        }
        m.on_telemetry(&telemetry(c, t));
    }
    m.tick(NOW_NS);
    m
}

fn render(m: &Model, ui: &UiState, w: u16, h: u16) -> Buffer {
    let mut term = Terminal::new(TestBackend::new(w, h)).unwrap();
    term.draw(|f| ui::draw(f, m, ui)).unwrap();
    term.backend().buffer().clone()
}

fn text(b: &Buffer) -> String {
    let mut out = String::new();
    for y in 0..b.area.height {
        let mut line = String::new();
        for x in 0..b.area.width {
            line.push_str(b[(x, y)].symbol());
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

fn snapshot(name: &str, actual: &str) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/snapshots")
        .join(format!("{name}.txt"));
    if std::env::var_os("FRICTIONMON_UPDATE_SNAPSHOTS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, actual).unwrap();
        return;
    }
    let expected = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; run with FRICTIONMON_UPDATE_SNAPSHOTS=1 to create it. Rendered:\n{actual}",
            path.display()
        )
    });
    assert_eq!(
        actual,
        expected,
        "screen differs from {}:\n{actual}",
        path.display()
    );
}

fn row<'a>(t: &'a str, starts: &str) -> &'a str {
    t.lines()
        .find(|l| l.starts_with(starts) || l.starts_with(&format!("│{starts}")))
        .unwrap_or_else(|| panic!("no row {starts:?}:\n{t}"))
}

fn find(b: &Buffer, needle: &str) -> Option<(u16, u16)> {
    let t = text(b);
    t.lines().enumerate().find_map(|(y, l)| {
        l.find(needle)
            .map(|byte| (l[..byte].chars().count() as u16, y as u16))
    })
}

#[test]
fn live_screen_120x40() {
    let m = known_model(0, COMPENSATION_OBSERVER);
    let b = render(&m, &UiState::default(), 120, 40);
    let t = text(&b);
    snapshot("live_120x40", &t);
    // The numbers that matter, independent of the layout.
    for needle in [
        "robot sim",
        "ACTIVE",
        "compensation observer",
        "3000.0 Hz (nominal 3000)",
        "timing period",
        "up 1m10s",
        "RT ok: cpu 1 · SCHED_FIFO 80 · memory locked",
        "overruns 7 (+2)",
        "missed samples 12  ",
        "rejected 4  non_finite 4",
        "port allocations 38  ",
        // Counters that stayed 0 (allocations, iceoryx2 errors) are summed up.
        "more counters 0",
    ] {
        assert!(t.contains(needle), "{needle:?} missing:\n{t}");
    }
    // Window percentiles from the histogram difference (bucket midpoints, within 3.2 %), the
    // maximum exact from telemetry.
    let wake = row(&t, "wake latency");
    for v in ["20.0 µs", "39.9 µs", "400 µs     400 µs"] {
        assert!(wake.contains(v), "{v:?} missing: {wake}");
    }
    assert!(row(&t, "compute").contains("5.00 µs"));
    assert!(row(&t, "sample age").contains("30.0 µs"));
    // Joints: the newest tau_f_hat and model friction; over the window, the largest E_fric
    // against the threshold (the peak of its 4 s wave), the smallest rho and the largest |error|
    // in mdeg (the peak of its 3 s wave).
    let j2 = row(&t, "│  2 ");
    for v in [
        "+1.500", "-1.250", "0.00240", "0.01000", "24%", "1.00", "0.02",
    ] {
        assert!(j2.contains(v), "{v:?} missing: {j2}");
    }
    assert!(row(&t, "│  3 ").contains("0.01010     0.01000   101%"));
    assert!(row(&t, "│  5 ").contains("0.50"));
    let (x, y) = find(&b, "0.50  ").unwrap();
    assert_eq!(b[(x, y)].fg, Color::Yellow, "rho below 1 stands out");
    // The over-threshold energy is red.
    let (x, y) = find(&b, "101%").unwrap();
    assert_eq!(b[(x, y)].fg, Color::Red);
    // The identified friction over its calibrated value, newest, with its trend: motor 2's
    // beyond the alert in yellow, the others as calibrated, motor 7 not calibrated.
    assert!(row(&t, "joint").contains("f_c/cal"), "{t}");
    friction_column(&b, &t, 1);
}

/// The friction column of the known model's screen, last in the joint table: each motor's
/// newest f_c ratio and its trend's bars, the newest at the right (1.00x half full, empty at
/// the alert's 0.8x, full from 1.2x on), the drifted motor in yellow.
fn friction_column(b: &Buffer, t: &str, selected: u32) {
    for (motor, ratio, newest) in [
        (1, "1.00x", "▄"),
        (2, "1.30x", "█"),
        (4, "0.90x", "▃"),
        (7, "-", "-"),
    ] {
        let marker = if motor == selected { "▶" } else { " " };
        let r = row(t, &format!("{marker} {motor} "));
        let r = r.trim_end_matches([' ', '│']);
        assert!(
            r.contains(&format!(" {ratio} ")) || r.ends_with(ratio),
            "motor {motor}: no {ratio}: {r:?}"
        );
        assert!(
            r.ends_with(newest),
            "motor {motor}: no {newest} at the end: {r:?}"
        );
    }
    let (x, y) = find(b, "1.30x").expect("motor 2's ratio");
    assert_eq!(b[(x, y)].fg, Color::Yellow, "beyond the drift alert");
    let (x, y) = find(b, "0.90x").expect("motor 4's ratio");
    assert_eq!(b[(x, y)].fg, Color::Reset, "within the alert");
}

#[test]
fn live_screen_80x24() {
    let m = known_model(DEGRADED_NO_MLOCK | DEGRADED_NO_FIFO, COMPENSATION_OBSERVER);
    let ui_state = UiState {
        selected: 2,
        paused: true,
    };
    let b = render(&m, &ui_state, 80, 24);
    let t = text(&b);
    snapshot("live_80x24", &t);
    assert!(t.contains("PAUSED"), "{t}");
    assert!(
        t.contains("E_fric 3 max 0.01010 J"),
        "sparklines follow the selection:\n{t}"
    );
    // The degraded flag is white on red.
    let (x, y) = find(&b, "DEGRADED: no_mlock, no_fifo").expect("degraded flag");
    assert_eq!(b[(x, y)].bg, Color::Red);
    assert_eq!(b[(x, y)].fg, Color::White);
    // The selected row is marked.
    assert!(t.lines().any(|l| l.contains("▶ 3")), "{t}");
    // The friction trend fits beside the other columns.
    assert!(row(&t, "joint").contains("err mdeg f_c/cal"), "{t}");
    friction_column(&b, &t, 3);
}

#[test]
fn the_hybrid_compensation_is_named_where_the_mode_is_shown() {
    let m = known_model(0, COMPENSATION_HYBRID);
    let t = text(&render(&m, &UiState::default(), 120, 40));
    assert!(t.contains("compensation hybrid"), "{t}");
    let t = text(&render(&m, &UiState::default(), 80, 24));
    assert!(t.contains("│ hybrid │"), "{t}");
    let line = ui::status_line(&m);
    assert!(line.contains("ACTIVE hybrid 3000.0 Hz"), "{line}");
}

#[test]
fn waiting_screen_at_both_sizes() {
    let never = Model::new("arm-2");
    for (w, h) in [(120, 40), (80, 24)] {
        let t = text(&render(&never, &UiState::default(), w, h));
        snapshot(&format!("waiting_{w}x{h}"), &t);
        assert!(t.contains("waiting for frictiond"), "{t}");
        assert!(t.contains("frictiond/arm-2/stats"), "{t}");
        assert!(
            t.contains("no daemon seen since the monitor started"),
            "{t}"
        );
    }
    // A daemon that went away: the last LoopStats and how long ago.
    let mut gone = known_model(0, COMPENSATION_OBSERVER);
    gone.tick(NOW_NS + 3 * S);
    let t = text(&render(&gone, &UiState::default(), 80, 24));
    assert!(t.contains("waiting for frictiond"), "{t}");
    assert!(t.contains("last LoopStats 3.00 s ago: state ACTIVE"), "{t}");
}

#[test]
fn a_tiny_terminal_gets_a_notice_not_a_panic() {
    let m = known_model(0, COMPENSATION_OBSERVER);
    for (w, h) in [(10, 3), (59, 30), (200, 15), (1, 1)] {
        let t = text(&render(&m, &UiState::default(), w, h));
        assert!(t.contains("too") || w < 20, "{w}x{h}:\n{t}");
    }
    // Every size from the minimum up renders without panicking.
    for w in (60..=130).step_by(7) {
        for h in (16..=45).step_by(3) {
            render(&m, &UiState::default(), w, h);
        }
    }
}

#[test]
fn plain_status_line_carries_the_same_numbers() {
    let m = known_model(DEGRADED_NO_MLOCK, COMPENSATION_OBSERVER);
    let line = ui::status_line(&m);
    for needle in [
        "frictionmon sim: ACTIVE observer 3000.0 Hz up 1m10s",
        "overruns 7 missed 12 rejected 4 faults 1",
        "alloc 0 port 38",
        "E_fric max 0.01010 J (joint 3, threshold 0.01000)",
        "rho min 0.50",
        "friction drift beyond 20 %: motor 2 f_c 1.30x f_v 1.00x",
        "DEGRADED: no_mlock",
    ] {
        assert!(line.contains(needle), "{needle:?} missing: {line}");
    }
    assert!(!line.contains('\n'));
    let waiting = ui::status_line(&Model::new("x"));
    assert_eq!(
        waiting,
        "frictionmon x: waiting for frictiond (no LoopStats on frictiond/x/stats)"
    );
}
