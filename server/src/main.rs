//! `grainfrac-server`: the sweep API and dashboard (see the README).

fn main() {
    eprintln!("grainfrac-server: not built yet");
    std::process::exit(1);
}
