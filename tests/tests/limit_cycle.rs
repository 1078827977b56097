//! scratch
#![allow(clippy::unwrap_used)]
use frictiond_model::config::Joints;
use frictiond_tests::experiment::{simulate, Trace};
use frictiond_tests::report::{e3_pair, E2_AFTER_S, E2_WINDOW_S};

fn p2p(t: &Trace) -> [f64; 7] {
    let res = t.config.plant.encoder_resolution;
    t.end_points(E2_WINDOW_S, E2_AFTER_S)
        .1
        .map(|x| (x / res).round())
}

#[test]
fn tune() {
    let (alone, with) = e3_pair("", 1);
    let a = simulate(&alone).unwrap();
    println!("alone {:?}", p2p(&a.trace()));
    for (rest, f) in [
        (1e9, 0.5),
        (2e-5, 0.5),
        (1e-4, 0.5),
        (3e-4, 0.5),
        (1e-4, 1.0),
    ] {
        let mut w = with.clone();
        let e = w.edit.clone();
        w.edit = std::sync::Arc::new(move |c| {
            e(c);
            c.energy.rest_threshold_j = Joints::splat(rest);
            c.energy.retrip_factor = f;
        });
        let r = simulate(&w).unwrap();
        let trips = r.stats.last().map(|s| s.energy_trips);
        let rho_min = r.telemetry.iter().fold([1.0f64; 7], |m, t| {
            std::array::from_fn(|i| m[i].min(t.rho[i]))
        });
        println!(
            "rest {rest} f {f}: {:?} trips {trips:?} rho_min {:?}",
            p2p(&r.trace()),
            rho_min.map(|x| (x * 100.0).round() / 100.0)
        );
    }
}

#[test]
fn debug_j6() {
    let (_, with) = e3_pair("", 1);
    let mut w = with.clone();
    let e = w.edit.clone();
    w.edit = std::sync::Arc::new(move |c| {
        e(c);
        c.energy.rest_threshold_j = Joints::splat(1e-4);
    });
    let r = simulate(&w).unwrap();
    let tr = r.trace();
    for (k, t) in r.telemetry.iter().enumerate() {
        if k % 300 == 0 {
            let c = tr.cycles.iter().find(|c| c.seq == t.seq);
            println!("t {:.1} rest {:07b} trip {:07b} rho6 {:.2} rho7 {:.2} er6 {:.5} er7 {:.5} ef6 {:.5} th6 {:.6}", k as f64 / 3000.0, t.at_rest, t.energy_tripped, t.rho[5], t.rho[6], t.e_rest[5] * 1e3, t.e_rest[6] * 1e3, t.e_fric[5] * 1e3, c.map_or(0.0, |c| c.theta_m[5]));
        }
    }
}
