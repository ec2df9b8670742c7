"""Fails when a build that the README or CI runs would resolve a shared dependency with other
features than the README's test build (`cargo test --workspace --release`):

- `pip install ./python` (its own workspace). When the features agree, pip reuses the test build's
  artifacts and compiles only the extension crate, PyO3 and the path crates (2 minutes); when they
  differ in one low crate (syn, serde, rand), it rebuilds nearly the whole graph (7 minutes on the
  CI machine), and CI runs past its 30 minutes;
- `cargo run --release --example static_maps` and `--bin mapless` (the root package alone), and
  `cargo build --workspace`: a newcomer who ran one of them should not compile the world again
  for the next.

crates/feature-pins, a dependency of the root package (and through it of the Python package), holds the
features that one build enables and another does not.

    python3 .ci/feature_pins_check.py
"""

import subprocess
import sys
import tomllib

TARGET = "x86_64-unknown-linux-gnu"


def features(manifest, edges, selection):
    cmd = ["cargo", "tree", "--manifest-path", manifest, "--target", TARGET, "-e", edges,
           "-f", "{p}|{f}", "--prefix", "none", *selection]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    resolved = {}
    for line in out.splitlines():
        if "|" not in line:
            continue
        # cargo tree marks repeated and proc-macro nodes after the format's fields.
        line = line.replace(" (*)", "").replace(" (proc-macro)", "")
        package, feats = line.split("|", 1)
        package = package.split(" (")[0].strip()
        resolved.setdefault(package, set()).update(f for f in feats.split(",") if f)
    return resolved


def lock_versions(path):
    versions = {}
    with open(path, "rb") as f:
        for package in tomllib.load(f)["package"]:
            versions.setdefault(package["name"], set()).add(package["version"])
    return versions


def main():
    main_lock, python_lock = lock_versions("Cargo.lock"), lock_versions("python/Cargo.lock")
    versions = [(p, sorted(python_lock[p] - main_lock[p])) for p in sorted(python_lock)
                if p in main_lock and not python_lock[p] <= main_lock[p]]
    for package, extra in versions:
        print(f"python/Cargo.lock: {package}: versions {extra} are not in Cargo.lock; align the two lock files "
              "(cargo update --manifest-path python/Cargo.toml -p NAME --precise VERSION).", file=sys.stderr)
    test_build = features("Cargo.toml", "normal,build,dev", ["--workspace"])
    others = {
        "pip install ./python": features("python/Cargo.toml", "normal,build", []),
        "cargo run --example (root package)": features("Cargo.toml", "normal,build,dev", ["-p", "mapless"]),
        "cargo build --bin mapless": features("Cargo.toml", "normal,build", ["-p", "mapless"]),
        "cargo build --workspace": features("Cargo.toml", "normal,build", ["--workspace"]),
    }
    drift = 0
    for build, resolved in others.items():
        for p in sorted(resolved):
            if p in test_build and test_build[p] != resolved[p]:
                drift += 1
                print(f"{build}: {p}: features the test build has and this build lacks: "
                      f"{sorted(test_build[p] - resolved[p])}; this build has and the test build lacks: "
                      f"{sorted(resolved[p] - test_build[p])}. Add them to crates/feature-pins/Cargo.toml.",
                      file=sys.stderr)
    if drift or versions:
        sys.exit(1)
    print(f"feature pins: {len(others)} builds resolve their shared packages as the test build does")


if __name__ == "__main__":
    main()
