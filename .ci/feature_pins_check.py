"""Fails when the Python package's build would resolve a shared dependency with other features
than the main workspace's test build (`cargo test --workspace --release`).

When they agree, `pip install ./python` reuses the test build's artifacts and compiles only the
extension crate and PyO3 (about a minute); when they differ in one low crate (syn, serde, rand),
it rebuilds nearly the whole graph (7 minutes on the CI machine), and CI runs past its 30 minutes.
crates/feature-pins holds the features that one side enables and the other does not.

    python3 .ci/feature_pins_check.py
"""

import subprocess
import sys
import tomllib

TARGET = "x86_64-unknown-linux-gnu"


def features(manifest, edges, workspace):
    cmd = ["cargo", "tree", "--manifest-path", manifest, "--target", TARGET, "-e", edges,
           "-f", "{p}|{f}", "--prefix", "none"]
    if workspace:
        cmd.append("--workspace")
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
    main_ws = features("Cargo.toml", "normal,build,dev", workspace=True)
    python = features("python/Cargo.toml", "normal,build", workspace=False)
    drift = [(p, sorted(main_ws[p] - python[p]), sorted(python[p] - main_ws[p]))
             for p in sorted(python) if p in main_ws and main_ws[p] != python[p]]
    for package, main_only, python_only in drift:
        print(f"python/Cargo.toml: {package}: features main's test build has and the Python build lacks: "
              f"{main_only}; the Python build has and main lacks: {python_only}. Add them to "
              "crates/feature-pins/Cargo.toml.", file=sys.stderr)
    if drift or versions:
        sys.exit(1)
    print(f"feature pins: the {sum(p in main_ws for p in python)} shared packages resolve alike")


if __name__ == "__main__":
    main()
