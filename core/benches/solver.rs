//! Placeholder: replaced by the solver benchmark.
fn main() {}
