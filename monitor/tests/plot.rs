//! `frictionmon plot` on a real recording and on broken input.
//!
//! - A lockstep run of hal-sim and frictiond (1.5 s simulated) recorded by `frictionmon
//!   record`, plotted into the default directory beside the file: every expected SVG is there
//!   (the LoopStats' too: `friction_tracking.svg`),
//!   its title names the robot, rate and file, its axes carry their units, and every expected
//!   series has a legend entry whose line has many points.
//! - Exit 1 with one line naming the file for a file that is not MCAP, a missing file, a
//!   recording without telemetry and an output directory that cannot be created.
//!
//! Build the other binaries first: `cargo build --release -p frictiond -p hal-sim -p
//! frictionmon`.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Duration;

use frictiond_contract::Telemetry;
use frictiond_tests::{config, poll_until, unique_robot, Proc};
use frictionmon::record::{McapRecorder, Payload, Received};

const EXIT_TIMEOUT: Duration = Duration::from_secs(30);

/// A directory of its own in the temp dir, removed with everything in it when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Self {
        let d = std::env::temp_dir().join(unique_robot("plotdir"));
        std::fs::create_dir_all(&d).unwrap();
        Self(d)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn run(args: &[&str]) -> (i32, String) {
    let mut p = Proc::spawn("frictionmon", args);
    let st = p.expect_exit(EXIT_TIMEOUT);
    (st.code().unwrap_or(-1), p.log())
}

/// An SVG as plotters writes it: its texts, lines and rectangles.
struct Svg {
    /// (x, y, content) of every `<text>`.
    texts: Vec<(f64, f64, String)>,
    /// (stroke, points) of every `<polyline>`.
    lines: Vec<(String, Vec<(f64, f64)>)>,
    /// fill of every `<rect>`.
    rects: Vec<String>,
}

fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let at = tag.find(&key)? + key.len();
    tag[at..].split('"').next()
}

fn num(tag: &str, name: &str) -> f64 {
    attr(tag, name)
        .and_then(|v| v.parse().ok())
        .unwrap_or(f64::NAN)
}

impl Svg {
    fn read(path: &Path) -> Self {
        let text =
            std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(text.starts_with("<svg"), "{}", path.display());
        let mut svg = Svg {
            texts: Vec::new(),
            lines: Vec::new(),
            rects: Vec::new(),
        };
        for element in text.split('<') {
            let (tag, body) = element.split_once('>').unwrap_or((element, ""));
            if tag.starts_with("text ") {
                svg.texts
                    .push((num(tag, "x"), num(tag, "y"), body.trim().to_string()));
            } else if tag.starts_with("polyline ") {
                let points = attr(tag, "points")
                    .unwrap_or("")
                    .split_whitespace()
                    .filter_map(|p| {
                        let (x, y) = p.split_once(',')?;
                        Some((x.parse().ok()?, y.parse().ok()?))
                    })
                    .collect();
                svg.lines
                    .push((attr(tag, "stroke").unwrap_or("").to_string(), points));
            } else if tag.starts_with("rect ") {
                svg.rects.push(attr(tag, "fill").unwrap_or("").to_string());
            }
        }
        svg
    }

    fn has_text(&self, what: &str) -> bool {
        self.texts.iter().any(|t| t.2.contains(what))
    }

    /// The points of the line of the legend entry `label`: the legend's sample stroke (a
    /// two-point line just left of the label, at its middle height), then the longest other
    /// line of that colour.
    fn series_points(&self, label: &str) -> usize {
        let (x, y, _) = self
            .texts
            .iter()
            .find(|t| t.2 == label)
            .unwrap_or_else(|| panic!("no legend entry {label:?}"));
        let (sample, (stroke, _)) = self
            .lines
            .iter()
            .enumerate()
            .filter(|(_, (_, p))| {
                p.len() == 2 && p[0].1 == p[1].1 && p[1].0 <= *x && (p[0].1 - y - 5.0).abs() <= 4.0
            })
            .min_by(|a, b| (x - a.1 .1[1].0).total_cmp(&(x - b.1 .1[1].0)))
            .unwrap_or_else(|| panic!("no legend line for {label:?}"));
        self.lines
            .iter()
            .enumerate()
            .filter(|(i, (s, _))| *i != sample && s == stroke)
            .map(|(_, (_, p))| p.len())
            .max()
            .unwrap_or(0)
    }
}

