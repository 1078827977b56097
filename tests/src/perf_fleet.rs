//! The fleet phase of the benchmark: `frictionmon gateway` attached to the robots of a phase,
//! read by a zenoh subscriber in this process as a fleet view would: the gateway's CPU, and the
//! latency from each telemetry sample's stamp to its arrival here (one host, one clock).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use frictiond_contract::topic::Topic;
use frictiond_ipc::clock::now_ns;
use frictiond_record::decode::decode;
use frictiond_record::Payload;
use zenoh::Wait;

use frictionmon::fleet::session::Endpoints;

use crate::perf::{cpu_seconds, Dist};
use crate::Proc;

/// What one window with the gateway attached measured.
#[derive(Debug, Clone, Default)]
pub struct GatewayWindow {
    /// The gateway's CPU time per wall second, all robots (1.0 = one CPU).
    pub cpu: f64,
    /// Telemetry stamp to arrival here [ns].
    pub latency: Dist,
    /// Telemetry messages received in the window.
    pub messages: u64,
}

/// A running gateway and the subscriber that times its telemetry.
pub struct Observer {
    gateway: Proc,
    _session: zenoh::Session,
    _subscriber: zenoh::pubsub::Subscriber<()>,
    from: Arc<AtomicU64>,
    latencies: Arc<Mutex<Vec<u64>>>,
    cpu0: f64,
}

impl Observer {
    /// Starts `frictionmon gateway` on a free loopback port and subscribes to its telemetry.
    pub fn start() -> Self {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map_or(17447, |a| a.port());
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let host = format!("perf{}", std::process::id());
        let gateway = Proc::spawn(
            "frictionmon",
            &["gateway", "--host", &host, "--listen", &endpoint],
        );
        let session = frictionmon::fleet::session::open(&Endpoints {
            listen: Vec::new(),
            connect: vec![endpoint],
        })
        .expect("zenoh session");
        let from = Arc::new(AtomicU64::new(u64::MAX));
        let latencies = Arc::new(Mutex::new(Vec::new()));
        let (f, l) = (from.clone(), latencies.clone());
        let subscriber = session
            .declare_subscriber(format!("frictiond/{host}/*/telemetry"))
            .callback(move |sample| {
                let now = now_ns();
                if let Ok(Payload::Telemetry(t)) =
                    decode(Topic::Telemetry, &sample.payload().to_bytes())
                {
                    if t.stamp_ns >= f.load(Ordering::Relaxed) {
                        if let Ok(mut v) = l.lock() {
                            v.push(now.saturating_sub(t.stamp_ns));
                        }
                    }
                }
            })
            .wait()
            .expect("zenoh subscriber");
        Self {
            gateway,
            _session: session,
            _subscriber: subscriber,
            from,
            latencies,
            cpu0: 0.0,
        }
    }

    /// The window starts at `from_ns`.
    pub fn begin(&mut self, from_ns: u64) {
        self.from.store(from_ns, Ordering::Relaxed);
        self.cpu0 = cpu_seconds(self.gateway.pid());
    }

    /// Ends the window of `wall` seconds and the gateway.
    pub fn finish(mut self, wall: f64) -> GatewayWindow {
        let cpu = (cpu_seconds(self.gateway.pid()) - self.cpu0) / wall;
        self.from.store(u64::MAX, Ordering::Relaxed);
        let v = self.latencies.lock().map(|v| v.clone()).unwrap_or_default();
        self.gateway.interrupt(std::time::Duration::from_secs(5));
        GatewayWindow {
            cpu,
            messages: v.len() as u64,
            latency: Dist::of_values(v),
        }
    }
}
