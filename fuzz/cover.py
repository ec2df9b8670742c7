#!/usr/bin/env python3
"""Shrinks a fuzz corpus to at most N files by greedy edge cover (see fuzz/README.md).

usage: cover.py CONTROL_FILE OUT_DIR MAX_FILES [KEEP_PREFIX ...]

CONTROL_FILE comes from a libFuzzer merge over the corpus with edge features only:
    mkdir -p /tmp/empty && <target-binary> -merge=1 -use_counters=0 \
        -merge_control_file=/tmp/t.ctl /tmp/empty corpus/<target>
Files whose name starts with a KEEP_PREFIX (e.g. `seed-`) are always kept; the rest are picked
greedily by new edges per size (a 4 KiB file counts double), until MAX_FILES or full coverage.
"""
import os
import shutil
import sys


def main():
    ctl, out, cap = sys.argv[1], sys.argv[2], int(sys.argv[3])
    keep_prefixes = sys.argv[4:]
    lines = open(ctl).read().split("\n")
    n = int(lines[0])
    files = lines[2 : 2 + n]
    feats = {}
    for line in lines[2 + n :]:
        p = line.split()
        if len(p) >= 2 and p[0] == "FT":
            feats[int(p[1])] = set(map(int, p[2:]))
    universe = set().union(*feats.values())
    chosen, covered = [], set()
    for i, f in enumerate(files):
        if any(os.path.basename(f).startswith(k) for k in keep_prefixes):
            chosen.append(i)
            covered |= feats.get(i, set())
    size = {i: os.path.getsize(files[i]) for i in feats}
    remaining = {i: s for i, s in feats.items() if i not in chosen}
    while remaining and len(chosen) < cap:
        best = max(remaining, key=lambda i: (len(remaining[i] - covered) / (1 + size[i] / 4096), -size[i]))
        if not remaining[best] - covered:
            break
        chosen.append(best)
        covered |= remaining.pop(best)
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    for i in chosen:
        shutil.copy(files[i], os.path.join(out, os.path.basename(files[i])))
    total = sum(os.path.getsize(files[i]) for i in chosen)
    print(
        f"{len(files)} files, {len(universe)} edges -> {len(chosen)} files ({total / 1024:.0f} KiB) "
        f"cover {len(covered)} ({100 * len(covered) / max(1, len(universe)):.1f}%)"
    )


if __name__ == "__main__":
    main()
