//! `grainfrac-worker`: local runs and the pull loop (see the README).

fn main() {
    eprintln!("grainfrac-worker: not built yet");
    std::process::exit(1);
}
