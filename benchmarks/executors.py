"""Scale, measured and projected: Monte Carlo throughput on 1 and 2 workers here (the embedded process pool and
a Dask LocalCluster), the per-chunk scheduling overhead, and from those the projected efficiency of a campaign
on 10, 100 and 1,000 workers, with the chunk size that keeps the overhead under 5 %.

Two workloads, each its task with the filtered-noise reticle and its OCM pilot (designed once, here):

* F-14 OCM (tasks/f14_tracking.toml): a linear vehicle, every replica of a chunk advanced by the same matrix
  products, so a chunk's cost per tick is a fixed part plus a small part per replica. Campaign: a 3 x 3 grid
  (observation noise x delay) of 200 replicas each, of the run-in `montecarlo.plan` gives (lengthened until
  the loop's slowest mode has settled) plus the 81.92 s window.
* JSBSim A-4 OCM (tasks/a4_windup_turn.toml): one JSBSim FDM per replica, stepped one after the other.
  Campaign: 12 points of 100 replicas each, of the task's duration (run-in + window).
  (Both campaigns take every point's duration to be the baseline's.)

What is measured, in this order:

1. Worker cost, in this process (one BLAS thread, as on a Dask worker; best of `--repeats`): the real chunk
   job (`runner._chunk`, its (task, pilot) unpickled first) for 1 and for R replicas (R = a campaign point's
   replicas, at most 200 F-14 / 100 JSBSim), each for one tick and for a few simulated seconds. That fits
       chunk wall = o + p (n - 1) + (T / dt) (a + b n)      (n replicas of T s, tick dt)
   o the fixed cost of a chunk (unpickling, the Loop and vehicle built from the task's files, JSBSim's FDM
   loaded and trimmed, reset, scores), p its cost per further replica (JSBSim: an FDM each), a the cost per
   tick of the chunk (the loop's Python side, whatever the replicas), b per tick per replica. Both workloads
   have a >> b at a few replicas (the F-14 advances every replica in one matrix product; JSBSim's A-4 steps
   in ~20 us), so a chunk of few replicas runs far below the rate of a whole point.
2. (a) Scheduling cost per job: `--noop-jobs` jobs that do nothing but carry the F-14 (task, pilot) payload,
   through each executor: wall / jobs. On a LocalCluster this is the scheduler's (and client's) cost per task,
   s; on the embedded pool, pickling the payload to a process and back.
   (b) Fixed cost of a real chunk through the executor: `--tiny-jobs` chunks of 1 replica x 1 tick (no
   simulated work to subtract), wall / chunks, minus (a) on the same 1-worker executor: o as a worker pays
   it. Tiny chunks are the robust way to get o: fitting wall = chunks o + work / r over two chunkings of the
   same work would fold the per-tick cost a, which every extra chunk repeats, into o.
3. Throughput: a batch of real chunk jobs (`runner.chunk_jobs`: `--chunks` chunks of the workload's
   `--*-replicas` replicas of `--*-duration` s) on the embedded pool and on a LocalCluster, each with 1 and 2
   workers (`--workers`), and with `--scheduler` on an existing Dask cluster too: replica-seconds per wall
   second and the speed-up over the first worker count (a remote cluster: over the 1-worker LocalCluster). A LocalCluster's start-up and its workers' first job
   (imports, the first JSBSim load, a first batch of no-op jobs) are timed apart and not counted in its throughput. The BLAS threads each
   worker runs with are printed beside it.

The projection, for W workers and a campaign of P points of N replicas of T s, split `--chunks k` per point
(J = P k chunks of n ~ N / k replicas, as `runner.chunk_sizes` splits them):

    chunk wall       t = o_w + p (n - 1) + (T / dt) (a + b n)    (o_w: max of o in process and through 2(b))
    reference rate   r = N T / (p N + (T / dt) (a + b N))        (a worker's replica-s/s on one unsplit point,
                                                                  no fixed cost: nothing a split can improve)
    projected time   max(ceil(J / W) t + min(J, W) s,  J s + t)   (the chunks run in waves of W; the scheduler
                                                                  hands out tasks one at a time, s each)
    ideal time       P N T / (W r)
    efficiency       E = ideal time / projected time

Chunk sizes, per W: the 5 % rule takes the most chunks per point (smallest chunks) whose chunks cost at most
5 % beyond their replica-seconds at r ("split" = 1 - n T / (r t): the fixed cost o_w and the per-tick cost a
repeated in every chunk) and keep the scheduler at most 5 % busy (min(J, W) s / t); "J >= W" says whether the
campaign then has enough chunks to keep W workers busy. "o_w only" is the same rule with o_w / t (that is
o_w / (o_w + c / r(n)), c = n T) in place of split: it allows far smaller chunks, and its E shows what the
per-tick cost it ignores does to them. Beside them: E at the default --chunks 2, and the --chunks of the
highest E; the summary adds how many points of N replicas a campaign needs for E >= 90 % on W workers. The
scheduler's cost s is projected as max(measured, 1 ms) (here client, scheduler and workers share this
machine's cores) and, when that is more, at Dask's documented ~1 ms per task (a scheduler with a core of
its own).

The timings are of a shared machine: other work on it shows as noise, mostly in the 2-worker figures.

    python benchmarks/executors.py [--workers 1 2] [--chunks 8] [--f14-replicas 25] [--f14-duration S]
        [--jsbsim-replicas 4] [--jsbsim-duration 50] [--noop-jobs 300] [--tiny-jobs 40] [--repeats 3]
        [--f14-campaign 9 200] [--jsbsim-campaign 12 100] [--scheduler tcp://HOST:8786]

On a SLURM cluster: the repository and its venv on a file system every node sees at the same path (a chunk
reads the task's files where it runs), a Dask scheduler beside this script and one single-threaded worker per
allocated core, then this script with --scheduler (it measures that cluster besides this node):

    #!/bin/bash
    #SBATCH --nodes 4 --ntasks-per-node 32 --cpus-per-task 1
    cd /path/to/simpilot
    .venv/bin/dask scheduler --port 8786 --no-dashboard &
    srun .venv/bin/dask worker tcp://$(hostname):8786 --nthreads 1 --no-dashboard &
    sleep 60   # the workers connect
    .venv/bin/python benchmarks/executors.py --scheduler tcp://$(hostname):8786
"""

