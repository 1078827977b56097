//! No import circles: within each crate of daemon/ and shared/ (and the frictiond binary), the
//! top-level modules form an acyclic graph. A circle fails here, named.
//!
//! How it checks: the modules a crate root (`lib.rs`, `main.rs`) declares with `mod` are the
//! nodes, a folder module with everything in it counting as one. An edge from A to B is any
//! `crate::B` path in A's files (`use crate::B::..`, `crate::{B, ..}`, a qualified path or a
//! macro exported from B), or `super::B` in a top-level file. Test modules (from
//! `#[cfg(test)]` on) are left out, they may use what they test from anywhere, and so are
//! comments (a doc link is no import). The strongly
//! connected components of the graph (Tarjan) must all be single modules.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The crate roots checked: every crate of shared/, the daemon's library and its binary.
fn roots() -> Vec<PathBuf> {
    let mut roots = vec![
        workspace().join("daemon/src/lib.rs"),
        workspace().join("daemon/src/bin/frictiond/main.rs"),
    ];
    let mut shared: Vec<PathBuf> = std::fs::read_dir(workspace().join("shared"))
        .unwrap()
        .map(|e| e.unwrap().path().join("src/lib.rs"))
        .filter(|p| p.exists())
        .collect();
    shared.sort();
    roots.extend(shared);
    roots
}

/// The code of a file without its test modules and comments (a doc link is no import).
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let text = match text.find("#[cfg(test)]") {
        Some(i) => &text[..i],
        None => &text[..],
    };
    text.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Every .rs file of a folder, recursively.
fn files_in(dir: &Path, out: &mut Vec<PathBuf>) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                files_in(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
}

/// Top-level modules of the crate at `root`: name -> (its top-level file, all its files).
fn modules(root: &Path) -> BTreeMap<String, (PathBuf, Vec<PathBuf>)> {
    let dir = root.parent().unwrap();
    let mut out = BTreeMap::new();
    for line in code(root).lines() {
        let l = line.trim();
        let l = l.strip_prefix("pub ").unwrap_or(l);
        let Some(name) = l.strip_prefix("mod ").and_then(|r| r.strip_suffix(';')) else {
            continue;
        };
        let file = dir.join(format!("{name}.rs"));
        let folder = dir.join(name);
        let top = if file.exists() {
            file.clone()
        } else {
            folder.join("mod.rs")
        };
        let mut all = vec![top.clone()];
        files_in(&folder, &mut all);
        all.sort();
        all.dedup();
        out.insert(name.to_string(), (top, all));
    }
    out
}

/// The names `crate::NAME` (or `super::NAME` when `top`) refers to in `text`.
fn referenced(text: &str, top: bool) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut prefixes = vec!["crate::"];
    if top {
        prefixes.push("super::");
    }
    for prefix in prefixes {
        for (i, _) in text.match_indices(prefix) {
            let rest = &text[i + prefix.len()..];
            if let Some(group) = rest.strip_prefix('{') {
                let end = group.find('}').unwrap_or(group.len());
                for item in group[..end].split(',') {
                    out.insert(ident(item.trim()));
                }
            } else {
                out.insert(ident(rest));
            }
        }
    }
    out
}

/// The import graph of one crate: module -> modules it uses.
fn graph(root: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mods = modules(root);
    mods.iter()
        .map(|(name, (top, files))| {
            let mut used = BTreeSet::new();
            for f in files {
                used.extend(referenced(&code(f), f == top));
            }
            used.retain(|u| u != name && mods.contains_key(u));
            (name.clone(), used)
        })
        .collect()
}

/// The strongly connected components with more than one module (Tarjan's algorithm).
fn circles(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct State<'a> {
        g: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on_stack: BTreeSet<&'a str>,
        next: usize,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        s.index.insert(v, s.next);
        s.low.insert(v, s.next);
        s.next += 1;
        s.stack.push(v);
        s.on_stack.insert(v);
        for w in &s.g[v] {
            let w = w.as_str();
            if !s.index.contains_key(w) {
                visit(s, w);
                let lw = s.low[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if s.on_stack.contains(w) {
                let iw = s.index[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if s.low[v] == s.index[v] {
            let mut component = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack.remove(w);
                component.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if component.len() > 1 {
                component.sort();
                s.out.push(component);
            }
        }
    }
    let mut s = State {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in g.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.out
}

#[test]
fn the_daemon_and_the_shared_crates_have_no_import_circle() {
    let mut problems = Vec::new();
    let mut checked = 0;
    for root in roots() {
        let g = graph(&root);
        // A crate of one file has no modules to be circular.
        if g.is_empty() {
            continue;
        }
        checked += 1;
        for c in circles(&g) {
            let edges: Vec<String> = c
                .iter()
                .map(|m| {
                    let inside: Vec<&String> = g[m].iter().filter(|u| c.contains(u)).collect();
                    format!("{m} -> {inside:?}")
                })
                .collect();
            problems.push(format!("{}: {}", root.display(), edges.join("; ")));
        }
    }
    assert!(checked >= 6, "crates with modules found: {checked}");
    assert!(
        problems.is_empty(),
        "import circles:\n{}",
        problems.join("\n")
    );
}

/// The check finds a circle where there is one.
#[test]
fn a_circle_is_found() {
    let g: BTreeMap<String, BTreeSet<String>> = [
        ("run", vec!["pacing"]),
        ("pacing", vec!["ports"]),
        ("ports", vec!["run"]),
        ("cycle", vec!["run"]),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.into_iter().map(String::from).collect()))
    .collect();
    assert_eq!(circles(&g), [vec!["pacing", "ports", "run"]]);
    assert_eq!(
        referenced("use crate::{a, b::c};\nlet x = crate::d::e; super::f", true),
        ["a", "b", "d", "f"].into_iter().map(String::from).collect()
    );
}
