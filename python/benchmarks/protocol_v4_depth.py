"""Protocol v4, part 3d: the pocket depth the pilot picks (docs/studies/protocol_v4.md). Standard library only.

    python3 python/benchmarks/protocol_v4_depth.py --ledger docs/results/protocol_v4/pilots.csv

Reads the pilot rows of ER and the oracle at w 1 on the twelve `pocket_v2_K` maps (depth index K // 3, room K mod 3),
pools each depth's three maps and prints, per depth, both arms' mean S with a percentile bootstrap CI (10 000
resamples of the runs, seed 0) and the headroom h = the oracle's mean S − ER's. The registered rule: the depth with
the largest h is chosen if h ≥ 0.25, ties to the shallower; otherwise none is.
"""

import argparse
import os
import random
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from protocol_v4_power import ledger_rows  # noqa: E402  (one ledger reader)

DEPTHS_M = (1.0, 1.3, 1.6, 1.9)
ARMS = ("ER", "oracle w 1")
THRESHOLD = 0.25


def depth_index(map_name):
    """The depth index of a `pocket_v2_K` map, or None for any other map."""
    stem, _, k = map_name.rpartition("_")
    if stem != "pocket_v2" or not k.isdigit() or int(k) >= 3 * len(DEPTHS_M):
        return None
    return int(k) // 3


def read_pilot(path):
    """{(arm, depth index): [S, ...]} from the ledger's pocket_v2 rows of the two arms."""
    values = {}
    for row in ledger_rows(path):
        d = depth_index(row.get("map", ""))
        if d is None or row.get("arm") not in ARMS:
            continue
        try:
            s = float(row["s"])
        except (KeyError, TypeError, ValueError):
            raise SystemExit(f"{path}: field s: `{row.get('s')}` is not a number (arm {row.get('arm')}, map {row.get('map')}, seed {row.get('seed')})")
        values.setdefault((row["arm"], d), []).append(s)
    return values


def mean(xs):
    return sum(xs) / len(xs)


def bootstrap_ci(xs, resamples=10_000, seed=0):
    rng = random.Random(seed)
    means = sorted(mean(rng.choices(xs, k=len(xs))) for _ in range(resamples))
    return means[int(0.025 * resamples)], means[int(0.975 * resamples) - 1]


def choose(headroom):
    """The registered rule on {depth index: h}: the largest h if ≥ 0.25, ties to the shallower; else None."""
    best = None
    for d in sorted(headroom):
        if headroom[d] >= THRESHOLD and (best is None or headroom[d] > headroom[best]):
            best = d
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ledger", required=True)
    args = ap.parse_args()
    values = read_pilot(args.ledger)
    print("| depth | maps | ER's mean S | the oracle w 1's | h (≥ 0.25 to choose) |")
    print("|---|---|---|---|---|")
    headroom = {}
    for d, depth in enumerate(DEPTHS_M):
        cells = []
        for arm in ARMS:
            xs = values.get((arm, d))
            if not xs:
                raise SystemExit(f"{args.ledger}: no `{arm}` rows on the {depth} m maps (pocket_v2_{3 * d}..{3 * d + 2})")
            lo, hi = bootstrap_ci(xs)
            cells.append(f"{100 * mean(xs):.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] (n {len(xs)})")
        headroom[d] = mean(values[(ARMS[1], d)]) - mean(values[(ARMS[0], d)])
        maps = ", ".join(f"`pocket_v2_{3 * d + j}`" for j in range(3))
        print(f"| {depth} m | {maps} | {cells[0]} | {cells[1]} | {100 * headroom[d]:+.1f} points |")
    chosen = choose(headroom)
    print()
    if chosen is None:
        print("No depth reaches h ≥ 0.25: part 3d ends here.")
    else:
        print(f"Chosen: {DEPTHS_M[chosen]} m (pocket_v2_{3 * chosen}, pocket_v2_{3 * chosen + 1}, pocket_v2_{3 * chosen + 2}).")


if __name__ == "__main__":
    main()
