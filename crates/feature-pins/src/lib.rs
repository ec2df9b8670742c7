//! No code. This crate only depends on shared dependencies with fixed features, so that
//! `cargo test --workspace --release` and `pip install ./python` (the Python package is its own
//! workspace) resolve every shared crate with the same features, and the second build reuses the
//! first one's artifacts. `python3 .ci/feature_pins_check.py` fails, naming the crate and the
//! features, when the two drift apart.
