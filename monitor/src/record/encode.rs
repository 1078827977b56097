//! Encoders: hand-written for speed (3 kHz x 4 streams), into a reused String.

use frictiond_shared::contract::{
    Histogram, LoopStats, SensorSample, SimTruth, Telemetry, TorqueCommand,
};
use frictiond_shared::histogram::{difference, mean_ns, percentile_ns};
use frictiond_shared::validate::RejectReason;

use crate::model::dist;
use crate::names::{compensation_name, state_name, timing_name};

struct Obj<'a> {
    out: &'a mut String,
    first: bool,
}

impl<'a> Obj<'a> {
    fn new(out: &'a mut String) -> Self {
        out.push('{');
        Self { out, first: true }
    }

    fn key(&mut self, k: &str) {
        if !self.first {
            self.out.push(',');
        }
        self.first = false;
        self.out.push('"');
        self.out.push_str(k);
        self.out.push_str("\":");
    }

    fn u64(&mut self, k: &str, v: u64) {
        self.key(k);
        push_u64(self.out, v);
    }

    fn i64(&mut self, k: &str, v: i64) {
        self.key(k);
        self.out.push_str(itoa::Buffer::new().format(v));
    }

    fn opt_u64(&mut self, k: &str, v: Option<u64>) {
        self.key(k);
        match v {
            Some(v) => push_u64(self.out, v),
            None => self.out.push_str("null"),
        }
    }

    fn opt_f64(&mut self, k: &str, v: Option<f64>) {
        self.key(k);
        push_f64(self.out, v.unwrap_or(f64::NAN));
    }

    fn str(&mut self, k: &str, v: &str) {
        self.key(k);
        // Our strings are names and codes: no quote, backslash or control character.
        self.out.push('"');
        self.out.extend(
            v.chars()
                .filter(|c| *c != '"' && *c != '\\' && !c.is_control()),
        );
        self.out.push('"');
    }

    fn f64s(&mut self, k: &str, v: &[f64]) {
        self.key(k);
        self.out.push('[');
        for (i, x) in v.iter().enumerate() {
            if i > 0 {
                self.out.push(',');
            }
            push_f64(self.out, *x);
        }
        self.out.push(']');
    }

    fn u64s(&mut self, k: &str, v: &[u64]) {
        self.key(k);
        self.out.push('[');
        for (i, x) in v.iter().enumerate() {
            if i > 0 {
                self.out.push(',');
            }
            push_u64(self.out, *x);
        }
        self.out.push(']');
    }

    fn obj(&mut self, k: &str, body: impl FnOnce(&mut Obj)) {
        self.key(k);
        let mut o = Obj::new(self.out);
        body(&mut o);
        o.end();
    }

    fn null(&mut self, k: &str) {
        self.key(k);
        self.out.push_str("null");
    }

    fn end(self) {
        self.out.push('}');
    }
}

fn push_u64(out: &mut String, v: u64) {
    out.push_str(itoa::Buffer::new().format(v));
}

fn push_f64(out: &mut String, v: f64) {
    if v.is_finite() {
        out.push_str(ryu::Buffer::new().format_finite(v));
    } else {
        out.push_str("null");
    }
}

/// Appends the JSON of a `SensorSample`.
pub fn encode_sensor(out: &mut String, s: &SensorSample) {
    let mut o = Obj::new(out);
    o.u64("abi_version", s.abi_version.into());
    o.u64("n_joints", s.n_joints.into());
    o.u64("seq", s.seq);
    o.u64("stamp_ns", s.stamp_ns);
    o.u64("applied_seq", s.applied_seq);
    o.f64s("theta_m", &s.theta_m);
    o.f64s("tau", &s.tau);
    o.u64("status", s.status.into());
    o.u64("reserved", s.reserved.into());
    o.end();
}

