//! frictiond's dynamics against an implementation nobody here wrote: Pinocchio 4.1 (PyPI `pin`,
//! through `tests/python/pinocchio_reference.py`). The shipped robots (the Panda and the UR5
//! URDFs, the DLR arm's DH table written as URDF) and 21 random chains (1 to 7 joints, three of
//! each: off-axis joint axes, rpy origins, massive links fixed between joints, inertials with
//! their own rotated frames, a prismatic finger past the tip, a side branch, tilted gravity)
//! agree in RNEA, M, g and C(q, q') q' within 1e-9 relative.
//!
//! The test provisions Pinocchio itself: a virtual environment under `target/py-pinocchio`
//! (about 480 MB, made once).
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use frictiond_model::dynamics::{ArmModel, M7, V7};
use frictiond_model::splitmix::SplitMix64 as Rng;
use frictiond_model::urdf;
use frictiond_tests::venv::python_venv;

const PACKAGE: &str = "pin==4.1.0";
const SAMPLES: usize = 8;
/// Relative agreement asked: |ours - Pinocchio| <= TOL * max(|Pinocchio|, FLOOR) in the 2-norm
/// (the floor keeps a quantity that is zero by symmetry, like g of a vertical first joint,
/// from turning rounding into a relative error).
const TOL: f64 = 1e-9;
const FLOOR: f64 = 1e-3;

struct Case {
    name: String,
    urdf: String,
    base: String,
    tip: String,
    gravity: [f64; 3],
}

fn v3(rng: &mut Rng, lo: f64, hi: f64) -> String {
    format!(
        "{:?} {:?} {:?}",
        rng.range(lo, hi),
        rng.range(lo, hi),
        rng.range(lo, hi)
    )
}

/// A link with a random physical inertial: principal moments from three positive numbers (so
/// the triangle inequality holds), turned by a random rpy of the inertial frame.
fn link(rng: &mut Rng, name: &str) -> String {
    let (a, b, c) = (
        rng.range(0.001, 0.03),
        rng.range(0.001, 0.03),
        rng.range(0.001, 0.03),
    );
    format!(
        r#"<link name="{name}"><inertial><origin xyz="{}" rpy="{}"/><mass value="{:?}"/><inertia ixx="{:?}" iyy="{:?}" izz="{:?}" ixy="0" ixz="0" iyz="0"/></inertial></link>"#,
        v3(rng, -0.1, 0.1),
        v3(rng, -PI, PI),
        rng.range(0.3, 4.0),
        b + c,
        a + c,
        a + b
    )
}

fn joint(rng: &mut Rng, name: &str, kind: &str, parent: &str, child: &str) -> String {
    let axis = loop {
        let (x, y, z) = (
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        );
        if (x * x + y * y + z * z).sqrt() > 0.2 {
            break format!("{x:?} {y:?} {z:?}");
        }
    };
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><origin xyz="{}" rpy="{}"/><axis xyz="{axis}"/><limit lower="-3" upper="3" effort="100" velocity="3"/></joint>"#,
        v3(rng, -0.3, 0.3),
        v3(rng, -PI, PI)
    )
}

/// A random chain of `n` revolute joints; every second joint is followed by a massive link on a
/// fixed joint, the tip carries a prismatic finger, and a chain of 3 or more a side branch.
fn random_chain(seed: u64, n: usize) -> Case {
    let mut rng = Rng(seed);
    let mut s = format!("<robot name=\"random{seed}\"><link name=\"base\"/>");
    let mut parent = "base".to_string();
    for i in 1..=n {
        let child = format!("l{i}");
        s += &link(&mut rng, &child);
        s += &joint(&mut rng, &format!("j{i}"), "revolute", &parent, &child);
        parent = child;
        if i % 2 == 0 {
            let fixed = format!("f{i}");
            s += &link(&mut rng, &fixed);
            s += &joint(&mut rng, &format!("fixed{i}"), "fixed", &parent, &fixed);
            parent = fixed;
        }
    }
    s += &link(&mut rng, "finger");
    s += &joint(&mut rng, "finger_joint", "prismatic", &parent, "finger");
    if n >= 3 {
        s += &link(&mut rng, "branch");
        s += &joint(&mut rng, "branch_joint", "revolute", "l2", "branch");
    }
    s += "</robot>";
    let mut g = [
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
    ];
    let norm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    g.iter_mut().for_each(|x| *x *= 9.81 / norm);
    Case {
        name: format!("random {n} joints (seed {seed})"),
        urdf: s,
        base: "base".into(),
        tip: parent,
        gravity: g,
    }
}