from __future__ import annotations

import argparse
import math
import os
import pickle
import time
from dataclasses import dataclass, field
from pathlib import Path


from threadpoolctl import threadpool_info, threadpool_limits

from simpilot import executors, progress, runner
from simpilot.montecarlo import plan
from simpilot.task import load_task

ROOT = Path(__file__).resolve().parents[1]
PROJECTED_WORKERS = (10, 100, 1000)
LIMIT = 0.05  # the overhead a chunk size must keep under
DASK_TASK_S = 1e-3  # Dask's documented scheduler overhead per task


def _noop(shared, args, report):
    """A job that only carries its payload."""


def _blas_threads() -> int:
    """The threads this process's BLAS libraries would use."""
    return max((i["num_threads"] for i in threadpool_info() if i.get("user_api") == "blas"), default=0)


def _blas_job(_shared, _args, _report) -> int:
    return _blas_threads()


def _warm(shareds):
    """On each Dask worker: one tick of each workload (imports, the first vehicle built)."""
    for task_pilot, dt in shareds:
        sha256 = runner.file_sha256(task_pilot[0].vehicle_path)
        runner._chunk(task_pilot, (((1, 0),), dt, True, sha256), lambda done: None)
    return os.getpid()


@dataclass
class Workload:
    key: str
    title: str
    task: object
    pilot: object
    dt: float
    points: int  # campaign
    replicas: int  # per point
    duration_s: float  # per replica
    duration_text: str
    bench_replicas: int  # per chunk of the throughput batch
    bench_duration_s: float
    # fitted worker cost (seconds)
    o: float = 0.0
    p: float = 0.0
    a: float = 0.0
    b: float = 0.0
    o_w: float = 0.0
    calibration: dict = field(default_factory=dict)

    @property
    def shared(self):
        return (self.task, self.pilot)

    def chunk_s(self, n: int, T: float) -> float:
        return self.o_w + self.p * (n - 1) + (T / self.dt) * (self.a + self.b * n)

    @property
    def rate(self) -> float:
        """Reference replica-s per s of one worker: an unsplit point, no fixed cost."""
        n, T = self.replicas, self.duration_s
        return n * T / (self.p * n + (T / self.dt) * (self.a + self.b * n))

    @property
    def work(self) -> float:
        return self.points * self.replicas * self.duration_s

    def replicas_for(self, overhead: float = 0.05) -> int:
        """The fewest replicas (of the campaign's duration) a chunk needs for its fixed and per-tick costs (o_w, a)
        to be at most `overhead` of its wall: o_w + K a <= overhead t, K = T / dt ticks."""
        K = self.duration_s / self.dt
        fixed = self.o_w + K * self.a
        return max(1, math.ceil(((1 - overhead) * fixed + overhead * self.p) / (overhead * (self.p + K * self.b))))


