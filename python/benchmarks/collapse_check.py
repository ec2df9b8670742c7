"""Issue 24's collapse criterion on finished runs: does a run's final evaluation fall more than 20
points below its best 25-episode training window? Standard library only.

    python3 python/benchmarks/collapse_check.py results/pilot_collapse_er_episode_mode/*/*/seed_*

For each run directory (iterations.csv, eval.ron, updates.csv when there is one) it prints the best
training window (success of the sampled policy over 25 consecutive episodes), the last window, the
final evaluation (the policy mean, eval.ron), the drop, and for a drop past 20 points what the
update log says at the best window and at the end: approximate KL, clip fraction and log σ. A run
flagged with a falling log σ and a KL per update past 0.05 is the per-episode regime's collapse of
docs/studies/learners.md; a flagged run with a steady KL and log σ is a gap between the sampled and the mean
policy, which the stochastic evaluation (eval_stochastic.ron) shows.
"""

import csv
import re
import sys
from pathlib import Path

WINDOW = 25
LIMIT = 0.20


def success(path):
    return float(re.search(r"success_rate: ([0-9.eE+-]+)", path.read_text()).group(1))


def check(run):
    if not (run / "eval.ron").exists():
        return None  # not finished
    with open(run / "iterations.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    arrived = [r["outcome"] == "Arrived" for r in rows]
    if len(arrived) < WINDOW:
        return None
    sums = [sum(arrived[i:i + WINDOW]) / WINDOW for i in range(len(arrived) - WINDOW + 1)]
    best_at = max(range(len(sums)), key=lambda i: sums[i])
    final = success(run / "eval.ron")
    stochastic = success(run / "eval_stochastic.ron") if (run / "eval_stochastic.ron").exists() else float("nan")
    drop = sums[best_at] - final
    row = {"run": str(run), "best": sums[best_at], "best_episode": best_at + WINDOW, "last": sums[-1], "final": final,
           "stochastic": stochastic, "drop": drop, "flag": drop > LIMIT}

    def at(i):
        r = rows[i]
        return float(r["approx_kl"]), float(r["clip_fraction"]), float(r["log_std_v"]), float(r["log_std_w"])

    row["kl_best"], row["clip_best"], row["lsv_best"], row["lsw_best"] = at(best_at + WINDOW - 1)
    row["kl_end"], row["clip_end"], row["lsv_end"], row["lsw_end"] = at(len(rows) - 1)
    return row


def main():
    runs = [Path(a) for a in sys.argv[1:]]
    print("| run | best window (episode) | last window | final eval (mean) | eval (sampled) | drop | KL best → end | log σ (v, w) best → end |")
    print("|---|---|---|---|---|---|---|---|")
    flagged = checked = 0
    for run in runs:
        r = check(run)
        if r is None:
            continue
        checked += 1
        flagged += r["flag"]
        mark = " **> 20**" if r["flag"] else ""
        print(f"| {r['run']} | {r['best']:.0%} ({r['best_episode']}) | {r['last']:.0%} | {r['final']:.0%} | {r['stochastic']:.0%} | "
              f"{r['drop'] * 100:.0f}{mark} | {r['kl_best']:.3f} → {r['kl_end']:.3f} | "
              f"{r['lsv_best']:.2f}, {r['lsw_best']:.2f} → {r['lsv_end']:.2f}, {r['lsw_end']:.2f} |")
    print(f"\n{flagged} of {checked} finished runs end more than 20 points below their best training window")


if __name__ == "__main__":
    main()
