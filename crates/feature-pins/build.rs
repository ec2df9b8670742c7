//! Empty: it makes Cargo resolve `[build-dependencies]`, whose features are the point of this crate.
fn main() {}
