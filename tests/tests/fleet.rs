//! The fleet over zenoh, real processes: hal-sim, frictiond and `frictionmon gateway` as host A,
//! `frictionmon fleet --json` and `frictionmon stats --remote` as host B. Two hosts on one
//! machine, each in a network namespace of its own with its own /dev/shm and /tmp/iceoryx2,
//! joined by a veth pair with test addresses (as root; elsewhere that test says why it cannot
//! and the loopback ones still run: two zenoh sessions joined only through the gateway's
//! endpoint). B sees A's robot within 5 s with A's counters, and a SIGKILL of A's daemon within
//! 2 s, and back when a new one starts (the gateway is never restarted); zenoh puts on command-like keys under `frictiond/**` reach no subscriber and change
//! nothing on the robot.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::time::{Duration, Instant};

use frictiond_contract::topic::Message;
use frictiond_contract::{Load, LoopStats, Setpoint, TorqueCommand};
use frictiond_ipc::services::open_publish_subscribe;
use frictiond_tests::{config, node, poll_until, unique_robot, Proc, Recorder};
use frictionmon::fleet::session::Endpoints;
use iceoryx2::prelude::*;
use serde_json::Value;
use zenoh::Wait;

const CONFIG: &str = "dlr-medical.toml";

/// A free TCP port on loopback for the gateway's endpoint.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

struct HostA {
    robot: String,
    host: String,
    endpoint: String,
    sim: Proc,
    daemon: Proc,
    gateway: Proc,
}

impl HostA {
    fn start(tag: &str) -> Self {
        let robot = unique_robot(tag);
        let host = format!("a{}", std::process::id());
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let cfg = config(CONFIG);
        let cfg = cfg.to_str().unwrap();
        let sim = Proc::spawn("hal-sim", &["--config", cfg, "--robot", &robot]);
        let daemon = Proc::spawn("frictiond", &["run", "--config", cfg, "--robot", &robot]);
        let gateway = Proc::spawn(
            "frictionmon",
            &["gateway", "--host", &host, "--listen", &endpoint],
        );
        Self {
            robot,
            host,
            endpoint,
            sim,
            daemon,
            gateway,
        }
    }

    fn stop(mut self) {
        for p in [&mut self.gateway, &mut self.daemon, &mut self.sim] {
            p.signal("INT");
            p.expect_exit(Duration::from_secs(5));
        }
    }
}

/// Publishers on robot `robot`'s service of `M`.
fn publishers<M: Message>(n: &Node<ipc::Service>, robot: &str) -> usize {
    let mut count = 0;
    open_publish_subscribe::<M>(n, robot)
        .unwrap()
        .dynamic_config()
        .list_publishers(|_| {
            count += 1;
            CallbackProgression::Continue
        });
    count
}

