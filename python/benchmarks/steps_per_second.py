"""Env steps per second from Python: NavEnv (one env), NavVectorEnv (64 envs, stepped in Rust)
and, in the same run, a pure-Python/numpy env that does the same work on the same map (unicycle
step, a 90-beam 270° laser cast against the map's segments and discs, collision and goal checks,
the ER reward).

    python python/benchmarks/steps_per_second.py [--seconds 3] [--repeats 5]

Prints the median of the repeats of each loop, and the ratios, as Markdown.
"""

import argparse
import statistics
import time

import numpy as np

import mapless


class NumpyNavEnv:
    """The numpy reference: the same robot, laser and reward as NavEnv on a static map."""

    def __init__(self, map_name="t_map_1", beams=90, fov_deg=270.0, range_max=10.0, dt=0.5):
        self.segments, self.circles = mapless._native.map_geometry(map_name)
        self.segments = self.segments.astype(np.float64)
        self.circles = self.circles.astype(np.float64)
        half = np.deg2rad(fov_deg) / 2
        self.angles = np.linspace(-half, half, beams)
        self.range_max, self.dt = range_max, dt
        # The same task as NavEnv's (ideal world: no start noise).
        native = mapless._native.NativeEnv(map_name)
        native.reset(0)
        self.start = native.pose
        self.goal = np.array(native.goal)

    def reset(self):
        self.x, self.y, self.theta = self.start
        self.prev_d = float(np.hypot(*(self.goal - (self.x, self.y))))
        self.steps = 0
        return self._observe(0.0, 0.0)

    def _scan(self):
        d = self.theta + self.angles
        dx, dy = np.cos(d)[:, None], np.sin(d)[:, None]
        ax, ay, bx, by = (self.segments[:, k][None, :] for k in range(4))
        ex, ey = bx - ax, by - ay
        denom = dx * ey - dy * ex
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((ax - self.x) * ey - (ay - self.y) * ex) / denom
            u = ((ax - self.x) * dy - (ay - self.y) * dx) / denom
        t = np.where((t >= 0) & (u >= 0) & (u <= 1), t, np.inf)
        ranges = t.min(axis=1)
        if len(self.circles):
            cx, cy, r = (self.circles[:, k][None, :] for k in range(3))
            ox, oy = self.x - cx, self.y - cy
            b = ox * dx + oy * dy
            c = ox * ox + oy * oy - r * r
            disc = b * b - c
            tc = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
            ranges = np.minimum(ranges, np.where(tc >= 0, tc, np.inf).min(axis=1))
        return np.minimum(ranges, self.range_max)

    def _observe(self, v, w):
        scan = self._scan()
        g = self.goal - (self.x, self.y)
        d = float(np.hypot(*g))
        bearing = float(np.arctan2(g[1], g[0]) - self.theta)
        bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
        return np.concatenate([scan, [d, bearing, v, w]]).astype(np.float32), scan, d

    def step(self, action):
        v, w = float(np.clip(action[0], 0, 0.8)), float(np.clip(action[1], -0.5, 0.5))
        if abs(w) > 1e-6:  # the exact unicycle arc
            self.x += v / w * (np.sin(self.theta + w * self.dt) - np.sin(self.theta))
            self.y -= v / w * (np.cos(self.theta + w * self.dt) - np.cos(self.theta))
        else:
            self.x += v * self.dt * np.cos(self.theta)
            self.y += v * self.dt * np.sin(self.theta)
        self.theta += w * self.dt
        self.steps += 1
        obs, scan, d = self._observe(v, w)
        arrived, collided = d < 0.5, scan.min() < 0.2
        reward = 100.0 if arrived else -50.0 if collided else 100.0 * (self.prev_d - d)
        self.prev_d = d
        terminated = arrived or collided
        truncated = self.steps >= 200 and not terminated
        return obs, reward, terminated, truncated, {}


def _rate(loop, seconds):
    t0 = time.perf_counter()
    steps = 0
    while time.perf_counter() - t0 < seconds:
        steps += loop()
    return steps / (time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="seconds per measurement")
    ap.add_argument("--repeats", type=int, default=5, help="measurements per loop (the median is reported)")
    ap.add_argument("--envs", type=int, default=64, help="envs of the vector env")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    actions = np.stack([rng.uniform(0, 0.8, 4096), rng.uniform(-0.5, 0.5, 4096)], axis=1).astype(np.float32)

    def episodic(env, reset):
        state = {"k": 0}
        reset()

        def loop(n=1000):
            for _ in range(n):
                a = actions[state["k"] % 4096]
                state["k"] += 1
                _, _, terminated, truncated, _ = env.step(a)
                if terminated or truncated:
                    reset()
            return n

        return loop

    single = mapless.NavEnv("t_map_1")
    numpy_env = NumpyNavEnv("t_map_1")
    venv = mapless.NavVectorEnv(args.envs, "t_map_1")
    venv.reset(seed=0)
    batch = np.ascontiguousarray(np.resize(actions, (args.envs, 2)))

    def vector_loop(n=200):
        for _ in range(n):
            venv.step(batch)
        return n * args.envs

    loops = {
        "mapless.NavEnv (1 env)": episodic(single, lambda: single.reset(seed=0)),
        f"mapless.NavVectorEnv ({args.envs} envs, Rust threads)": vector_loop,
        "pure Python/numpy env (1 env)": episodic(numpy_env, numpy_env.reset),
    }
    medians = {}
    for name, loop in loops.items():
        rates = [_rate(loop, args.seconds) for _ in range(args.repeats)]
        medians[name] = statistics.median(rates)
    base = medians["pure Python/numpy env (1 env)"]
    print(f"| loop | env steps/s (median of {args.repeats} × {args.seconds:g} s) | × numpy env |")
    print("|---|---|---|")
    for name, rate in medians.items():
        print(f"| {name} | {rate:,.0f} | {rate / base:.1f} |")


if __name__ == "__main__":
    main()
