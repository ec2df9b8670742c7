"""The tables of docs/studies/learners.md's learner pilots (issues 24 and 25), from the runs' own files
(iterations.csv, eval.ron, summary.ron). Standard library only.

    python3 python/benchmarks/pilot_tables.py hover pilot_hover_frozen_mn [er er_mnr]
    python3 python/benchmarks/pilot_tables.py collapse
    python3 python/benchmarks/pilot_tables.py marks pilot_steps_sb3_settings [er er_mnr] [map=t_map_1_v2]
"""

import csv
import re
import sys

SEEDS = [100, 101, 102, 103]
ARMS = {"er": "ER", "er_mnr": "ER + frozen MN", "er_oracle": "ER + oracle (privileged)"}


def rows_of(run):
    with open(f"{run}/iterations.csv", newline="") as f:
        return list(csv.DictReader(f))


def eval_success(run):
    return float(re.search(r"success_rate: ([0-9.]+)", open(f"{run}/eval.ron").read()).group(1))


def hover(name, methods):
    """The last 600 episodes of each run: outcomes, φ, reward sums and the learner's statistics."""
    print("| arm | seed | eval (mean action) | env steps | last 600 episodes: arrived / collided / timed out "
          "| φ first / mean / last | Σ 100·Δd | Σ shaping | log σ (v, w) | KL | EV |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for m in methods:
        for s in SEEDS:
            run = f"results/{name}/t_map_1_v2/{m}/seed_{s}"
            last = rows_of(run)[-600:]
            mean = lambda k: sum(float(r[k]) for r in last) / len(last)  # noqa: E731
            outcomes = [sum(r["outcome"] == k for r in last) / len(last) for k in ("Arrived", "Collided", "TimedOut")]
            steps = int(re.search(r"env_steps: ([0-9]+)", open(f"{run}/summary.ron").read()).group(1))
            phi = "–" if m == "er" else f"{mean('phi_first'):.2f} / {mean('phi_mean'):.2f} / {mean('phi_last'):.2f}"
            print(f"| {ARMS[m]} | {s} | {eval_success(run):.0%} | {steps // 1000}k | "
                  f"{outcomes[0]:.0%} / {outcomes[1]:.0%} / {outcomes[2]:.0%} | {phi} | {mean('euclidean'):.0f} | "
                  f"{mean('potential'):.0f} | {mean('log_std_v'):.2f}, {mean('log_std_w'):.2f} | "
                  f"{mean('approx_kl'):.3f} | {mean('explained_variance'):.2f} |")


def collapse():
    """Best training window, late training success, evaluation, late KL and the final log σ."""
    print("| variant | seed | best 25-episode training window | training success, last 500 episodes "
          "| evaluation (mean action) | KL per update, last 500 | log σ (v, w) at the end | env steps |")
    print("|---|---|---|---|---|---|---|---|")
    variants = [("", "defaults"), ("_no_adv_norm", "no advantage normalisation"),
                ("_target_kl_sb3", "target_kl 0.02, per minibatch (SB3)"), ("_ent_coef", "ent_coef 0.01")]
    for suffix, label in variants:
        for s in SEEDS:
            run = f"results/pilot_collapse_er_episode_mode{suffix}/t_map_1_v2/er/seed_{s}"
            rows = rows_of(run)
            rates = [float(r["success_rate"]) for r in rows if r["success_rate"]]
            late = [float(r["success_rate"]) for r in rows[-500:] if r["success_rate"]]
            kl = sum(float(r["approx_kl"]) for r in rows[-500:]) / 500
            steps = sum(int(r["steps"]) for r in rows)
            print(f"| {label} | {s} | {max(rates):.0%} | {sum(late) / len(late):.0%} | {eval_success(run):.0%} | {kl:.3f} | "
                  f"{float(rows[-1]['log_std_v']):.2f}, {float(rows[-1]['log_std_w']):.2f} | {steps // 1000}k |")


def marks(name, methods, map_name="t_map_1_v2"):
    """Step-based pilots: deterministic success at each env-step mark (marks.csv), per seed, with
    the mean, the runs at 0 % at the last mark, the end state and the median wall time."""
    seeds = list(range(100, 108))
    for m in methods:
        runs = [f"results/{name}/{map_name}/{m}/seed_{s}" for s in seeds]
        table = []
        for run in runs:
            with open(f"{run}/marks.csv", newline="") as f:
                table.append({int(r["mark"]): r for r in csv.DictReader(f)})
        walls = sorted(float(re.search(r"wall_seconds: ([0-9.]+)", open(f"{r}/summary.ron").read()).group(1)) for r in runs)
        print(f"**{ARMS[m]}, {map_name}** (seeds {seeds[0]}–{seeds[-1]}; median wall {walls[len(walls) // 2]:.1f} s per run)\n")
        print("| env steps | " + " | ".join(str(s) for s in seeds) + " | mean | at 0 % |")
        print("|---" * (len(seeds) + 3) + "|")
        for mark in sorted(table[0]):
            vals = [float(t[mark]["success_rate"]) for t in table]
            print(f"| {mark // 1000}k | " + " | ".join(f"{v:.0%}" for v in vals)
                  + f" | {sum(vals) / len(vals):.1%} | {sum(v == 0 for v in vals)} / {len(vals)} |")
        last = max(table[0])
        ends = [("collides" if float(t[last]["collision_rate"]) > 0.5 else "times out") for t in table
                if float(t[last]["success_rate"]) == 0]
        print(f"\nruns at 0 % at {last // 1000}k: " + (", ".join(ends) or "none") + "\n")


if __name__ == "__main__":
    if sys.argv[1] == "marks":
        maps = [a[4:] for a in sys.argv[3:] if a.startswith("map=")] or ["t_map_1_v2"]
        methods = [a for a in sys.argv[3:] if not a.startswith("map=")] or ["er", "er_mnr"]
        for map_name in maps:
            marks(sys.argv[2], methods, map_name)
    elif sys.argv[1] == "hover":
        hover(sys.argv[2], sys.argv[3:] or ["er", "er_mnr"])
    else:
        collapse()