#[test]
fn plot_draws_every_series_of_a_recorded_lockstep_run() {
    let robot = unique_robot("plot");
    let dir = TempDir::new();
    let file = dir.0.join("run.mcap");
    let file_s = file.to_str().unwrap().to_string();
    let mut rec = Proc::spawn(
        "frictionmon",
        &["record", &file_s, "--robot", &robot, "--wait", "60"],
    );
    poll_until(Duration::from_secs(20), || {
        rec.log().contains("frictionmon: recording").then_some(())
    })
    .unwrap_or_else(|| panic!("recorder did not start:\n{}", rec.log()));
    let shipped = config("dlr-medical.toml").display().to_string();
    let mut daemon = Proc::spawn(
        "frictiond",
        &[
            "run", "--config", &shipped, "--robot", &robot, "--timing", "lockstep",
        ],
    );
    let mut sim = Proc::spawn(
        "hal-sim",
        &[
            "--config",
            &shipped,
            "--robot",
            &robot,
            "--lockstep",
            "--duration",
            "1.5",
            "--cpu",
            "1",
        ],
    );
    let st = sim.expect_exit(Duration::from_secs(120));
    assert!(st.success(), "hal-sim: {st}\n{}", sim.log());
    let st = daemon.interrupt(Duration::from_secs(10));
    assert!(st.success(), "frictiond: {st}\n{}", daemon.log());
    // The recorder has the run once its telemetry count stops growing past the sim's 4500.
    let telemetry = |log: &str| {
        let at = log.rfind("telemetry ")? + "telemetry ".len();
        log[at..].split(',').next()?.parse::<u64>().ok()
    };
    poll_until(Duration::from_secs(30), || {
        let n = telemetry(&rec.log())?;
        std::thread::sleep(Duration::from_millis(300));
        (n >= 4500 && telemetry(&rec.log()) == Some(n)).then_some(())
    })
    .unwrap_or_else(|| panic!("recorder never caught up:\n{}", rec.log()));
    let st = rec.interrupt(Duration::from_secs(20));
    assert!(st.success(), "record: {st}\n{}", rec.log());

    let (code, log) = run(&["plot", &file_s]);
    assert_eq!(code, 0, "{log}");
    let out = dir.0.join("run-plots");
    let mut expected = vec![
        "tracking_error.svg".to_string(),
        "external_torque.svg".to_string(),
    ];
    expected.extend((1..=7).map(|j| format!("friction_j{j}.svg")));
    expected.push("friction_tracking.svg".into());
    expected.extend((1..=7).map(|j| format!("energy_rho_j{j}.svg")));
    expected.push("wake_latency.svg".into());
    let listed: Vec<String> = log.lines().map(String::from).collect();
    let want: Vec<String> = expected
        .iter()
        .map(|f| out.join(f).display().to_string())
        .collect();
    assert_eq!(listed, want, "one line per file written, nothing else");

    // Titles: the robot, the rate and timing, the compensation and the file.
    let meta = format!("robot {robot}, 3000 Hz lockstep, observer, ");
    let check_title = |svg: &Svg, name: &str, what: &str| {
        assert!(svg.has_text(what), "{name}: no title {what:?}");
        assert!(
            svg.texts
                .iter()
                .any(|t| t.2.starts_with(&meta) && t.2.ends_with(" s, run.mcap")),
            "{name}: no run line {meta:?}...run.mcap in {:?}",
            svg.texts.iter().map(|t| &t.2).collect::<Vec<_>>()
        );
    };
    let many = 500; // 4500 cycles over about 700 pixel columns, two points a column at most
    let svg = Svg::read(&out.join("tracking_error.svg"));
    check_title(&svg, "tracking_error", "Tracking error q_d - q");
    assert!(svg.has_text("time [s]") && svg.has_text("q_d - q [mdeg]"));
    for j in 1..=7 {
        let n = svg.series_points(&format!("j{j}"));
        assert!(n >= many, "tracking_error j{j}: {n} points");
    }
    for j in 1..=7 {
        let name = format!("friction_j{j}.svg");
        let svg = Svg::read(&out.join(&name));
        check_title(&svg, &name, &format!("Motor friction of joint {j}"));
        assert!(svg.has_text("time [s]") && svg.has_text("friction torque [Nm]"));
        for label in [
            "tau_f_hat (observer)",
            "model f_c sgn(v) + f_v v",
            "truth tau_f (SimTruth)",
        ] {
            let n = svg.series_points(label);
            assert!(n >= many, "{name} {label}: {n} points");
        }
        let name = format!("energy_rho_j{j}.svg");
        let svg = Svg::read(&out.join(&name));
        check_title(
            &svg,
            &name,
            &format!("Friction energy and compensation scale of joint {j}"),
        );
        assert!(svg.has_text("E_fric [mJ]") && svg.has_text("rho [-]"));
        assert!(svg.has_text("time [s]"));
        for (label, least) in [("E_fric", many), ("threshold", 2), ("rho", many)] {
            let n = svg.series_points(label);
            assert!(n >= least, "{name} {label}: {n} points");
        }
    }
    // The identified friction of every LoopStats (20 Hz: 30 in 1.5 s) per motor, against the
    // shipped alert's bounds.
    let svg = Svg::read(&out.join("friction_tracking.svg"));
    check_title(
        &svg,
        "friction_tracking",
        "Coulomb friction identified online over its calibrated value",
    );
    assert!(svg.has_text("time [s]") && svg.has_text("f_c_hat / f_c calibrated [-]"));
    for j in 1..=7 {
        let n = svg.series_points(&format!("motor {j}"));
        assert!(n >= 20, "friction_tracking motor {j}: {n} points");
    }
    let n = svg.series_points("alert 1 ± 0.20");
    assert!(n >= 20, "friction_tracking alert bounds: {n} points");
    let svg = Svg::read(&out.join("wake_latency.svg"));
    check_title(&svg, "wake_latency", "Wake latency");
    assert!(svg.has_text("wake latency [us]") && svg.has_text("wakes per bucket [count]"));
    assert!(svg.has_text("wake latency (last LoopStats)"));
    assert!(svg.has_text("wakes, p50 "), "the percentiles in the title");
    let bars = svg.rects.iter().filter(|f| *f == "#1F77B4").count();
    assert!(bars >= 2, "the legend's box and at least one bar: {bars}");
}

