//! URDF input: the shipped robots load as the chains their files describe, a DH arm written as
//! URDF reads back with the same dynamics, and every kind of bad file is refused naming the
//! element and the rule.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use frictiond_model::dynamics::{ArmModel, V7};
use frictiond_model::urdf;

fn robot_file(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../../config/robots/{name}/{name}.urdf"))
}

#[test]
fn panda_is_seven_revolute_joints_with_the_hand_merged_into_link_7() {
    let r = urdf::load(&robot_file("panda"), "panda_link0", "panda_link8").unwrap();
    let names: Vec<&str> = r.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        (1..=7)
            .map(|i| format!("panda_joint{i}"))
            .collect::<Vec<_>>()
    );
    // Links 1-7, the hand (0.73 kg) and two fingers (0.015 kg each) past the tip.
    let masses = [
        4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522,
    ];
    let expected: f64 = masses.iter().sum::<f64>() + 0.73 + 0.03;
    assert!(
        (r.chain.total_mass() - expected).abs() < 1e-12,
        "{}",
        r.chain.total_mass()
    );
    assert!(r.merged.contains(&"panda_leftfinger".to_string()));
    assert_eq!(r.joints[0].position, Some((-2.8973, 2.8973)));
    assert_eq!(r.joints[4].effort, Some(12.0));
    assert_eq!(r.joints[6].velocity, Some(2.61));
}

#[test]
fn ur5_is_six_joints_from_base_link_to_tool0() {
    let r = urdf::load(&robot_file("ur5"), "base_link", "tool0").unwrap();
    assert_eq!(r.chain.n(), 6);
    assert_eq!(r.joints[0].name, "shoulder_pan_joint");
    assert_eq!(r.joints[5].name, "wrist_3_joint");
    // base_link's 4 kg is fixed to the base and does not move.
    let moving = 3.7 + 8.393 + 2.275 + 1.219 + 1.219 + 0.1879;
    assert!((r.chain.total_mass() - moving).abs() < 1e-12);
}

#[test]
fn a_dh_arm_written_as_urdf_reads_back_with_the_same_dynamics() {
    let dh = ArmModel::lwr_default();
    let text = urdf::to_urdf("lwr", dh.nominal_chain(), &[]);
    let back = ArmModel::new(
        urdf::parse(&text, "base", "tip").unwrap().chain,
        [0.0, 0.0, -9.81],
    );
    let q = V7::from_column_slice(&[0.3, -0.7, 1.1, -1.4, 0.5, 0.9, -0.2]);
    let qd = V7::from_column_slice(&[0.5, -1.0, 0.8, 0.3, -0.6, 1.2, 2.0]);
    let qdd = V7::from_column_slice(&[-1.0, 0.4, 0.2, -0.9, 1.5, -0.3, 0.7]);
    let (a, b) = (dh.rnea(&q, &qd, &qdd), back.rnea(&q, &qd, &qdd));
    assert!((a - b).norm() < 1e-12 * a.norm(), "{a} vs {b}");
    let (ma, mb) = (dh.mass_matrix(&q), back.mass_matrix(&q));
    assert!((ma - mb).norm() < 1e-12 * ma.norm());
    let (ta, tb) = (dh.nominal_chain().tip(), back.nominal_chain().tip());
    assert!((ta.0 - tb.0).norm() < 1e-15 && (ta.1 - tb.1).norm() < 1e-15);
}

const LINK: &str = r#"<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>"#;

/// A two-joint arm base - a - b with the given pieces swapped in.
fn arm(a_inertial: &str, joint2_type: &str, extra: &str) -> String {
    format!(
        r#"<robot name="t"><link name="base"/><link name="a">{a_inertial}</link><link name="b">{LINK}</link>
        <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit effort="1" velocity="1"/></joint>
        <joint name="j2" type="{joint2_type}"><parent link="a"/><child link="b"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit effort="1" velocity="1"/></joint>
        {extra}</robot>"#
    )
}

