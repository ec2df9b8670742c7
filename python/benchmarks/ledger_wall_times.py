"""Median wall time per arm and map, split by the binary that made each ledger row. Standard library only.

    python3 python/benchmarks/ledger_wall_times.py docs/results/protocol_v4/runs.csv > docs/results/protocol_v4/main/wall_times.md

A protocol's ledger gains rows shard by shard, and each ledger commit names its binary in its
subject ("... (binary of COMMIT)"). Binaries that compute the same bits may differ in speed, so a
row's `wall_seconds` is only comparable with rows of the same binary: this script reads which
commit added each row (`git blame`), takes the binary from that commit's subject, and prints the
median per (map, arm, binary), with the core-hours of the whole ledger (one run uses one core).
"""

import csv
import re
import statistics
import subprocess
import sys

BINARY = re.compile(r"\(binary of ([0-9a-f]{7,40})\)")


def row_binaries(path):
    """The binary named by the commit that added each line of `path`, in line order (header first)."""
    try:
        out = subprocess.run(["git", "blame", "--line-porcelain", "--", path], check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        raise SystemExit(f"{path}: git blame failed: {getattr(e, 'stderr', '') or e}")
    binaries, summary = [], None
    for line in out.splitlines():
        if line.startswith("summary "):
            summary = line[len("summary "):]
        elif line.startswith("\t"):
            m = BINARY.search(summary or "")
            binaries.append(m.group(1) if m else "unnamed")
    return binaries


def main(argv):
    if len(argv) != 1:
        raise SystemExit("usage: ledger_wall_times.py LEDGER.csv")
    path = argv[0]
    binaries = row_binaries(path)
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        raise SystemExit(f"{path}: {e.strerror}")
    if len(rows) + 1 != len(binaries):
        raise SystemExit(f"{path}: {len(rows)} rows but git blame gives {len(binaries) - 1} (uncommitted changes?)")
    groups, total = {}, 0.0
    for row, binary in zip(rows, binaries[1:]):
        try:
            wall = float(row["wall_seconds"])
        except (KeyError, ValueError):
            raise SystemExit(f"{path}: field wall_seconds: `{row.get('wall_seconds')}` is not a number (arm {row.get('arm')}, seed {row.get('seed')})")
        total += wall
        groups.setdefault((row["map"], row["arm"], binary), []).append(wall)
    print(f"Median wall time per run, by the binary that made the row ({len(rows)} rows of `{path}`; "
          f"{total / 3600:.1f} core-hours in all). Made by `python3 python/benchmarks/ledger_wall_times.py {path}`.\n")
    print("| map | arm | binary | runs | median wall time |")
    print("|---|---|---|---|---|")
    for (map_name, arm, binary), walls in sorted(groups.items()):
        print(f"| {map_name} | {arm} | `{binary}` | {len(walls)} | {statistics.median(walls):.1f} s |")


if __name__ == "__main__":
    main(sys.argv[1:])
