//! Placeholder: replaced by the mesh benchmark.
fn main() {}