fn refused(text: &str, base: &str, tip: &str) -> String {
    let e = urdf::parse(text, base, tip).unwrap_err();
    e.to_string()
}

#[test]
fn bad_urdfs_are_refused_naming_the_element_and_the_rule() {
    assert!(urdf::parse(&arm(LINK, "revolute", ""), "base", "b").is_ok());
    let cases: Vec<(String, &str, &str, &[&str])> = vec![
        (
            arm("", "revolute", ""),
            "base",
            "b",
            &["<link name=\"a\">", "no <inertial>"],
        ),
        (
            arm(LINK, "prismatic", ""),
            "base",
            "b",
            &["<joint name=\"j2\" type=\"prismatic\">", "only revolute"],
        ),
        (
            arm(LINK, "revolute", ""),
            "world",
            "b",
            &["<link name=\"world\"> not found", "base link", "a, b, base"],
        ),
        (
            arm(LINK, "revolute", ""),
            "base",
            "flange",
            &["<link name=\"flange\"> not found", "tip link"],
        ),
        (arm(LINK, "revolute", ""), "b", "base", &["is not below"]),
        (
            arm(
                LINK,
                "revolute",
                r#"<joint name="j3" type="fixed"><parent link="base"/><child link="b"/></joint>"#,
            ),
            "base",
            "b",
            &["<link name=\"b\">", "child of both", "j2", "j3", "a tree"],
        ),
        (
            arm(&LINK.replace("ixx=\"0.01\"", "ixx=\"nan\""), "revolute", ""),
            "base",
            "b",
            &["<link name=\"a\"><inertial>", "finite"],
        ),
        (
            arm(
                &LINK.replace("mass value=\"1\"", "mass value=\"-2\""),
                "revolute",
                "",
            ),
            "base",
            "b",
            &["<link name=\"a\"><inertial>", "mass must be >= 0", "-2"],
        ),
        (
            arm(
                &LINK.replace("izz=\"0.01\"", "izz=\"0.05\""),
                "revolute",
                "",
            ),
            "base",
            "b",
            &["<link name=\"a\"><inertial>", "triangle inequality"],
        ),
        (
            arm(LINK, "revolute", "").replace(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 0 0"/>"#),
            "base",
            "b",
            &["<joint name=\"j2\">", "axis", "non-zero"],
        ),
        (
            "<robot name=\"t\"><link name=\"a\"></robot>".into(),
            "a",
            "a",
            &["not a valid URDF"],
        ),
    ];
    for (text, base, tip, needles) in &cases {
        let msg = refused(text, base, tip);
        for n in *needles {
            assert!(msg.contains(n), "{msg:?} lacks {n:?}");
        }
    }
}

#[test]
fn more_than_seven_joints_are_refused_and_joints_off_the_chain_are_locked() {
    let mut text = String::from("<robot name=\"long\"><link name=\"l0\"/>");
    for i in 1..=8 {
        text += &format!(
            r#"<link name="l{i}">{LINK}</link><joint name="j{i}" type="revolute"><parent link="l{}"/><child link="l{i}"/><origin xyz="0 0 0.1"/><axis xyz="1 0 0"/><limit effort="1" velocity="1"/></joint>"#,
            i - 1
        );
    }
    let long = text.clone() + "</robot>";
    let msg = refused(&long, "l0", "l8");
    assert!(
        msg.contains("has 8 revolute joints") && msg.contains("1 to 7"),
        "{msg}"
    );
    // l0 to l7 are seven joints; j8 is past the tip and is merged at its zero position.
    let r = urdf::parse(&long, "l0", "l7").unwrap();
    assert_eq!(r.chain.n(), 7);
    assert!((r.chain.total_mass() - 8.0).abs() < 1e-12);
    assert_eq!(r.merged, vec!["l8".to_string()]);
    // A prismatic joint past the tip is fine: it is locked, not on the chain.
    let fingers = text.replace(
        r#"name="j8" type="revolute""#,
        r#"name="j8" type="prismatic""#,
    ) + "</robot>";
    assert!(urdf::parse(&fingers, "l0", "l7").is_ok());
}
