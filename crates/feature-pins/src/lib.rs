//! No code. This crate only depends on shared dependencies with fixed features. The root package
//! depends on it, and through the root package so does the Python package (its own workspace).
//! So every build the README and CI run — `cargo test --workspace --release`, `cargo run
//! --release --example …`, `cargo build --workspace`, `pip install ./python` — resolves each
//! shared crate with the same features and reuses the artifacts of the one before.
//! `python3 .ci/feature_pins_check.py` fails, naming the build, the crate and the features, when
//! they drift apart.
