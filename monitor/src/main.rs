fn main() {
    eprintln!("frictionmon: not implemented yet (issue 6)");
    std::process::exit(1);
}
