"""An experiment's runs on Ray: `python -m mapless.cluster run CONFIG [--address ADDR]`.

The runs are those of `mapless runs --config CONFIG` (run k is `mapless train --shard k/N`).
Finished runs (a directory with `summary.ron`) are skipped; every other run is one Ray task that
calls the native trainer, `mapless train --config CONFIG --shard k/N --jobs 1 --resume`, with one
thread, in the repository root. So a run made here is byte for byte the run `mapless train` makes,
and a killed driver or worker loses only the runs in flight, which the next invocation resumes from
their checkpoints.

With a shared file system (one machine, or a Slurm allocation on a shared disk) each task writes
its run directory in place; `mapless train` writes `summary.ron` last, which marks it finished.
With `--no-shared-fs` a task trains in a scratch directory on its own node and sends the run
directory back as a tar, which the driver unpacks beside its final place and renames into it.

Needs Ray: `pip install './python[cluster]'`. Run it from the repository root, as `mapless train`.
"""

import argparse
import io
import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import tarfile
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

RUNS_HEADER = ["index", "map", "method", "seed", "dir", "finished"]
INCOMING_PREFIX = ".incoming-"


class ClusterError(Exception):
    """A one-line error for the user; main() prints it and exits 1."""


class RunFailed(Exception):
    """`mapless train` exited non-zero for one run (Ray retries the task on it)."""


@dataclass(frozen=True)
class Run:
    index: int
    map: str
    method: str
    seed: int
    dir: str
    finished: bool

    @property
    def name(self):
        return f"{self.map}/{self.method}/seed_{self.seed}"


def find_binary(explicit, root):
    """The `mapless` binary: --mapless-bin, else $MAPLESS_BIN, else ROOT/target/release/mapless, else PATH."""
    for source, path in (("--mapless-bin", explicit), ("MAPLESS_BIN", os.environ.get("MAPLESS_BIN"))):
        if path:
            if not (os.path.isfile(path) and os.access(path, os.X_OK)):
                raise ClusterError(f"{source}: {path} is not an executable file")
            return os.path.abspath(path)
    built = root / "target" / "release" / "mapless"
    if built.is_file() and os.access(built, os.X_OK):
        return str(built)
    on_path = shutil.which("mapless")
    if on_path:
        return os.path.abspath(on_path)
    raise ClusterError("no mapless binary: build it (cargo build --release --bin mapless), "
                       "or name it with --mapless-bin PATH or MAPLESS_BIN")


def list_runs(binary, config, root):
    """The experiment's runs, from `mapless runs --config CONFIG`."""
    proc = subprocess.run([binary, "runs", "--config", config], cwd=root, capture_output=True, text=True)
    if proc.returncode != 0:
        raise ClusterError(last_line(proc.stderr) or f"mapless runs exited {proc.returncode}")
    lines = proc.stdout.splitlines()
    if not lines or lines[0].split("\t") != RUNS_HEADER:
        raise ClusterError(f"{binary}: `mapless runs` printed no header {RUNS_HEADER}: is the binary older than commit 738e696?")
    runs = []
    for line in lines[1:]:
        index, map_name, method, seed, run_dir, finished = line.split("\t")
        runs.append(Run(int(index), map_name, method, int(seed), run_dir, finished == "1"))
    return runs


def last_line(text):
    lines = [l for l in text.strip().splitlines() if l.strip()]
    return lines[-1] if lines else ""


def import_ray():
    try:
        import ray
    except ImportError:
        raise ClusterError("ray is not installed: pip install './python[cluster]'") from None
    return ray


def check_reachable(address):
    """Fails fast, in one line, if a host:port address does not answer (Ray's own errors can mislead here)."""
    if address in (None, "auto", "local"):
        return
    hostport = address.split("://", 1)[-1]
    host, _, port = hostport.rpartition(":")
    if not host or not port.isdigit():
        raise ClusterError(f"--address {address}: expected auto, HOST:PORT or ray://HOST:PORT")
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError as e:
        raise ClusterError(f"--address {address}: cannot reach Ray there ({e.strerror or e})") from None