def best_of(repeats: int, fn) -> float:
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def calibrate(w: Workload, n_hi: int, cal_s: float, repeats: int) -> None:
    """The worker cost model of the docstring's step 1, in this process."""
    blob = pickle.dumps(w.shared)
    ticks = round(cal_s / w.dt)

    def chunk(n: int, duration: float) -> float:
        args = (((n, 0),), duration, True, runner.file_sha256(w.task.vehicle_path))  # as a chunk of several
        return best_of(repeats, lambda: runner._chunk(pickle.loads(blob), args, lambda d: None))

    with threadpool_limits(1, user_api="blas"):
        chunk(1, w.dt)  # first vehicle built in this process
        tiny = {n: chunk(n, w.dt) for n in (1, n_hi)}
        long = {n: chunk(n, ticks * w.dt) for n in (1, n_hi)}
    tick = {n: max(0.0, (long[n] - tiny[n]) / (ticks - 1)) for n in (1, n_hi)}
    w.o = tiny[1]
    w.p = max(0.0, (tiny[n_hi] - tiny[1]) / (n_hi - 1))
    w.a = max(0.0, (n_hi * tick[1] - tick[n_hi]) / (n_hi - 1))
    w.b = max(1e-12, (tick[n_hi] - w.a) / n_hi)
    w.calibration = {"n_hi": n_hi, "cal_s": ticks * w.dt, "tiny": tiny, "long": long}


@dataclass
class Measured:
    label: str
    kind: str  # embedded, local, remote
    workers: int
    startup_s: float | None = None
    warm_s: float | None = None
    blas: int = 0  # BLAS threads per worker
    noop_s: float = 0.0  # per job
    tiny_s: dict = field(default_factory=dict)  # per chunk, by workload
    wall_s: dict = field(default_factory=dict)  # throughput batch, by workload
    chunks: int = 0  # of each throughput batch

    def rate(self, w: Workload) -> float:
        return self.chunks * w.bench_replicas * w.bench_duration_s / self.wall_s[w.key]


def measure(executor, m: Measured, workloads: list[Workload], args) -> None:
    fshared = workloads[0].shared
    jobs = [executors.Job(_noop, fshared, (i,), 1.0) for i in range(args.noop_jobs)]
    t0 = time.perf_counter()
    executor.run(jobs, "no-op jobs", unit="jobs")
    m.noop_s = (time.perf_counter() - t0) / len(jobs)
    for w in workloads:
        jobs = runner.chunk_jobs(w.task, w.pilot, args.tiny_jobs, 1, w.dt, args.tiny_jobs)
        t0 = time.perf_counter()
        executor.run(jobs, f"{w.key} tiny chunks")
        m.tiny_s[w.key] = (time.perf_counter() - t0) / len(jobs)
    # a remote cluster gets a batch of at least 2 chunks per worker
    m.chunks = args.chunks if m.kind != "remote" else max(args.chunks, 2 * m.workers)
    for w in workloads:
        jobs = runner.chunk_jobs(w.task, w.pilot, m.chunks * w.bench_replicas, 2, w.bench_duration_s, m.chunks)
        t0 = time.perf_counter()
        executor.run(jobs, f"{w.key} throughput")
        m.wall_s[w.key] = time.perf_counter() - t0


def dask_executor(kind: str, n: int, address: str | None, workloads: list[Workload]):
    t0 = time.perf_counter()
    ex = executors.DaskExecutor.local(n) if kind == "local" else executors.DaskExecutor.remote(address)
    startup = time.perf_counter() - t0
    t0 = time.perf_counter()
    ex.client.run(_warm, [(w.shared, w.dt) for w in workloads])
    ex.run([executors.Job(_noop, workloads[0].shared, (i,), 1.0) for i in range(2 * ex.workers)], "warm-up")
    warm = time.perf_counter() - t0
    blas = max(ex.client.run(_blas_threads).values())
    return ex, startup, warm, blas