fn shipped(robot: &str, base: &str, tip: &str) -> Case {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../config/robots/{robot}/{robot}.urdf"));
    Case {
        name: robot.into(),
        urdf: std::fs::read_to_string(path).unwrap(),
        base: base.into(),
        tip: tip.into(),
        gravity: [0.0, 0.0, -9.81],
    }
}

fn dlr() -> Case {
    let cfg = frictiond_model::config::load(&frictiond_tests::config("dlr-medical.toml")).unwrap();
    Case {
        name: "dlr-medical (DH table as URDF)".into(),
        urdf: urdf::to_urdf("dlr", cfg.model.arm.nominal_chain(), &[]),
        base: "base".into(),
        tip: "tip".into(),
        gravity: cfg.config.robot.gravity,
    }
}

/// The standard output of `cmd` fed `input` on its standard input; it must exit 0 within
/// 120 s (`what` names it in the failure).
fn piped(cmd: &mut Command, input: &str, what: &str) -> String {
    let mut child = cmd
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || tx.send(child.wait_with_output()));
    let out = rx
        .recv_timeout(Duration::from_secs(120))
        .unwrap_or_else(|_| panic!("{what} answers within 120 s"))
        .unwrap();
    assert!(
        out.status.success(),
        "{what} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Pinocchio's answers to `lines` for `case`.
fn pinocchio(case: &Case, file: &Path, lines: &str) -> Vec<serde_json::Value> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("python/pinocchio_reference.py");
    let g: Vec<String> = case.gravity.iter().map(|v| format!("{v:?}")).collect();
    let mut cmd = Command::new(python());
    cmd.arg(script)
        .arg(file)
        .args([&case.base, &case.tip, "--gravity"])
        .args(&g);
    piped(
        &mut cmd,
        lines,
        &format!("{}: pinocchio_reference.py", case.name),
    )
    .lines()
    .map(|l| serde_json::from_str(l).unwrap())
    .collect()
}

fn python() -> &'static PathBuf {
    static PYTHON: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    PYTHON.get_or_init(|| python_venv("py-pinocchio", PACKAGE, "pinocchio", "pin", "4.1."))
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// ||a - b|| / max(||b||, FLOOR) over the first n entries.
fn rel(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt();
    let r: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    d / r.max(FLOOR)
}

/// SAMPLES random states of `n` joints, and the same as the JSON lines both tools read.
fn states(n: usize, seed: u64) -> (Vec<[V7; 3]>, String) {
    let mut rng = Rng(seed);
    let states: Vec<[V7; 3]> = (0..SAMPLES)
        .map(|_| {
            let mut v = |lo, hi| V7::from_fn(|i, _| if i < n { rng.range(lo, hi) } else { 0.0 });
            [v(-PI, PI), v(-2.0, 2.0), v(-3.0, 3.0)]
        })
        .collect();
    let list = |v: &V7| serde_json::json!(v.iter().take(n).copied().collect::<Vec<f64>>());
    let lines = states
        .iter()
        .map(|[q, qd, qdd]| {
            serde_json::json!({"q": list(q), "q_dot": list(qd), "q_ddot": list(qdd)}).to_string()
                + "\n"
        })
        .collect();
    (states, lines)
}

/// frictiond's library answers in the JSON form both tools print.
fn library(arm: &ArmModel, states: &[[V7; 3]]) -> Vec<serde_json::Value> {
    let n = arm.n();
    let first = |v: &V7| v.iter().take(n).copied().collect::<Vec<f64>>();
    states
        .iter()
        .map(|[q, qd, qdd]| {
            let m: M7 = arm.mass_matrix(q);
            let rows: Vec<Vec<f64>> = (0..n)
                .map(|i| (0..n).map(|j| m[(i, j)]).collect())
                .collect();
            serde_json::json!({
                "tau": first(&arm.rnea(q, qd, qdd)),
                "M": rows,
                "g": first(&arm.gravity(q)),
                "c": first(&(arm.coriolis_matrix(q, qd) * qd)),
            })
        })
        .collect()
}

/// The worst relative error of RNEA, M, g and C q' between two lists of answers.
fn worst_of(ours: &[serde_json::Value], reference: &[serde_json::Value]) -> [f64; 4] {
    assert_eq!(ours.len(), reference.len());
    let flat = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .flat_map(|x| {
                if x.is_array() {
                    numbers(x)
                } else {
                    vec![x.as_f64().unwrap()]
                }
            })
            .collect()
    };
    let mut worst = [0.0f64; 4];
    for (a, b) in ours.iter().zip(reference) {
        for (w, key) in worst.iter_mut().zip(["tau", "M", "g", "c"]) {
            *w = w.max(rel(&flat(&a[key]), &flat(&b[key])));
        }
    }
    worst
}