def start_ray(ray, address, num_cpus):
    """Joins the cluster at `address`, or starts a local Ray on `num_cpus` cores (all of them by default)."""
    check_reachable(address)
    if address is not None and num_cpus is not None:
        raise ClusterError("--num-cpus is for a local Ray: a cluster at --address has its own CPUs")
    kwargs = dict(logging_level=logging.WARNING, log_to_driver=False)
    if address is None:
        # "local": a new Ray of our own, never one found running (or a stale record of one) on this machine
        kwargs.update(address="local", num_cpus=num_cpus or os.cpu_count(), include_dashboard=False)
    else:
        kwargs.update(address=address)
    try:
        ray.init(**kwargs)
    except (ConnectionError, ValueError, RuntimeError) as e:
        raise ClusterError(f"--address {address or 'local'}: {last_line(str(e))}") from None
    return int(ray.cluster_resources().get("CPU", 1))


def die_with_parent():
    """In the trainer's child process: die if the Ray worker that started it dies (Linux), so no
    orphaned trainer goes on writing a run that a retry or the next invocation trains again."""
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def shadow_root(root, run_dir, scratch):
    """A scratch copy of root's layout: every entry is a symlink to root's, except the path down to
    run_dir, which is made of real directories, so the run (and nothing else) is written there."""
    src, dst = Path(root), Path(scratch)
    for part in Path(run_dir).parts:
        if src.is_dir():
            for entry in src.iterdir():
                if entry.name != part:
                    (dst / entry.name).symlink_to(entry)
        src, dst = src / part, dst / part
        dst.mkdir()
    return Path(scratch)


def run_trainer(cmd, cwd, env):
    """Runs the trainer to its end, unless the Ray node under this worker dies: then this worker is
    an orphan that nobody waits for (a killed local driver takes its raylet with it), and the
    trainer is stopped so that the next invocation is the only one writing the run."""
    raylet = os.getppid()
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, preexec_fn=die_with_parent)
    while True:
        try:
            _, stderr = proc.communicate(timeout=0.5)
            return proc.returncode, stderr
        except subprocess.TimeoutExpired:
            if os.getppid() != raylet:
                proc.kill()
                proc.wait()
                return -signal.SIGKILL, "the Ray node under this worker died"


def train_run(binary, root, config, index, total, run_dir, shared_fs):
    """One Ray task: `mapless train` of run `index`; the run directory as a tar without a shared file system."""
    cmd = [binary, "train", "--config", config, "--shard", f"{index}/{total}", "--jobs", "1", "--resume"]
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    scratch = None if shared_fs else tempfile.mkdtemp(prefix="mapless-run-")
    try:
        cwd = root if shared_fs else shadow_root(root, run_dir, scratch)
        returncode, stderr = run_trainer(cmd, cwd, env)
        if returncode != 0:
            raise RunFailed(f"exit {returncode}: {last_line(stderr)}")
        if shared_fs:
            return None
        buffer = io.BytesIO()
        with tarfile.open(fileobj=buffer, mode="w") as tar:
            tar.add(Path(cwd) / run_dir, arcname=".")
        return buffer.getvalue()
    finally:
        if scratch:
            shutil.rmtree(scratch, ignore_errors=True)