def project(w: Workload, s: float, W: int, k: int) -> dict:
    """The docstring's projection of `w`'s campaign on W workers at --chunks k."""
    sizes = runner.chunk_sizes(w.replicas, k)
    J = w.points * len(sizes)
    T = w.duration_s
    t_max, t_min = w.chunk_s(max(sizes), T), w.chunk_s(min(sizes), T)
    total = max(math.ceil(J / W) * t_max + min(J, W) * s, J * s + t_max)
    ideal = w.work / (W * w.rate)
    return {"k": len(sizes), "n": min(sizes), "n_max": max(sizes), "J": J, "t": t_max, "time": total,
            "E": ideal / total, "split": 1 - min(sizes) * T / (w.rate * t_min), "fixed": w.o_w / t_min,
            "sched": min(J, W) * s / t_min}


def rule(w: Workload, s: float, W: int, cost: str) -> tuple[dict, bool]:
    """The most chunks per point whose chunks keep `cost` ("split": all a split costs; "fixed": o_w only) and the
    scheduler's load each <= 5 %; whole points, flagged, when none does."""
    for k in range(w.replicas, 0, -1):
        row = project(w, s, W, k)
        if row[cost] <= LIMIT and row["sched"] <= LIMIT:
            return row, True
    return project(w, s, W, 1), False


def best(w: Workload, s: float, W: int) -> dict:
    return max((project(w, s, W, k) for k in range(1, w.replicas + 1)), key=lambda r: r["E"])


def points_needed(w: Workload, s: float, W: int, target: float = 0.9) -> int | None:
    """The fewest points (of the campaign's replicas each, --chunks a power of 2 or 1) that reach `target` E."""
    ks = [1] + [2**i for i in range(1, int(math.log2(w.replicas)) + 1)]
    points, P = w.points, 1
    try:
        while P <= 10**6:
            w.points = P
            if max(project(w, s, W, k)["E"] for k in ks) >= target:
                return P
            P = max(P + 1, int(P * 1.1))
        return None
    finally:
        w.points = points