/// The last `fleet --json` row of `robot` on `host` that `fleet` printed.
fn last_row(fleet: &Proc, host: &str, robot: &str) -> Option<Value> {
    let log = fleet.log();
    let line = log
        .lines()
        .rev()
        .find(|l| l.starts_with(r#"{"schema":"frictionmon.fleet/1""#))?;
    let doc: Value = serde_json::from_str(line).ok()?;
    doc["robots"]
        .as_array()?
        .iter()
        .find(|r| r["host"] == host && r["robot"] == robot)
        .cloned()
}

#[test]
fn the_fleet_sees_the_robot_with_its_counters_and_its_loss() {
    let a = HostA::start("fleet");
    let recorded = Recorder::<LoopStats>::start(&a.robot);
    let start = Instant::now();
    let fleet = Proc::spawn(
        "frictionmon",
        &[
            "fleet",
            "--json",
            "--connect",
            &a.endpoint,
            "--interval",
            "0.05",
        ],
    );
    let seen = poll_until(Duration::from_secs(15), || {
        std::thread::sleep(Duration::from_millis(20));
        last_row(&fleet, &a.host, &a.robot)
            .filter(|r| r["alive"] == true && r["cycles"].as_u64() > Some(0))
    });
    let took = start.elapsed();
    let row = seen.unwrap_or_else(|| {
        panic!(
            "B never saw the robot; fleet:\n{}\ngateway:\n{}",
            fleet.log(),
            a.gateway.log()
        )
    });
    println!("B sees A's robot after {:.2} s: {row}", took.as_secs_f64());
    assert!(took < Duration::from_secs(5), "{took:?}");

    // The gateway keeps off the daemon's real-time CPU (frictiond pins to the last one).
    if frictiond_ipc::clock::available_cpus().len() > 1 {
        assert!(
            a.gateway
                .wait_for_log("off frictiond's CPU", Duration::from_secs(5)),
            "{}",
            a.gateway.log()
        );
        let log = a.gateway.log();
        let cpu: String = log[log.find("off frictiond's CPU ").unwrap() + 20..]
            .chars()
            .take_while(char::is_ascii_digit)
            .collect();
        for task in std::fs::read_dir(format!("/proc/{}/task", a.gateway.pid())).unwrap() {
            let status = std::fs::read_to_string(task.unwrap().path().join("status")).unwrap();
            let allowed = status
                .lines()
                .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
                .unwrap()
                .trim()
                .to_string();
            assert!(
                !allowed.split(',').any(|r| r == cpu || r.contains('-')),
                "a gateway thread may run on {allowed}, frictiond is on {cpu}"
            );
        }
    }
    // `live` and `record` through the gateway, as locally.
    let remote = format!("{}/{}", a.host, a.robot);
    let mut live = Proc::spawn(
        "frictionmon",
        &["live", "--remote", &remote, "--connect", &a.endpoint],
    );
    let file = std::env::temp_dir().join(format!("{}.mcap", a.robot));
    let mut record = Proc::spawn(
        "frictionmon",
        &[
            "record",
            file.to_str().unwrap(),
            "--remote",
            &remote,
            "--connect",
            &a.endpoint,
            "--duration",
            "1.5",
        ],
    );
    assert!(
        record.expect_exit(Duration::from_secs(10)).success(),
        "{}",
        record.log()
    );
    live.signal("INT");
    live.expect_exit(Duration::from_secs(5));
    let _ = std::fs::remove_file(&file);
    let rec = record.log();
    assert!(
        live.log()
            .contains(&format!("frictionmon {}: ACTIVE", a.robot)),
        "{}",
        live.log()
    );
    let count = |what: &str| -> u64 {
        let line = rec.lines().rev().find(|l| l.contains(what)).unwrap_or("");
        line.split(&format!("{what} "))
            .nth(1)
            .and_then(|r| r.split(',').next())
            .and_then(|n| n.trim().parse().ok())
            .unwrap_or(0)
    };
    assert!(count("telemetry") > 50 && count("stats") > 10, "{rec}");

    // A robot that stays is never let go (found once, longer than the let-go time).
    let let_go = frictionmon::fleet::gateway::LET_GO_AFTER + Duration::from_secs(1);
    std::thread::sleep(let_go.saturating_sub(start.elapsed()));
    let log = a.gateway.log();
    assert_eq!(
        log.matches(&format!("robot {} found", a.robot)).count(),
        1,
        "{log}"
    );
    assert!(!log.contains(&format!("robot {} let go", a.robot)), "{log}");
    // Counters: what B shows is a LoopStats the daemon published, at most one stats period old.
    std::thread::sleep(Duration::from_secs(1));
    let now = frictiond_ipc::clock::now_ns();
    let row = last_row(&fleet, &a.host, &a.robot).unwrap();
    let shown = (
        row["cycles"].as_u64().unwrap(),
        row["missed_samples"].as_u64().unwrap(),
        row["faults"].as_u64().unwrap(),
        row["stats_stamp_ns"].as_u64().unwrap(),
    );
    // SIGKILL of A's daemon: B shows it lost.
    let mut a = a;
    a.daemon.signal("KILL");
    let killed = Instant::now();
    let lost = poll_until(Duration::from_secs(10), || {
        std::thread::sleep(Duration::from_millis(20));
        last_row(&fleet, &a.host, &a.robot).filter(|r| r["alive"] == false)
    });
    let loss = killed.elapsed();
    let published = recorded.finish();
    let periods: Vec<u64> = published
        .windows(2)
        .map(|w| w[1].stamp_ns.saturating_sub(w[0].stamp_ns))
        .collect();
    let period = periods.iter().copied().max().unwrap_or(0);
    assert!(
        published
            .iter()
            .any(|s| (s.cycles, s.missed_samples, s.faults, s.stamp_ns) == shown),
        "B's counters {shown:?} are a LoopStats the daemon published"
    );
    let age = now.saturating_sub(shown.3);
    println!(
        "B's counters are {:.0} ms old (stats period {:.0} ms); loss shown after {:.2} s",
        age as f64 * 1e-6,
        period as f64 * 1e-6,
        loss.as_secs_f64()
    );
    assert!(
        age <= period + 50_000_000,
        "{age} ns old, period {period} ns"
    );
    assert!(lost.is_some(), "B never showed the loss: {}", fleet.log());
    assert!(loss < Duration::from_secs(2), "{loss:?}");
    a.daemon.expect_exit(Duration::from_secs(5));
    // A new daemon for the robot: the gateway, never restarted, brings it back.
    let cfg = config(CONFIG);
    a.daemon = Proc::spawn(
        "frictiond",
        &[
            "run",
            "--config",
            cfg.to_str().unwrap(),
            "--robot",
            &a.robot,
        ],
    );
    let restarted = Instant::now();
    let back = poll_until(Duration::from_secs(15), || {
        std::thread::sleep(Duration::from_millis(20));
        last_row(&fleet, &a.host, &a.robot).filter(|r| r["alive"] == true)
    });
    println!(
        "the restarted daemon is back on B after {:.2} s",
        restarted.elapsed().as_secs_f64()
    );
    assert!(back.is_some(), "{}", fleet.log());
    let mut fleet = fleet;
    fleet.signal("INT");
    fleet.expect_exit(Duration::from_secs(5));
    for p in [&mut a.daemon, &mut a.gateway, &mut a.sim] {
        p.signal("INT");
        p.expect_exit(Duration::from_secs(5));
    }
}

#[test]
fn puts_on_command_like_keys_reach_nothing_and_change_nothing() {
    let a = HostA::start("fleetro");
    let n = node();
    let stats = Recorder::<LoopStats>::start(&a.robot);
    assert!(
        a.gateway
            .wait_for_log(&format!("robot {} found", a.robot), Duration::from_secs(10)),
        "{}",
        a.gateway.log()
    );
    let session = frictionmon::fleet::session::open(&Endpoints {
        listen: Vec::new(),
        connect: vec![a.endpoint.clone()],
    })
    .unwrap();
    let mut matched = Vec::new();
    for suffix in ["command", "setpoint", "load", "ack", "stats", "sensor"] {
        for key in [
            format!("frictiond/{}/{}/{suffix}", a.host, a.robot),
            format!("frictiond/{}/{suffix}", a.robot),
        ] {
            let publisher = session.declare_publisher(key.clone()).wait().unwrap();
            std::thread::sleep(Duration::from_millis(50));
            if publisher.matching_status().wait().unwrap().matching() {
                matched.push(key.clone());
            }
            for i in 0..50u32 {
                publisher
                    .put(format!("{{\"seq\":{i},\"u_m\":[9,9,9]}}"))
                    .wait()
                    .unwrap();
            }
        }
    }
    std::thread::sleep(Duration::from_secs(1));
    let (setpoint, load, command) = (
        publishers::<Setpoint>(&n, &a.robot),
        publishers::<Load>(&n, &a.robot),
        publishers::<TorqueCommand>(&n, &a.robot),
    );
    let a_robot = a.robot.clone();
    a.stop();
    let stats = stats.finish();
    let last = stats.last().expect("stats");
    println!(
        "subscribers matching the puts: {matched:?}; publishers on setpoint {setpoint}, load \
         {load}, command {command}; loads taken {}, setpoints rejected {:?}",
        last.load_seq, last.rejected_setpoints
    );
    assert!(matched.is_empty(), "a subscriber matched {matched:?}");
    assert_eq!((setpoint, load, command), (0, 0, 1), "robot {a_robot}");
    assert_eq!(last.load_seq, 0);
    assert!(last.rejected_setpoints.iter().all(|&r| r == 0));
}

/// Two hosts on one machine: each a network namespace of its own, joined by a veth pair with
/// test addresses, whose processes each see the host's own /dev/shm and /tmp/iceoryx2 (a
/// directory of the host bind-mounted in a private mount namespace).
struct TwoHosts {
    ns: [String; 2],
    dirs: [std::path::PathBuf; 2],
    addr: [String; 2],
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out = std::process::Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("ip {}: {e}", args.join(" ")))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

impl TwoHosts {
    /// The hosts, or why they cannot be made here.
    fn make() -> Result<Self, String> {
        if !rustix::process::geteuid().is_root() {
            return Err("not root".into());
        }
        let id = std::process::id();
        let net = 1 + id % 250;
        let hosts = TwoHosts {
            ns: [format!("fdA{id}"), format!("fdB{id}")],
            dirs: [0, 1].map(|h| std::env::temp_dir().join(format!("fleet-{id}-{h}"))),
            addr: [format!("10.203.{net}.1"), format!("10.203.{net}.2")],
        };
        for d in &hosts.dirs {
            for sub in ["shm", "iox"] {
                std::fs::create_dir_all(d.join(sub)).map_err(|e| e.to_string())?;
            }
        }
        std::fs::create_dir_all("/tmp/iceoryx2").map_err(|e| e.to_string())?;
        let (va, vb) = (format!("va{id}"), format!("vb{id}"));
        for ns in &hosts.ns {
            ip(&["netns", "add", ns])?;
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
        }
        ip(&[
            "link",
            "add",
            &va,
            "netns",
            &hosts.ns[0],
            "type",
            "veth",
            "peer",
            "name",
            &vb,
            "netns",
            &hosts.ns[1],
        ])?;
        for (h, dev) in [(0, &va), (1, &vb)] {
            let cidr = format!("{}/24", hosts.addr[h]);
            ip(&["-n", &hosts.ns[h], "addr", "add", &cidr, "dev", dev])?;
            ip(&["-n", &hosts.ns[h], "link", "set", dev, "up"])?;
        }
        Ok(hosts)
    }

    /// Starts `program args` on host `h`.
    fn spawn(&self, h: usize, program: &str, args: &[&str]) -> Proc {
        let d = self.dirs[h].display();
        let script = format!(
            "mount --bind {d}/shm /dev/shm && mount --bind {d}/iox /tmp/iceoryx2 && exec \"$0\" \"$@\""
        );
        let bin = frictiond_tests::bin(program);
        let mut all = vec![
            "netns",
            "exec",
            &self.ns[h],
            "unshare",
            "--mount",
            "--propagation",
            "private",
            "sh",
            "-c",
            &script,
            bin.to_str().unwrap(),
        ];
        all.extend_from_slice(args);
        Proc::start(program, std::process::Command::new("ip"), &all)
    }
}

impl Drop for TwoHosts {
    fn drop(&mut self) {
        for ns in &self.ns {
            let _ = ip(&["netns", "del", ns]);
        }
        for d in &self.dirs {
            let _ = std::fs::remove_dir_all(d);
        }
    }
}

#[test]
fn two_hosts_in_namespaces_over_a_veth_pair() {
    let hosts = match TwoHosts::make() {
        Ok(h) => h,
        Err(reason) => {
            println!(
                "namespaces cannot be made here ({reason}); the loopback tests cover the fleet"
            );
            return;
        }
    };
    let robot = unique_robot("fleetns");
    let endpoint = format!("tcp/{}:7447", hosts.addr[0]);
    let cfg = config(CONFIG);
    let cfg = cfg.to_str().unwrap();
    let mut sim = hosts.spawn(0, "hal-sim", &["--config", cfg, "--robot", &robot]);
    let mut daemon = hosts.spawn(0, "frictiond", &["run", "--config", cfg, "--robot", &robot]);
    let mut gateway = hosts.spawn(
        0,
        "frictionmon",
        &["gateway", "--host", "hostA", "--listen", &endpoint],
    );
    let start = Instant::now();
    let mut fleet = hosts.spawn(
        1,
        "frictionmon",
        &[
            "fleet",
            "--json",
            "--connect",
            &endpoint,
            "--interval",
            "0.05",
        ],
    );
    let seen = poll_until(Duration::from_secs(15), || {
        std::thread::sleep(Duration::from_millis(20));
        last_row(&fleet, "hostA", &robot).filter(|r| r["alive"] == true)
    });
    let took = start.elapsed();
    assert!(
        seen.is_some(),
        "B never saw A's robot; fleet:\n{}\ngateway:\n{}\ndaemon:\n{}",
        fleet.log(),
        gateway.log(),
        daemon.log()
    );
    // A's `stats` and B's `stats --remote`, side by side over the same second.
    let remote = format!("hostA/{robot}");
    let mut local = hosts.spawn(
        0,
        "frictionmon",
        &["stats", "--json", "--robot", &robot, "--duration", "1"],
    );
    let mut far = hosts.spawn(
        1,
        "frictionmon",
        &[
            "stats",
            "--json",
            "--remote",
            &remote,
            "--connect",
            &endpoint,
            "--duration",
            "1",
        ],
    );
    let mut totals = Vec::new();
    for p in [&mut local, &mut far] {
        let st = p.expect_exit(Duration::from_secs(10));
        let log = p.log();
        assert!(st.success(), "{log}");
        let json = &log[log.find('{').unwrap()..];
        let summary: Value = serde_json::from_str(json).unwrap_or_else(|e| panic!("{e}: {log}"));
        totals.push(summary["totals"].clone());
    }
    let (cycles_a, cycles_b) = (
        totals[0]["cycles"].as_u64().unwrap(),
        totals[1]["cycles"].as_u64().unwrap(),
    );
    assert_eq!(totals[0]["faults"], totals[1]["faults"]);
    println!("totals A {} / B {}", totals[0], totals[1]);
    daemon.signal("KILL");
    let killed = Instant::now();
    let lost = poll_until(Duration::from_secs(10), || {
        std::thread::sleep(Duration::from_millis(20));
        last_row(&fleet, "hostA", &robot).filter(|r| r["alive"] == false)
    });
    let loss = killed.elapsed();
    println!(
        "namespaces with a veth pair: B saw A's robot after {:.2} s; cycles A {cycles_a}, B \
         {cycles_b}; the kill shown after {:.2} s",
        took.as_secs_f64(),
        loss.as_secs_f64()
    );
    for p in [&mut fleet, &mut gateway, &mut sim] {
        p.signal("INT");
        p.expect_exit(Duration::from_secs(5));
    }
    daemon.expect_exit(Duration::from_secs(5));
    assert!(took < Duration::from_secs(5), "{took:?}");
    // The shipped configuration: 3000 Hz, stats at 20 Hz, 150 cycles a stats period. The two
    // windows end within a period of each other, and B's last snapshot is at most one late.
    assert!(
        cycles_a.abs_diff(cycles_b) <= 2 * 150,
        "A {cycles_a}, B {cycles_b}"
    );
    assert!(
        lost.is_some() && loss < Duration::from_secs(2),
        "{loss:?}: {}",
        fleet.log()
    );
}
