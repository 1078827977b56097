//! docs/CONTRACT.md's payload tables are generated from the contract's field tables: every
//! struct's size and every field's offset, type and meaning (its doc comment). A block
//! `<!-- fields of NAME -->` ... `<!-- end of fields -->` per struct holds it;
//! [`contract_md_tables_are_up_to_date`] fails when one is stale or missing (regenerate with
//! `FRICTIOND_UPDATE_GENERATED=1 cargo test -p frictiond-contract`). The prose around them is
//! written by hand.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

mod header;

use std::fmt::Write as _;
use std::path::PathBuf;

use frictiond_contract::fields::{Counter, Elem, Field, Table};
use frictiond_contract::LAYOUT;
use header::check_generated;

const END: &str = "<!-- end of fields -->";

fn begin(t: &Table) -> String {
    format!("<!-- fields of {} -->", t.name)
}

fn contract_md() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/CONTRACT.md")
}

fn type_of(f: &Field) -> String {
    let elem = match f.elem {
        Elem::Table(t) => t.name,
        e => e.name(),
    };
    if f.len == 0 {
        elem.to_string()
    } else {
        format!("{elem}[{}]", f.len)
    }
}

/// The generated block of `t`, markers included.
fn block(t: &Table) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "{}", begin(t));
    let _ = writeln!(o, "{} bytes, alignment {}:\n", t.size, t.align);
    let _ = writeln!(o, "| offset | field | type | meaning |\n|---|---|---|---|");
    for f in t.fields {
        let counter = match f.counter {
            Some(Counter::Anomaly) => "Counter (an anomaly): ",
            Some(Counter::Normal) => "Counter: ",
            None => "",
        };
        let _ = writeln!(
            o,
            "| {} | `{}` | {} | {counter}{} |",
            f.offset,
            f.name,
            type_of(f),
            f.doc.replace('|', "\\|")
        );
    }
    let _ = write!(o, "{END}");
    o
}

/// `doc` with every struct's block regenerated; the structs without a block.
fn regenerate(doc: &str) -> (String, Vec<&'static str>) {
    let mut out = doc.to_string();
    let mut missing = Vec::new();
    for (t, _, _) in LAYOUT {
        let Some(start) = out.find(&begin(t)) else {
            missing.push(t.name);
            continue;
        };
        let Some(len) = out[start..].find(END) else {
            missing.push(t.name);
            continue;
        };
        out.replace_range(start..start + len + END.len(), &block(t));
    }
    (out, missing)
}

#[test]
fn contract_md_tables_are_up_to_date() {
    let path = contract_md();
    let doc = std::fs::read_to_string(&path).unwrap();
    let (generated, missing) = regenerate(&doc);
    assert!(
        missing.is_empty(),
        "docs/CONTRACT.md has no `<!-- fields of NAME -->` ... `{END}` block for {missing:?}"
    );
    check_generated(&path, &generated);
}

/// A field the table has shows in its struct's block: the generator cannot skip one.
#[test]
fn every_field_is_in_its_block() {
    for (t, _, _) in LAYOUT {
        let b = block(t);
        for f in t.fields {
            assert!(
                b.contains(&format!("| {} | `{}` |", f.offset, f.name)),
                "{}.{}",
                t.name,
                f.name
            );
        }
    }
}