/// A URDF in a file of its own for the reference script (removed after).
fn with_file<T>(text: &str, tag: &str, f: impl FnOnce(&Path) -> T) -> T {
    let file = std::env::temp_dir().join(format!(
        "frictiond-pinocchio-{}-{tag}.urdf",
        std::process::id()
    ));
    std::fs::write(&file, text).unwrap();
    let out = f(&file);
    std::fs::remove_file(&file).unwrap();
    out
}

/// The worst relative error of RNEA, M, g and C q' over SAMPLES random states.
fn compare(case: &Case, seed: u64) -> [f64; 4] {
    let robot = urdf::parse(&case.urdf, &case.base, &case.tip)
        .unwrap_or_else(|e| panic!("{}: {e}", case.name));
    let arm = ArmModel::new(robot.chain, case.gravity);
    let (states, lines) = states(arm.n(), seed);
    let answers = with_file(&case.urdf, &seed.to_string(), |file| {
        pinocchio(case, file, &lines)
    });
    assert_eq!(answers.len(), SAMPLES, "{}", case.name);
    worst_of(&library(&arm, &states), &answers)
}

#[test]
fn dynamics_agree_with_pinocchio_on_shipped_and_random_chains() {
    let mut cases = vec![
        shipped("panda", "panda_link0", "panda_link8"),
        shipped("ur5", "world", "tool0"),
        dlr(),
    ];
    for n in 1..=7 {
        for k in 0..3 {
            cases.push(random_chain(1000 + 10 * n as u64 + k, n));
        }
    }
    let mut report = String::from("case: worst relative error of RNEA, M, g, C q'\n");
    let mut failed = Vec::new();
    for (i, case) in cases.iter().enumerate() {
        let worst = compare(case, 77 + i as u64);
        let _ = writeln!(
            report,
            "{}: {:.1e} {:.1e} {:.1e} {:.1e}",
            case.name, worst[0], worst[1], worst[2], worst[3]
        );
        if worst.iter().any(|&e| e.is_nan() || e > TOL) {
            failed.push(case.name.clone());
        }
    }
    eprintln!("{report}");
    assert!(
        failed.is_empty(),
        "disagree with Pinocchio beyond {TOL:e}: {failed:?}\n{report}"
    );
}

/// `frictiond model CONFIG --eval -` (the command users compare with their vendor's numbers) on
/// the shipped configurations; the DLR arm's DH table reaches Pinocchio through
/// `frictiond model --urdf`.
#[test]
fn frictiond_model_eval_agrees_with_pinocchio_for_the_shipped_configurations() {
    let frictiond = frictiond_tests::bin("frictiond");
    let run = |args: &[&str], input: &str| -> String {
        piped(
            Command::new(&frictiond).args(args),
            input,
            &format!("frictiond {args:?}"),
        )
    };
    let mut report = String::new();
    for (config, base, tip, n) in [
        ("panda.toml", "panda_link0", "panda_link8", 7),
        ("ur5.toml", "world", "tool0", 6),
        ("dlr-medical.toml", "base", "tip", 7),
    ] {
        let path = frictiond_tests::config(config);
        let cfg = path.to_str().unwrap();
        let valid = frictiond_model::config::load(&path).unwrap();
        let text = match &valid.robot.urdf {
            Some(u) => std::fs::read_to_string(u).unwrap(),
            None => run(&["model", cfg, "--urdf"], ""),
        };
        let case = Case {
            name: config.into(),
            urdf: text,
            base: base.into(),
            tip: tip.into(),
            gravity: valid.config.robot.gravity,
        };
        let (_, lines) = states(n, 5);
        let ours: Vec<serde_json::Value> = run(&["model", cfg, "--eval", "-"], &lines)
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        let reference = with_file(&case.urdf, config, |file| pinocchio(&case, file, &lines));
        let worst = worst_of(&ours, &reference);
        let _ = writeln!(
            report,
            "{config}: {:.1e} {:.1e} {:.1e} {:.1e}",
            worst[0], worst[1], worst[2], worst[3]
        );
        assert!(
            worst.iter().all(|&e| e <= TOL),
            "{config} disagrees with Pinocchio: {report}"
        );
    }
    eprintln!("frictiond model --eval against Pinocchio (RNEA, M, g, C q'):\n{report}");
}
