//! The C SDK is built from the contract and the IPC layer only: its dependency tree (normal and
//! build dependencies, as `cargo tree` resolves them for this workspace) holds no nalgebra and
//! none of frictiond's model, so a vendor's bridge does not build the robot's mathematics.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

#[test]
fn the_sdk_depends_on_the_contract_and_ipc_only() {
    let text = frictiond_tests::cargo_tree(&[
        "--package",
        "frictiond-bridge",
        "--edges",
        "normal,build",
        "--prefix",
        "none",
        "--format",
        "{p}",
    ]);
    let crates: std::collections::BTreeSet<&str> = text
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    for needed in [
        "frictiond-bridge",
        "frictiond-contract",
        "frictiond-ipc",
        "iceoryx2",
    ] {
        assert!(crates.contains(needed), "{needed} missing from:\n{text}");
    }
    for banned in ["nalgebra", "frictiond-model", "wide", "simba"] {
        assert!(
            !crates.contains(banned),
            "the SDK depends on {banned}:\n{text}"
        );
    }
    println!(
        "the SDK's dependency tree: {} crates, no nalgebra",
        crates.len()
    );
}
