"""Protocol v4's power analysis (issue 37), from the pilots' ledger. Standard library only.

    python3 python/benchmarks/protocol_v4_power.py --ledger docs/results/protocol_v4/pilots.csv \
        --holm 7 --compare "oracle w 1 > ER" --compare "frozen MN w 1 > random MN w 1" ... \
        [--ledger docs/results/protocol_v3/runs.csv --alias "S: ER=ER" --only-maps t_map_1_v2 dynamic_map_v2]

Each pilot run's statistic is its ledger row's `s` (v3's S: the mean deterministic success over the
marks 25k, 50k, 100k and 200k). A map set is a map, or a map family (`trap_v1_*` or `pocket_v1_*` maps pooled).
For each comparison "A > B" on each map set, the script resamples n runs per arm with replacement
from the pilot values (a pilot bootstrap, as v3's power analysis), applies v3's test (one-sided
Mann-Whitney, normal approximation with tie and continuity corrections) at α = 0.05 and at the
strictest Holm step α/k, and prints the power at each n and the smallest n of the grid with 80 %
power at α/k. A pilot of 4 runs an arm is optimistic when its effect is large by chance and cannot
produce outcomes it did not have: the chosen n is a floor, stated with that caveat.
"""

import argparse
import csv
import os
import random
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from protocol_v3_power import power  # noqa: E402  (v3's resampled Mann-Whitney, not a copy)

N_GRID = (8, 12, 16, 20, 24, 32, 40, 48, 56, 64, 72, 80)


def map_set(name):
    """A family's maps pooled (trap_v1_0 -> trap_v1, pocket_v1_2 -> pocket_v1), any other map on its own.

    A family is named STEM_vK and its maps STEM_vK_I; t_map_2_v2 is a map, not a family."""
    family, _, index = name.rpartition("_")
    stem, _, version = family.rpartition("_")
    return family if stem and version[:1] == "v" and version[1:].isdigit() and index.isdigit() else name


def ledger_rows(path):
    """The rows of a ledger CSV; a missing or unreadable file stops with its name."""
    try:
        f = open(path, newline="")
    except OSError as e:
        raise SystemExit(f"{path}: {e.strerror}")
    with f:
        return list(csv.DictReader(f))


def read_ledger(path, values, aliases, only_maps=None):
    """Adds the ledger's S per (arm, map set) to `values`; arms renamed by `aliases`."""
    for row in ledger_rows(path):
        if only_maps is not None and row.get("map") not in only_maps:
            continue
        try:
            s = float(row["s"])
        except (KeyError, TypeError, ValueError):
            raise SystemExit(f"{path}: field s: `{row.get('s')}` is not a number (arm {row.get('arm')}, seed {row.get('seed')})")
        arm = aliases.get(row["arm"], row["arm"])
        values.setdefault((arm, map_set(row["map"])), []).append(s)
    return values


def parse_alias(text):
    old, sep, new = text.partition("=")
    if not sep or not old.strip() or not new.strip():
        raise SystemExit(f"--alias `{text}`: expected 'OLD=NEW'")
    return old.strip(), new.strip()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ledger", action="append", help="a ledger (repeatable; default: the v4 pilots' ledger)")
    ap.add_argument("--alias", action="append", default=[], metavar="'OLD=NEW'", help="rename an arm of the ledgers")
    ap.add_argument("--only-maps", nargs="+", help="keep only these maps' rows of every ledger after the first")
    ap.add_argument("--compare", action="append", required=True, metavar="'A > B'",
                    help="arm labels as the ledger writes them, e.g. 'oracle w 1 > ER'")
    ap.add_argument("--holm", type=int, required=True, help="the size of the comparison's Holm family (its strictest step is α/k)")
    ap.add_argument("--sims", type=int, default=4000)
    ap.add_argument("--seed", type=int, default=4)
    args = ap.parse_args()
    ledgers = args.ledger or ["docs/results/protocol_v4/pilots.csv"]
    aliases = dict(parse_alias(a) for a in args.alias)
    values = {}
    for k, path in enumerate(ledgers):
        read_ledger(path, values, aliases, None if k == 0 else set(args.only_maps or []) or None)
    sets = sorted({s for (_, s) in values})
    rng = random.Random(args.seed)
    alpha = 0.05 / args.holm
    print(f"ledgers {', '.join(ledgers)}; {args.sims} simulations per cell, seed {args.seed}; Holm family of {args.holm} (α/k = {alpha:.5f})\n")
    print("| comparison | map set | pilot runs A / B | pilot mean S, A / B | power at n = " + " / ".join(map(str, N_GRID))
          + f" (α/{args.holm}) | n for 80 % at α/{args.holm} |")
    print("|---|---|---|---|---|---|")
    for comparison in args.compare:
        try:
            a_label, b_label = (x.strip() for x in comparison.split(">"))
        except ValueError:
            raise SystemExit(f"--compare `{comparison}`: expected 'A > B'")
        for s in sets:
            a, b = values.get((a_label, s)), values.get((b_label, s))
            if not a or not b:
                continue
            powers = [power(a, b, n, alpha, args.sims, rng) for n in N_GRID]
            enough = next((n for n, p in zip(N_GRID, powers) if p >= 0.8), None)
            print(f"| {a_label} > {b_label} | {s} | {len(a)} / {len(b)} | {sum(a) / len(a):.1%} / {sum(b) / len(b):.1%} | "
                  + " / ".join(f"{p:.2f}" for p in powers) + f" | {enough if enough else f'> {N_GRID[-1]}'} |")


if __name__ == "__main__":
    main()
