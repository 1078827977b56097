//! The performance benchmark (`scripts/perf.sh`) for one second per window: every phase runs and
//! yields numbers (the fleet's gateway too), the report has every row, and nothing is left behind. Nothing here judges a
//! time: that is the report's job, on a quiet machine.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use frictiond_tests::iceoryx2_files;
use frictiond_tests::perf::{measure, report, LoopWindow, Options};

fn has_numbers(w: &LoopWindow, what: &str) {
    assert!(w.cycles > 0, "{what}: no cycles in the window");
    assert!(
        w.wake.count > 0 && w.age.count > 0,
        "{what}: empty histograms {w:?}"
    );
    assert_eq!(w.allocations, 0, "{what}: allocations on the loop thread");
}

#[test]
fn one_second_per_window_yields_every_figure_and_leaves_nothing_behind() {
    let before = iceoryx2_files();
    let o = Options {
        seconds: 1.0,
        robots: vec![1, 2],
    };
    let m = measure(&o);
    for (w, what) in [
        (&m.period_locked, "period, phase locked"),
        (&m.period_free, "period, free"),
        (&m.sample_spin, "sample, spin"),
        (&m.sample_event, "sample, event"),
    ] {
        has_numbers(w.as_ref().unwrap(), what);
    }
    assert!(
        m.period_locked.as_ref().unwrap().locked,
        "the locked run ends locked"
    );
    assert!(!m.period_free.as_ref().unwrap().locked);
    match &m.cyclictest {
        Ok(d) => assert!(d.count > 0),
        Err(e) => assert!(e.contains("not installed"), "cyclictest: {e}"),
    }
    assert!(m.udp.as_ref().unwrap().count > 0);
    assert!(m.iox_event.count > 0 && m.iox_poll.count > 0);
    for speed in &m.lockstep {
        assert!(*speed.as_ref().unwrap() > 0.0);
    }
    assert!(m.step_ns > 0.0);
    for (n, runs) in &m.scaling {
        assert_eq!(runs.len(), *n);
        for w in runs {
            let w = w.as_ref().unwrap();
            has_numbers(w, "scaling");
            assert!(w.daemon_cpu > 0.0 && w.sim_cpu > 0.0, "{w:?}");
        }
    }
    assert!(m.gateway_effect.iter().any(|(g, _)| *g) && m.gateway_effect.iter().any(|(g, _)| !*g));
    for (_, w) in &m.gateway_effect {
        has_numbers(w.as_ref().unwrap(), "with and without the gateway");
    }
    for (n, runs, gateway) in &m.fleet {
        assert_eq!(runs.len(), *n);
        for w in runs {
            has_numbers(w.as_ref().unwrap(), "fleet");
        }
        let g = gateway.as_ref().unwrap();
        assert!(g.cpu > 0.0 && g.messages > 0, "{n} robot(s): {g:?}");
        assert!(g.latency.p50 > 0.0, "{g:?}");
    }
    let text = report(&o, &m, "test");
    for row in [
        "| wake latency p50 / p99",
        "| turnaround sample -> command",
        "| turnaround p50 / p99 (sample mode, event only)",
        "| sample age p50 / p99 (period mode)",
        "| lockstep simulation speed",
        "| one 7-DOF step",
        "| 1 | ",
        "| 2 | ",
        "Where the machine runs out",
        "## The fleet: robots through one gateway",
        "alternating windows without and with the gateway attached",
    ] {
        assert!(text.contains(row), "report lacks {row:?}:\n{text}");
    }
    assert!(!text.contains("n/a (frictiond"), "{text}");
    assert_eq!(iceoryx2_files(), before, "iceoryx2 files left behind");
}