def install_run(root, run_dir, tar_bytes):
    """Unpacks a run sent back as a tar beside its place, then renames it into place: a killed driver
    leaves either no run or the whole run, never a partial one that looks finished."""
    target = Path(root) / run_dir
    target.parent.mkdir(parents=True, exist_ok=True)
    incoming = Path(tempfile.mkdtemp(prefix=f"{INCOMING_PREFIX}{target.name}.", dir=target.parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(incoming, 0o777 & ~umask)  # a run directory as `mapless train` makes it, not mkdtemp's 0700
    with tarfile.open(fileobj=io.BytesIO(tar_bytes)) as tar:
        if hasattr(tarfile, "data_filter"):
            tar.extractall(incoming, filter="data")
        else:
            tar.extractall(incoming)
    if target.exists():  # an unfinished attempt (e.g. of a shared-file-system invocation): replaced
        stale = Path(tempfile.mkdtemp(prefix=f"{INCOMING_PREFIX}{target.name}.", dir=target.parent))
        os.rename(target, stale / "old")
        os.rename(incoming, target)
        shutil.rmtree(stale)
    else:
        os.rename(incoming, target)


def remove_stale_incoming(root, runs):
    """What a killed driver left half unpacked (never a run: runs are renamed into place whole)."""
    for parent in {(Path(root) / r.dir).parent for r in runs}:
        if parent.is_dir():
            for entry in parent.iterdir():
                if entry.name.startswith(INCOMING_PREFIX):
                    shutil.rmtree(entry, ignore_errors=True)


def duration(seconds):
    seconds = int(round(seconds))
    return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m" if seconds >= 3600 else f"{seconds // 60}m{seconds % 60:02d}s"


def progress(done, total, in_flight, cpus, failed, started, done_here):
    """`[12/48 done, 2 running, 0 failed, ETA 3m10s]`: running is what the cluster's CPUs hold of the
    tasks in flight (the rest wait in Ray's queue); the ETA is the runs left at this invocation's
    rate so far."""
    left = total - done - failed
    if left == 0:
        eta = "0m00s"
    elif done_here == 0:
        eta = "?"
    else:
        eta = duration(left * (time.monotonic() - started) / done_here)
    return f"[{done}/{total} done, {min(in_flight, cpus)} running, {failed} failed, ETA {eta}]"


def describe_failure(ray, error):
    cause = getattr(error, "cause", None)
    if isinstance(cause, RunFailed) or isinstance(error, RunFailed):
        return str(cause or error)
    if isinstance(error, ray.exceptions.RayError):
        return last_line(str(error)) or type(error).__name__
    return f"{type(error).__name__}: {error}"


def run(args):
    root = Path.cwd()
    ray = import_ray()
    binary = find_binary(args.mapless_bin, root)
    config = str(Path(args.config).resolve())
    runs = list_runs(binary, config, root)
    pending = [r for r in runs if not r.finished]
    if not args.shared_fs:
        absolute = [r.name for r in pending if Path(r.dir).is_absolute()]
        if absolute:
            raise ClusterError(f"{args.config}: --no-shared-fs needs a relative output directory (run {absolute[0]} is at an absolute path)")
    remove_stale_incoming(root, pending)
    print(f"{args.config}: {len(runs)} runs, {len(runs) - len(pending)} finished, {len(pending)} to run", flush=True)

    failures = []
    if pending:
        cpus = start_ray(ray, args.address, args.num_cpus)
        print(f"Ray: {cpus} CPUs ({args.address or 'local'}); binary {binary}", flush=True)
        # Ray retries a task whose worker died and, with retry_exceptions, one whose trainer exited
        # non-zero; --resume makes a retry continue from the run's last checkpoint.
        task = ray.remote(num_cpus=1, max_retries=args.retries, retry_exceptions=[RunFailed])(train_run)
        refs = {task.remote(binary, str(root), config, r.index, len(runs), r.dir, args.shared_fs): r for r in pending}
        done, started, done_here = len(runs) - len(pending), time.monotonic(), 0
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=1)
            r = refs.pop(ready[0])
            cpus = int(ray.cluster_resources().get("CPU", cpus))  # nodes may join (or leave) as it runs
            try:
                tar_bytes = ray.get(ready[0])
                if tar_bytes is not None:
                    install_run(root, r.dir, tar_bytes)
                done, done_here = done + 1, done_here + 1
                what = f"{r.name} done"
            except Exception as e:  # a task that failed after its retries: reported by name
                failures.append((r, describe_failure(ray, e)))
                what = f"{r.name} FAILED"
            print(f"{progress(done, len(runs), len(refs), cpus, len(failures), started, done_here)} {what}", flush=True)
        ray.shutdown()

    if failures:
        print(f"{len(failures)} of {len(runs)} runs failed after {args.retries} retries:", file=sys.stderr)
        for r, why in failures:
            print(f"  {r.name} (run {r.index}, {r.dir}): {why}", file=sys.stderr)
        return 1
    if args.report:
        print(f"$ mapless report --config {args.config}", flush=True)
        return subprocess.run([binary, "report", "--config", config], cwd=root).returncode
    return 0


def parse_args(argv):
    parser = argparse.ArgumentParser(prog="python -m mapless.cluster", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="train an experiment's unfinished runs on Ray, then report")
    p.add_argument("config", help="experiment config (RON), as for mapless train")
    p.add_argument("--address", default=None, help="a running Ray cluster: auto, HOST:PORT or ray://HOST:PORT (default: start a local Ray)")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray (default: all of this machine's)")
    p.add_argument("--mapless-bin", default=None, help="the mapless binary (default: $MAPLESS_BIN, target/release/mapless, or mapless on PATH)")
    p.add_argument("--retries", type=int, default=2, help="retries of a run whose worker died or whose trainer failed (default 2)")
    p.add_argument("--no-shared-fs", dest="shared_fs", action="store_false",
                   help="workers do not share the driver's disk: each trains in scratch space and sends its run back")
    p.add_argument("--no-report", dest="report", action="store_false", help="skip `mapless report` at the end")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        return run(args)
    except ClusterError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