/// An MCAP file of `frictionmon record`'s format with `telemetry` cycles of telemetry only.
fn synthetic_recording(path: &Path, telemetry: u64) {
    let file = BufWriter::new(File::create(path).unwrap());
    let mut rec = McapRecorder::new(file, &unique_robot("synthetic"), 0, "test").unwrap();
    for k in 0..telemetry {
        let mut t = Telemetry::zeroed();
        t.n_joints = 7;
        t.cycle = k;
        t.seq = k + 1;
        t.stamp_ns = k * 333_333;
        rec.write(&Received {
            recv_ns: t.stamp_ns,
            payload: Payload::Telemetry(t),
            publisher: None,
        })
        .unwrap();
    }
    rec.finish().unwrap();
}

#[test]
fn plot_fails_with_one_line_naming_the_file() {
    let dir = TempDir::new();
    let path = |name: &str| dir.0.join(name).display().to_string();

    std::fs::write(path("notes.mcap"), "not a recording\n").unwrap();
    let (code, log) = run(&["plot", &path("notes.mcap")]);
    assert_eq!(code, 1, "{log}");
    assert_eq!(
        log,
        format!(
            "frictionmon: {}: not an MCAP file (it does not start with the MCAP magic)\n",
            path("notes.mcap")
        )
    );
    assert!(!dir.0.join("notes-plots").exists(), "nothing created");

    let (code, log) = run(&["plot", &path("missing.mcap")]);
    assert_eq!(code, 1, "{log}");
    assert!(
        log.starts_with(&format!(
            "frictionmon: {}: No such file",
            path("missing.mcap")
        )) && log.lines().count() == 1,
        "{log}"
    );

    synthetic_recording(&dir.0.join("empty.mcap"), 0);
    let (code, log) = run(&["plot", &path("empty.mcap")]);
    assert_eq!(code, 1, "{log}");
    assert_eq!(
        log,
        format!(
            "frictionmon: {}: no Telemetry of a cycle that ran the controller recorded (nothing \
             to plot)\n",
            path("empty.mcap")
        )
    );

    // A directory under a regular file cannot be created, not even by root.
    synthetic_recording(&dir.0.join("short.mcap"), 300);
    let blocked = format!("{}/plots", path("notes.mcap"));
    let (code, log) = run(&["plot", &path("short.mcap"), "--out", &blocked]);
    assert_eq!(code, 1, "{log}");
    assert!(
        log.starts_with(&format!(
            "frictionmon: {blocked}: cannot create the output directory: "
        )) && log.lines().count() == 1,
        "{log}"
    );

    // The same recording plots; no LoopStats: no wake-latency histogram and no friction
    // tracking, said on stderr.
    let (code, log) = run(&["plot", &path("short.mcap"), "--out", &path("out")]);
    assert_eq!(code, 0, "{log}");
    assert!(dir.0.join("out/tracking_error.svg").exists(), "{log}");
    for skipped in ["wake_latency.svg", "friction_tracking.svg"] {
        assert!(
            log.contains(&format!("frictionmon: {skipped}: no LoopStats recorded")),
            "{log}"
        );
        assert!(!dir.0.join("out").join(skipped).exists());
    }
}
