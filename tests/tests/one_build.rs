//! `cargo build --workspace` and `cargo test --workspace` build the workspace's crates, and every
//! dependency they share, with the same features: each is built once per profile. When a
//! dev-dependency turned on a feature of a shared dependency (cbindgen, toml's `std`, under
//! iceoryx2), both commands built iceoryx2 and everything on it, two rlibs of a crate lay in
//! target/release/deps, and a doctest once failed with "multiple different versions of crate".
//!
//! How it checks: `cargo tree` resolves the workspace's features twice, with normal and build
//! dependencies only (what `cargo build` builds) and with dev-dependencies too (what `cargo
//! test` builds). Every feature set a package has in the first must be one it has in the second;
//! a dev-dependency may add builds of its own (a proc macro's syn), not change a shared one.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::collections::{BTreeMap, BTreeSet};

/// Package ("name version") -> the feature sets it is built with, for `edges`.
fn resolved(edges: &str) -> BTreeMap<String, BTreeSet<String>> {
    let text = frictiond_tests::cargo_tree(&[
        "--workspace",
        "--edges",
        edges,
        "--prefix",
        "none",
        "--format",
        "{p}|{f}",
    ]);
    let mut map: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for line in text.lines() {
        let line = line.replace(" (*)", "");
        let Some((package, features)) = line.split_once('|') else {
            continue;
        };
        let mut words = package.split_whitespace();
        let key = format!(
            "{} {}",
            words.next().unwrap_or(""),
            words.next().unwrap_or("")
        );
        map.entry(key)
            .or_default()
            .insert(features.trim().to_string());
    }
    map
}

#[test]
fn build_and_test_build_every_shared_crate_with_the_same_features() {
    let build = resolved("normal,build");
    let test = resolved("normal,build,dev");
    assert!(build.len() > 100, "{} packages resolved", build.len());
    let changed: Vec<String> = build
        .iter()
        .filter(|(p, f)| test.get(*p).is_some_and(|t| !f.is_subset(t)))
        .map(|(p, f)| format!("{p}: cargo build {f:?}, cargo test {:?}", test[p]))
        .collect();
    assert!(
        changed.is_empty(),
        "a dev-dependency changes the features of a shared dependency (ask for them in the \
         normal dependency too):\n{}",
        changed.join("\n")
    );
}