def projection_table(w: Workload, s: float, label: str) -> list[tuple]:
    print(f"\n  {w.title}, scheduler {s * 1e3:.2f} ms per task ({label}):")
    print(f"  {'':>7} | {'5 % rule, all overhead':<64} | {'o_w only':<22} | {'--chunks 2':<13} | "
          f"{'best':<31}")
    print(f"  {'workers':>7} | {'--chunks':>8} {'replicas':>8} {'chunk s':>8} {'chunks J':>8} {'J>=W':>4} "
          f"{'split':>6} {'E':>6} {'time s':>8} | {'--chunks':>8} {'replicas':>8} {'E':>6}* | {'J':>5} {'E':>6} | "
          f"{'--chunks':>8} {'chunk s':>7} {'E':>6} {'time s':>6}")
    out = []
    for W in (1,) + PROJECTED_WORKERS:
        row, ok = rule(w, s, W, "split")
        fix, fix_ok = rule(w, s, W, "fixed")
        two = project(w, s, W, 2)
        top = best(w, s, W)
        reps = f"{row['n']}" if row["n"] == row["n_max"] else f"{row['n']}-{row['n_max']}"
        fixreps = f"{fix['n']}" if fix["n"] == fix["n_max"] else f"{fix['n']}-{fix['n_max']}"
        print(f"  {W:>7,} | {row['k']:>7}{' ' if ok else '!'} {reps:>8} {row['t']:>8.2f} {row['J']:>8,} "
              f"{'yes' if row['J'] >= W else 'no':>4} {row['split']:>6.1%} {row['E']:>6.1%} {row['time']:>8.1f} | "
              f"{fix['k']:>7}{' ' if fix_ok else '!'} {fixreps:>8} {fix['E']:>6.1%}  | {two['J']:>5,} {two['E']:>6.1%} | "
              f"{top['k']:>8} {top['t']:>7.2f} {top['E']:>6.1%} {top['time']:>6.1f}")
        out.append((W, row, ok, two, top, fix))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="worker counts measured (default 1 2)")
    ap.add_argument("--chunks", type=int, default=8, help="chunks of each throughput batch (default 8)")
    ap.add_argument("--f14-replicas", type=int, default=25, help="replicas per F-14 chunk (default 25)")
    ap.add_argument("--f14-duration", type=float, default=None,
                    help="s per F-14 replica (default: the campaign's, run-in + window)")
    ap.add_argument("--jsbsim-replicas", type=int, default=4, help="replicas per JSBSim chunk (default 4)")
    ap.add_argument("--jsbsim-duration", type=float, default=50.0, help="s per JSBSim replica (default 50)")
    ap.add_argument("--noop-jobs", type=int, default=300, help="no-op jobs per executor (default 300)")
    ap.add_argument("--tiny-jobs", type=int, default=40, help="1-replica 1-tick chunks per workload (default 40)")
    ap.add_argument("--repeats", type=int, default=3, help="best of, for the in-process worker cost (default 3)")
    ap.add_argument("--f14-campaign", type=int, nargs=2, default=[9, 200], metavar=("POINTS", "REPLICAS"))
    ap.add_argument("--jsbsim-campaign", type=int, nargs=2, default=[12, 100], metavar=("POINTS", "REPLICAS"))
    ap.add_argument("--scheduler", help="an existing Dask cluster to measure too (tcp://HOST:PORT)")
    args = ap.parse_args()
    progress.SILENT = True
    t_start = time.perf_counter()

    print(f"simpilot scale benchmark: {os.cpu_count()} cores here, load average {os.getloadavg()[0]:.1f} at start")
    f14 = load_task(ROOT / "tasks" / "f14_tracking.toml", "filtered_noise")
    jsb = load_task(ROOT / "tasks" / "a4_windup_turn.toml", "filtered_noise")
    t0 = time.perf_counter()
    fp, jp = plan(f14, "ocm"), plan(jsb, "ocm")
    design_s = time.perf_counter() - t0
    workloads = [
        Workload("F-14", "F-14 OCM", fp.task, fp.pilot, fp.task.dt_s, *args.f14_campaign, fp.duration_s,
                 f"run-in {fp.task.run_in_s:g} s (montecarlo.plan) + window {fp.window_s:g} s",
                 args.f14_replicas, args.f14_duration or fp.duration_s),
        Workload("JSBSim", "JSBSim A-4 OCM", jp.task, jp.pilot, jp.task.dt_s, *args.jsbsim_campaign, jp.duration_s,
                 f"the task's run-in {jsb.run_in_s:g} s + window {jsb.measurement_s:g} s",
                 args.jsbsim_replicas, args.jsbsim_duration),
    ]
    payload = len(pickle.dumps(workloads[0].shared))
    print(f"OCM pilots designed in {design_s:.1f} s; the F-14 (task, pilot) payload is {payload / 1e3:.0f} kB pickled")
    print("campaigns projected:")
    for w in workloads:
        print(f"  {w.title}: {w.points} points x {w.replicas} replicas x {w.duration_s:g} s ({w.duration_text}) "
              f"= {w.work:,.0f} replica-s")

    # ---- 1. worker cost in this process
    calibrate(workloads[0], min(workloads[0].replicas, 200), 20.0, args.repeats)
    calibrate(workloads[1], min(workloads[1].replicas, 100), 3.0, args.repeats)
    print(f"\n1. Worker cost of a chunk, in this process (one BLAS thread, best of {args.repeats}): "
          "chunk wall = o + p (n - 1) + (T / dt) (a + b n)")
    print(f"  {'workload':<8} {'fitted from':<34} {'o ms':>7} {'p ms':>7} {'a us':>7} {'b us':>7} "
          f"{'r: replica-s/s per worker':>26}")
    for w in workloads:
        c = w.calibration
        print(f"  {w.key:<8} {'1 and ' + str(c['n_hi']) + ' replicas x 1 tick, ' + format(c['cal_s'], 'g') + ' s':<34} "
              f"{w.o * 1e3:>7.1f} {w.p * 1e3:>7.2f} {w.a * 1e6:>7.2f} {w.b * 1e6:>7.3f} {w.rate:>26,.0f}")
    print("  o fixed per chunk, p per further replica, a per tick per chunk, b per tick per replica; r on one unsplit "
          "point\n  of the campaign (F-14: its per-tick cost a spread over 200 replicas)")

    # ---- 2-3. executors
    rows: list[Measured] = []
    for n in args.workers:
        ex = executors.Embedded(n)
        threads = max(executors.Embedded(n).run([executors.Job(_blas_job, None, ())] * 2, "BLAS threads"))
        m = Measured(f"embedded, {n} process{'es' * (n > 1)}", "embedded", n, blas=threads)
        measure(ex, m, workloads, args)
        rows.append(m)
    plan_dask = [("local", n, None) for n in args.workers] + ([("remote", 0, args.scheduler)] if args.scheduler else [])
    for kind, n, address in plan_dask:
        ex, startup, warm, blas = dask_executor(kind, n, address, workloads)
        try:
            label = (f"Dask LocalCluster, {n} worker{'s' * (n > 1)}" if kind == "local"
                     else f"Dask {address}, {ex.workers} workers")
            m = Measured(label, kind, ex.workers, startup, warm, blas)
            measure(ex, m, workloads, args)
            rows.append(m)
        finally:
            ex.close()

    lw = max(34, *(len(m.label) for m in rows))
    print("\n2. Executors (start-up and first job not counted below)")
    for m in rows:
        extra = "" if m.startup_s is None else (f", start-up {m.startup_s:.2f} s, warm-up {m.warm_s:.2f} s "
                                                "(a tick of each workload on every worker, a first batch)")
        print(f"  {m.label:<{lw}} {m.blas} BLAS thread(s) per worker{extra}")
    print(f"\n  2a. scheduling cost per job: {args.noop_jobs} no-op jobs carrying the F-14 (task, pilot), "
          f"{payload / 1e3:.0f} kB")
    print(f"  2b. fixed cost of a real chunk: {args.tiny_jobs} chunks of 1 replica x 1 tick per workload")
    print(f"  {'executor':<{lw}} {'no-op ms/job':>12} | {'F-14 ms/chunk':>13} {'- no-op':>8} | "
          f"{'JSBSim ms/chunk':>15} {'- no-op':>8}")
    for m in rows:
        cells = []
        for w in workloads:
            t = m.tiny_s[w.key]
            minus = f"{(t - m.noop_s) * 1e3:>8.1f}" if m.workers == 1 else f"{'':>8}"
            cells.append((t, minus))
        print(f"  {m.label:<{lw}} {m.noop_s * 1e3:>12.2f} | {cells[0][0] * 1e3:>13.1f} {cells[0][1]} | "
              f"{cells[1][0] * 1e3:>15.1f} {cells[1][1]}")
    print("  (ms per job of the whole batch: with 2 workers two run at once; '- no-op' on 1 worker is o as a worker "
          "pays it)")

    local = [m for m in rows if m.kind == "local"]
    dask_rows = [m for m in rows if m.kind != "embedded"]
    one_local = next((m for m in local if m.workers == 1), None)
    widest = max(dask_rows, key=lambda m: (m.kind == "remote", m.workers)) if dask_rows else None
    s_measured = widest.noop_s if widest else DASK_TASK_S  # where the workers are least the bottleneck
    s_source = widest.label if widest else "none measured"
    for w in workloads:
        w.o_w = max(w.o, one_local.tiny_s[w.key] - one_local.noop_s) if one_local else w.o

    print("\n3. Throughput")
    for w in workloads:
        total = args.chunks * w.bench_replicas * w.bench_duration_s
        model_1 = args.chunks * w.chunk_s(w.bench_replicas, w.bench_duration_s)
        print(f"  {w.title}: {args.chunks} chunks x {w.bench_replicas} replicas x {w.bench_duration_s:g} s "
              f"= {total:,.0f} replica-s (cost model of 1.: {total / model_1:,.0f} replica-s/s on 1 worker"
              + (", a remote cluster 2 chunks per worker" if args.scheduler else "") + ")")
        print(f"  {'executor':<{lw}} {'workers':>7} {'wall s':>7} {'replica-s/s':>12} {'per worker':>11} "
              f"{'speed-up':>9}")
        for kind in ("embedded", "local", "remote"):
            group = [m for m in rows if m.kind == kind]
            first = group[0] if kind != "remote" or one_local is None else one_local
            for m in group:
                rate, base = m.rate(w), first.rate(w)
                print(f"  {m.label:<{lw}} {m.workers:>7} {m.wall_s[w.key]:>7.2f} {rate:>12,.0f} "
                      f"{rate / m.workers:>11,.0f} {rate / base:>8.2f}x")
        print()

    # ---- 4. projection
    print("4. Projected campaigns (model in the docstring)")
    for w in workloads:
        print(f"  {w.title}: o_w {w.o_w * 1e3:.1f} ms per chunk (max of {w.o * 1e3:.1f} in process and "
              f"{(one_local.tiny_s[w.key] - one_local.noop_s) * 1e3 if one_local else float('nan'):.1f} through "
              f"the 1-worker LocalCluster), r {w.rate:,.0f} replica-s/s per worker: {w.work / w.rate / 60:,.1f} min "
              "of one worker")
    s_head = max(s_measured, DASK_TASK_S)
    cases = [(s_head, f"max(measured {s_measured * 1e3:.2f} ms on {s_source}, 1 ms)")]
    if s_head > DASK_TASK_S:
        cases.append((DASK_TASK_S, "Dask's documented 1 ms per task: a scheduler with a core of its own"))
    tables = {}
    for w in workloads:
        for s, label in cases:
            tables[w.key, s] = projection_table(w, s, label)
    print("\n  5 % rule, all overhead: the most chunks per point (--chunks) whose chunks each cost <= 5 % beyond their "
          "replica-seconds\n  at r (split: the fixed cost o_w and the loop's per-tick cost repeated in every chunk) "
          "and keep the scheduler <= 5 % busy\n  (min(J, W) s / chunk s); o_w only: the same with the fixed cost "
          "o_w / chunk s alone in place of split (* its E counts all);\n  ! no split meets it: whole points; chunk s: "
          "one chunk's wall on a worker; J = points x --chunks;\n  E = ideal / projected time; time s: the "
          "campaign's projected wall; best: the --chunks of the highest E\n")

    # ---- summary
    print("Summary")
    for w in workloads:
        parts = []
        for kind in ("embedded", "local", "remote"):
            group = [m for m in rows if m.kind == kind]
            if group:
                rates = [m.rate(w) for m in group]
                ws = "/".join(str(m.workers) for m in group)
                parts.append(f"{kind} {' -> '.join(f'{r:,.0f}' for r in rates)} ({ws} workers"
                             + (f", {rates[-1] / rates[0]:.2f}x" if len(group) > 1 else "") + ")")
        print(f"  {w.title}: replica-s/s {'; '.join(parts)}")
        print(f"    per chunk on a worker {w.o_w * 1e3:.0f} ms fixed; r {w.rate:,.0f} replica-s/s per worker on whole "
              f"points; the campaign is {w.work:,.0f} replica-s = {w.work / w.rate / 60:,.1f} worker-min")
        n5 = w.replicas_for()
        print(f"    a chunk keeps its own overhead (fixed {w.o_w * 1e3:.0f} ms + {w.a * 1e6:.0f} us per tick) under 5 % "
              f"from {n5:,} replicas x {w.duration_s:g} s ({w.chunk_s(n5, w.duration_s):.0f} s on a worker)")
        print(f"    {'scheduler':>9} {'workers':>7} | {'5 % rule: --chunks':>18} {'J':>5} {'E':>5} | {'--chunks 2: E':>13} | "
              f"{'best: --chunks':>14} {'E':>5} | {'fewest points of ' + str(w.replicas) + ' for E >= 90 %':>33}")
        for s, _ in cases:
            for W, row, ok, two, top, fix in tables[w.key, s][1:]:
                P = points_needed(w, s, W)
                print(f"    {s * 1e3:>6.2f} ms {W:>7,} | {row['k']:>18} {row['J']:>5,} {row['E']:>5.0%} | "
                      f"{two['E']:>13.0%} | {top['k']:>14} {top['E']:>5.0%} | "
                      f"{f'{P:,}' if P else '> 10^6':>33}")
    print(f"  scheduler per task: {s_measured * 1e3:.2f} ms measured ({s_source}); embedded pool per job: "
          + ", ".join(f"{m.noop_s * 1e3:.2f} ms ({m.workers})" for m in rows if m.kind == "embedded"))
    if local:
        print(f"  LocalCluster start-up {', '.join(f'{m.startup_s:.1f}' for m in local)} s "
              f"({', '.join(str(m.workers) for m in local)} workers)")
    print(f"  whole benchmark {time.perf_counter() - t_start:.0f} s wall")


if __name__ == "__main__":
    main()
