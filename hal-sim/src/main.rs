fn main() {
    eprintln!("hal-sim: not implemented yet (issue 4)");
    std::process::exit(1);
}