/// Appends the JSON of a `TorqueCommand`.
pub fn encode_command(out: &mut String, c: &TorqueCommand) {
    let mut o = Obj::new(out);
    o.u64("abi_version", c.abi_version.into());
    o.u64("n_joints", c.n_joints.into());
    o.u64("seq", c.seq);
    o.u64("stamp_ns", c.stamp_ns);
    o.f64s("u_m", &c.u_m);
    o.u64("mode", c.mode.into());
    o.u64("fault", c.fault.into());
    o.end();
}

/// Appends the JSON of a `Telemetry`.
pub fn encode_telemetry(out: &mut String, t: &Telemetry) {
    let mut o = Obj::new(out);
    o.u64("abi_version", t.abi_version.into());
    o.u64("n_joints", t.n_joints.into());
    o.u64("seq", t.seq);
    o.u64("stamp_ns", t.stamp_ns);
    o.u64("cycle", t.cycle);
    o.i64("wake_latency_ns", t.wake_latency_ns);
    o.i64("compute_ns", t.compute_ns);
    o.i64("sample_age_ns", t.sample_age_ns);
    o.u64("state", t.state.into());
    o.u64("compensation", t.compensation.into());
    o.u64("fault", t.fault.into());
    o.u64("mode", t.mode.into());
    o.u64("pacing", t.pacing.into());
    o.i64("phase_error_ns", t.phase_error_ns.into());
    o.u64("flags", t.flags.into());
    o.f64s("q_d", &t.q_d);
    o.f64s("q_err", &t.q_err);
    o.f64s("tau_f_hat", &t.tau_f_hat);
    o.f64s("tau_f_model", &t.tau_f_model);
    o.f64s("e_fric", &t.e_fric);
    o.f64s("rho", &t.rho);
    o.f64s("u_m", &t.u_m);
    o.end();
}

fn encode_hist(o: &mut Obj, k: &str, h: &Histogram) {
    o.obj(k, |o| {
        o.u64("count", h.count);
        o.i64("min_ns", h.min_ns);
        o.i64("max_ns", h.max_ns);
        o.i64("sum_ns", h.sum_ns);
        o.opt_f64("mean_ns", mean_ns(h));
        o.opt_u64("p50_ns", percentile_ns(h, 0.5));
        o.opt_u64("p99_ns", percentile_ns(h, 0.99));
        o.opt_u64("p999_ns", percentile_ns(h, 0.999));
        o.u64s("buckets", &h.buckets);
    });
}

fn encode_interval_dist(o: &mut Obj, k: &str, newer: &Histogram, older: &Histogram) {
    let d = dist(&difference(newer, older), newer);
    o.obj(k, |o| {
        o.u64("count", d.count);
        o.opt_f64("mean_ns", d.mean_ns);
        o.opt_u64("p50_ns", d.p50_ns);
        o.opt_u64("p99_ns", d.p99_ns);
        o.opt_u64("p999_ns", d.p999_ns);
        o.opt_u64("max_ns", d.max_ns);
    });
}

