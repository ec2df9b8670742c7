"""Issue 40's first-look pilots: per run, the statistic S (mean deterministic success at the marks
25k, 50k, 100k and 200k, as protocols v3 and v4 define it) and the 200k evaluation's success and
collision rates, from the runs' own marks.csv; and, where the run's final eval.ron has it (runs made
after `mover_collision_rate` existed), the share of its episodes that collided with the mover.
Standard library only.

    python3 python/benchmarks/mover_pilots.py results/pilot_mover_dyn_*

Prints a Markdown table (one row per run, then one per arm with the mean over its runs).
"""

import csv
import pathlib
import re
import sys

MARKS = (25000, 50000, 100000, 200000)


def runs(experiment: pathlib.Path):
    for marks in sorted(experiment.glob("*/*/seed_*/marks.csv")):
        rows = {int(r["mark"]): r for r in csv.DictReader(marks.open())}
        missing = [m for m in MARKS if m not in rows]
        if missing:
            raise SystemExit(f"{marks}: no row for the marks {missing}")
        s = sum(float(rows[m]["success_rate"]) for m in MARKS) / len(MARKS)
        end = rows[max(rows)]
        eval_ron = marks.parent / "eval.ron"
        found = re.search(r"mover_collision_rate:\s*([0-9.eE+-]+)", eval_ron.read_text()) if eval_ron.exists() else None
        mover = float(found.group(1)) if found else None
        yield marks.parent.name, s, float(end["success_rate"]), float(end["collision_rate"]), float(end["timeout_rate"]), mover


def main(paths):
    if not paths:
        raise SystemExit(__doc__)
    print("| arm | run | S | success at 200k | collisions at 200k | time-outs at 200k | with the mover (final eval) |")
    print("|---|---|---|---|---|---|---|")
    means = []
    for path in map(pathlib.Path, paths):
        arm = path.name.removeprefix("pilot_mover_")
        rows = list(runs(path))
        if not rows:
            raise SystemExit(f"{path}: no finished runs")
        for seed, s, success, collision, timeout, mover in rows:
            shown = "–" if mover is None else f"{mover:.2f}"
            print(f"| {arm} | {seed} | {s:.3f} | {success:.2f} | {collision:.2f} | {timeout:.2f} | {shown} |")
        n = len(rows)
        means.append((arm, n, *(sum(r[k] for r in rows) / n for k in (1, 2, 3, 4))))
    print()
    print("| arm | runs | mean S | mean success at 200k | mean collisions at 200k | mean time-outs at 200k |")
    print("|---|---|---|---|---|---|")
    for arm, n, s, success, collision, timeout in means:
        print(f"| {arm} | {n} | {s:.3f} | {success:.3f} | {collision:.3f} | {timeout:.3f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
