//! The link side end to end (issue 22): hal-sim pushes link 4 of the DLR arm with 20 N during
//! the E1 trajectory, frictiond over shared memory detects it, names the link and reacts as
//! configured; then the push ends and the arm goes back on its reference without a jump. Once
//! per reaction in lockstep, the reflex also in real time, and a push on the flange (link 7).
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use frictiond_contract::{REACTION_NONE, REACTION_RECOVERING};
use frictiond_model::config::CollisionReaction;
use frictiond_tests::contact::{engaged_code, judge, push_on_link_4, push_on_link_7, scenario};
use frictiond_tests::experiment::{record, record_until};
use frictiond_tests::machine::{exclusive, shared};

const AT: f64 = 3.0;
const HOLD: f64 = 0.3;
const SECONDS: f64 = 6.5;

fn check(c: &frictiond_tests::contact::Contact, link: u32) {
    println!("{c:?}");
    let d = c.detection_s.expect("the push is detected");
    assert!(d <= 0.010, "{}: detected after {:.1} ms", c.name, d * 1e3);
    assert_eq!(c.link, link, "{}: the link named", c.name);
    // None, in real time too outside what machine stalls spoil (`judge`).
    assert!(
        c.false_detections.is_empty(),
        "{}: no contact before the push",
        c.name
    );
    match c.reaction {
        CollisionReaction::Report => assert_eq!(c.reactions, [REACTION_NONE], "{}", c.name),
        r => {
            assert!(c.collision_s.is_some(), "{}: a collision", c.name);
            assert_eq!(
                c.reactions,
                [
                    REACTION_NONE,
                    engaged_code(r),
                    REACTION_RECOVERING,
                    REACTION_NONE
                ],
                "{}: entered, released, recovered",
                c.name
            );
            assert!(
                c.recovery_jump_rad < 2e-3,
                "{}: recovery commands a jump of {:.2} mrad",
                c.name,
                c.recovery_jump_rad * 1e3
            );
        }
    }
    if c.reaction == CollisionReaction::Stop {
        assert!(c.braked, "{}: stop brakes", c.name);
    }
    if matches!(
        c.reaction,
        CollisionReaction::Gravity | CollisionReaction::Reflex
    ) {
        let r = c.release_s.expect("the contact force falls");
        assert!(
            r <= 0.100,
            "{}: half the force after {:.0} ms",
            c.name,
            r * 1e3
        );
        // Entered without a torque step: the command moves by less than 2 % of tau_max per
        // cycle (as a payload's blend, tests/payload.rs).
        let cfg = frictiond_tests::config("dlr-medical.toml");
        let tau_max = frictiond_model::config::load(&cfg).unwrap().model.tau_max;
        for i in 0..7 {
            assert!(
                c.entry_step_nm[i] < 0.02 * tau_max[i],
                "{}: motor {} steps by {:.2} Nm",
                c.name,
                i + 1,
                c.entry_step_nm[i]
            );
        }
    }
}

#[test]
fn a_push_on_link_4_is_detected_named_and_answered_by_every_reaction() {
    for reaction in [
        CollisionReaction::Report,
        CollisionReaction::Stop,
        CollisionReaction::Gravity,
        CollisionReaction::Reflex,
    ] {
        let name = format!("e4-push-4-{}", reaction.name());
        let rec = {
            let _machine = shared();
            record(&scenario(
                &name,
                reaction,
                SECONDS,
                &push_on_link_4(AT, HOLD),
            ))
            .unwrap()
        };
        check(&judge(&rec, AT, 20.0), 4);
    }
}

#[test]
fn a_push_on_the_flange_names_link_7() {
    let s = scenario(
        "e4-push-7",
        CollisionReaction::Reflex,
        SECONDS,
        &push_on_link_7(AT, HOLD),
    );
    let rec = {
        let _machine = shared();
        record(&s).unwrap()
    };
    check(&judge(&rec, AT, 20.0), 7);
}

#[test]
fn every_reaction_answers_a_push_in_real_time_too() {
    let _machine = exclusive();
    let mut judged = 0;
    for reaction in [
        CollisionReaction::Report,
        CollisionReaction::Stop,
        CollisionReaction::Gravity,
        CollisionReaction::Reflex,
    ] {
        let name = format!("e4-push-4-{}-rt", reaction.name());
        let s = scenario(&name, reaction, SECONDS, &push_on_link_4(AT, HOLD)).real_time();
        // A machine stall holds the motors (hal-sim's watchdog) or FAULTs frictiond: the torque
        // applied is not the one commanded, which the link side rightly sees as an external
        // torque (false contacts, issue 22). `judge` leaves such cycles out; a stall from the
        // push to the end of the recovery leaves nothing to judge, and the run is repeated. A
        // machine that stalls in every try (seen: 3 - 5 stalls in 6.5 s on a 2-vCPU VM) leaves
        // that reaction unjudged, reported; lockstep judges every one of them above.
        let tried = record_until(&s, 5, |r| {
            let end = AT + HOLD + r.config.collision.release_s + 0.5;
            !r.stall_windows().overlap(AT - 0.05, end)
        });
        match tried {
            Ok((rec, stalls)) => {
                stalls.iter().for_each(|l| println!("{l}"));
                check(&judge(&rec, AT, 20.0), 4);
                judged += 1;
            }
            Err(e) => println!("{e}\n{name}: not judged"),
        }
    }
    assert!(judged > 0, "machine stalls hit the push in every run");
}