/// Appends the JSON of a `LoopStats`; `prev` is the previous one of the same run, if any.
pub fn encode_stats(out: &mut String, s: &LoopStats, prev: Option<&LoopStats>) {
    let mut o = Obj::new(out);
    o.u64("abi_version", s.abi_version.into());
    o.u64("n_joints", s.n_joints.into());
    o.u64("seq", s.seq);
    o.u64("stamp_ns", s.stamp_ns);
    o.u64("period_ns", s.period_ns);
    o.u64("start_ns", s.start_ns);
    o.u64("cycles", s.cycles);
    o.u64("overruns", s.overruns);
    o.u64("missed_samples", s.missed_samples);
    o.u64("stale_episodes", s.stale_episodes);
    o.u64("faults", s.faults);
    o.u64("allocations", s.allocations);
    o.u64("port_allocations", s.port_allocations);
    o.u64("streams", s.streams);
    o.u64("receive_errors", s.receive_errors);
    o.u64("send_errors", s.send_errors);
    o.u64("connect_errors", s.connect_errors);
    o.u64s("rejected", &s.rejected);
    o.obj("rejected_by_reason", |o| {
        for r in RejectReason::ALL {
            o.u64(r.name(), s.rejected[r.index()]);
        }
    });
    o.i64("rt_cpu", s.rt_cpu.into());
    o.u64("rt_policy", s.rt_policy.into());
    o.i64("rt_priority", s.rt_priority.into());
    o.u64("rt_memory_locked", s.rt_memory_locked.into());
    o.u64("rt_degraded", s.rt_degraded.into());
    o.u64("state", s.state.into());
    o.u64("compensation", s.compensation.into());
    o.u64("timing", s.timing.into());
    o.i64("rt_dma_latency_us", s.rt_dma_latency_us.into());
    o.u64("pacing", s.pacing.into());
    o.str("state_name", &state_name(s.state));
    o.str("compensation_name", &compensation_name(s.compensation));
    o.str("timing_name", &timing_name(s.timing));
    o.f64s("e_fric_threshold", &s.e_fric_threshold);
    encode_hist(&mut o, "wake_latency", &s.wake_latency);
    encode_hist(&mut o, "compute", &s.compute);
    encode_hist(&mut o, "sample_age", &s.sample_age);
    match prev {
        Some(p) => o.obj("interval", |o| {
            o.u64("span_ns", s.stamp_ns.saturating_sub(p.stamp_ns));
            o.u64("cycles", s.cycles.saturating_sub(p.cycles));
            o.u64("overruns", s.overruns.saturating_sub(p.overruns));
            o.u64(
                "missed_samples",
                s.missed_samples.saturating_sub(p.missed_samples),
            );
            let rej = |x: &LoopStats| x.rejected.iter().fold(0u64, |a, b| a.saturating_add(*b));
            o.u64("rejected", rej(s).saturating_sub(rej(p)));
            encode_interval_dist(o, "wake_latency", &s.wake_latency, &p.wake_latency);
            encode_interval_dist(o, "compute", &s.compute, &p.compute);
            encode_interval_dist(o, "sample_age", &s.sample_age, &p.sample_age);
        }),
        None => o.null("interval"),
    }
    o.end();
}

/// Appends the JSON of a `SimTruth`.
pub fn encode_truth(out: &mut String, t: &SimTruth) {
    let mut o = Obj::new(out);
    o.u64("abi_version", t.abi_version.into());
    o.u64("n_joints", t.n_joints.into());
    o.u64("seq", t.seq);
    o.u64("stamp_ns", t.stamp_ns);
    o.f64s("q", &t.q);
    o.f64s("q_dot", &t.q_dot);
    o.f64s("theta_m", &t.theta_m);
    o.f64s("theta_m_dot", &t.theta_m_dot);
    o.f64s("tau", &t.tau);
    o.f64s("tau_f", &t.tau_f);
    o.f64s("friction_state", &t.friction_state);
    o.u64("stuck", t.stuck.into());
    o.u64("status", t.status.into());
    o.end();
}

/// Encodes received payloads one after another, as a recording or a live stream carries them:
/// `LoopStats` intervals are taken against the previous `LoopStats` of the same daemon run.
#[derive(Default)]
pub struct Encoder {
    buf: String,
    prev_stats: Option<Box<LoopStats>>,
}

impl Encoder {
    /// The JSON text of `payload` (valid until the next call).
    pub fn encode(&mut self, payload: &super::Payload) -> &str {
        use super::Payload;
        self.buf.clear();
        match payload {
            Payload::Sensor(p) => encode_sensor(&mut self.buf, p),
            Payload::Command(p) => encode_command(&mut self.buf, p),
            Payload::Telemetry(p) => encode_telemetry(&mut self.buf, p),
            Payload::SimTruth(p) => encode_truth(&mut self.buf, p),
            Payload::Stats(p) => {
                let prev = self
                    .prev_stats
                    .as_deref()
                    .filter(|prev| !crate::model::is_new_run(prev, p));
                encode_stats(&mut self.buf, p, prev);
                match &mut self.prev_stats {
                    Some(b) => **b = **p,
                    None => self.prev_stats = Some(p.clone()),
                }
            }
        }
        &self.buf
    }
}
