"""Summarises runs' iterations.csv in windows of episodes: the training success rate and the
PPO update statistics (entropy, log σ, approximate KL, clip fraction, gradient norm, value loss,
explained variance), to read how a run learns or collapses. Standard library only.

    python3 python/benchmarks/iteration_windows.py results/NAME/MAP/er/seed_* --window 250
"""

import argparse
import csv
import pathlib

COLUMNS = ["entropy", "log_std_v", "log_std_w", "approx_kl", "clip_fraction", "grad_norm", "value_loss", "explained_variance"]


def windows(path: pathlib.Path, size: int):
    with open(path / "iterations.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    for start in range(0, len(rows), size):
        chunk = rows[start : start + size]
        mean = lambda key: sum(float(r[key]) for r in chunk) / len(chunk)  # noqa: E731
        outcomes = [r["outcome"] for r in chunk]
        yield {
            "episodes": f"{start + 1}-{start + len(chunk)}",
            "arrived": outcomes.count("Arrived") / len(chunk),
            "collided": outcomes.count("Collided") / len(chunk),
            "timed_out": outcomes.count("TimedOut") / len(chunk),
            "steps": mean("steps"),
            **{k: mean(k) for k in COLUMNS if k in chunk[0]},
        }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=pathlib.Path)
    parser.add_argument("--window", type=int, default=250)
    args = parser.parse_args()
    for run in args.runs:
        print(f"\n{run}")
        rows = list(windows(run, args.window))
        keys = list(rows[0])
        print("| " + " | ".join(keys) + " |")
        print("|" + "---|" * len(keys))
        for r in rows:
            cells = [v if isinstance(v, str) else (f"{v:.0%}" if k in ("arrived", "collided", "timed_out") else f"{v:.3g}") for k, v in r.items()]
            print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
