//! Regenerates docs/results/RESULTS.md and its SVG plots: the paper's experiments E1-E3 run
//! with the real hal-sim and frictiond (see `frictiond_tests::experiment`). Run it through
//! `scripts/experiments.sh`, which builds the binaries first. Progress goes to stderr.
//!
//! Usage: experiments [--out DIR] [--only e1,e1rt,e2,panda,e4,benign,e3]
#![allow(clippy::unwrap_used)] // a report generator: a panic is the error report

fn main() {
    let mut out = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/results"));
    let mut only: Option<Vec<String>> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = args.next().expect("--out DIR").into(),
            "--only" => {
                only = Some(
                    args.next()
                        .expect("--only LIST")
                        .split(',')
                        .map(String::from)
                        .collect(),
                )
            }
            _ => {
                eprintln!("usage: experiments [--out DIR] [--only e1,e1rt,e2,panda,e4,benign,e3]");
                std::process::exit(2);
            }
        }
    }
    std::fs::create_dir_all(&out).unwrap();
    let out = out.canonicalize().unwrap();
    let report = frictiond_tests::report::generate(&out, only.as_deref());
    std::fs::write(out.join("RESULTS.md"), report).unwrap();
    eprintln!("experiments: wrote {}", out.join("RESULTS.md").display());
}
