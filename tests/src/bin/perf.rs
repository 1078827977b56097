//! Writes docs/results/performance.md: frictiond's timing beside cyclictest, a UDP echo and a
//! raw iceoryx2 ping-pong, lockstep speed, step time and scaling, measured in one run (see
//! `frictiond_tests::perf`). Run it through `scripts/perf.sh`, which builds the binaries first.
//! Progress goes to stderr; the report also goes to stdout.
//!
//! Usage: perf [--seconds S] [--robots 1,2,4,8] [--out DIR]

use frictiond_tests::perf::{run, Options};

fn usage(why: &str) -> ! {
    eprintln!("perf: {why}\nusage: perf [--seconds S] [--robots 1,2,4] [--out DIR]");
    std::process::exit(2);
}

fn main() {
    let mut out = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/results"));
    let mut o = Options {
        seconds: 10.0,
        robots: vec![1, 2, 4, 8],
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || {
            args.next()
                .unwrap_or_else(|| usage(&format!("{a} needs a value")))
        };
        match a.as_str() {
            "--seconds" => {
                o.seconds = match value().parse::<f64>() {
                    Ok(s) if s.is_finite() && s > 0.0 && s <= 3600.0 => s,
                    _ => usage("--seconds: a number of seconds in (0, 3600]"),
                }
            }
            "--robots" => {
                o.robots = value()
                    .split(',')
                    .map(|n| match n.trim().parse::<usize>() {
                        Ok(n) if (1..=16).contains(&n) => n,
                        _ => usage("--robots: a list of robot counts in 1..=16, e.g. 1,2,4"),
                    })
                    .collect()
            }
            "--out" => out = value().into(),
            _ => usage(&format!("unknown argument {a}")),
        }
    }
    match run(&o, &out) {
        Ok(text) => {
            print!("{text}");
            eprintln!("perf: wrote {}", out.join("performance.md").display());
        }
        Err(e) => {
            eprintln!("perf: cannot write {}: {e}", out.display());
            std::process::exit(1);
        }
    }
}
