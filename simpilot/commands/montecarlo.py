"""`simpilot montecarlo TASK`: replicas against the pilot models' steady-state predictions, at one point or at
every point of ``--sweep``s (a campaign), on this machine or a Dask cluster."""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from .. import executors
from ..campaign import Campaign, Outcome, Prepared, load_points, prepare, run_campaign
from ..cli import RESUME_LATEST
from ..data import resolve
from ..errors import ConfigError, SimpilotError, SimulationError
from ..montecarlo import (DISAGREES, MAX_REPLICAS_TO_DECIDE, UNDECIDED, VERDICT_WORD, MonteCarloReport,
                          ScoreCheck)
from ..results_table import ResultsTable, cell, find_table, free_path
from ..runner import chunk_sizes
from ..task import load_task

#: exit code of a Monte Carlo whose replicas disagree with a prediction; of one where none disagrees but some
#: check is undecided (more replicas would decide it)
EXIT_DISAGREES, EXIT_UNDECIDED = 1, 3
#: where a campaign's table goes unless --table names it
CAMPAIGNS = Path("logs") / "campaigns"


def _pct(x: float | None) -> str:
    return "" if x is None else f"{100 * x:+.2f}%"


def _campaign(args: argparse.Namespace) -> Campaign:
    return Campaign(resolve(args.task), tuple(args.pilot or ["ocm"]), tuple(args.sweep),
                    args.replicas, args.seed, args.chunks, args.disturbance, args.variant, args.run_in, args.window)


def _new_table(args: argparse.Namespace, c: Campaign, prep: Prepared, definition: dict) -> ResultsTable | None:
    """A campaign's new table: named, or (a sweep) the next free name in logs/campaigns/."""
    if args.table is None and not c.sweeps:
        return None
    path = args.table or CAMPAIGNS / f"{c.task_path.stem}-{'-'.join(c.pilots)}-seed{c.seed}.csv"
    return ResultsTable.create(free_path(path), definition, c.keys, prep.scores)


def verdict_text(check: ScoreCheck, tolerance: float) -> str:
    """yes, NO, or undecided with the replicas that would decide it ('' without a prediction)."""
    verdict = check.verdict(tolerance)
    if verdict == UNDECIDED:
        n = check.replicas_to_decide(tolerance)
        more = "" if n is None else f" (~{n:,} replicas would decide)" if n < MAX_REPLICAS_TO_DECIDE else \
            f" (not at {MAX_REPLICAS_TO_DECIDE:,} replicas)"
        return "undecided" + more
    return "" if verdict is None else VERDICT_WORD[verdict]


def _resumed(args: argparse.Namespace, definition: dict) -> Path:
    """The table `--resume` names, or (given alone) this campaign's latest table in its folder."""
    if args.resume is not RESUME_LATEST:
        return args.resume
    folder = args.table.parent if args.table else CAMPAIGNS
    found = find_table(folder, definition)
    if found is None:
        raise ConfigError(f"no table of this campaign in {folder}/ to resume (name one: --resume NAME.csv)")
    return found


def _print_report(rep: MonteCarloReport, seed: int, tolerance: float) -> tuple[list[str], list[str]]:
    """The report's table; the scores that disagree, and those undecided."""
    disagree, undecided = [], []
    decay = "" if rep.slowest_decay_per_s is None else f" (slowest loop mode decays at {rep.slowest_decay_per_s:.4g} 1/s)"
    print(f"  Monte Carlo: pilot {rep.pilot}, {rep.n_replicas} replicas, disturbance {rep.disturbance}, "
          f"seed {seed}, {rep.chunks} chunk(s)")
    if rep.prediction is not None:
        print(f"  continuous: {rep.prediction.model}")
    print(f"  run-in {rep.run_in_s:g} s{decay}, window {rep.window_s:g} s, wall {rep.wall_s:.1f} s")
    print(f"  {'score':<14} {'continuous':>10} {'discrete':>10} {'Monte Carlo':>10} {'95% CI':>21} "
          f"{'MC/cont':>8} {'MC/disc':>8}  agrees (<= {100 * tolerance:g}% or in a CI no wider, or via discrete)")
    for c in rep.checks:
        cont = "" if c.continuous is None else f"{c.continuous:.4g}"
        disc = "" if c.discrete is None else f"{c.discrete:.4g}"
        verdict = c.verdict(tolerance)
        if verdict == DISAGREES:
            disagree.append(c.name)
        elif verdict == UNDECIDED:
            undecided.append(c.name)
        print(f"  {c.name:<14} {cont:>10} {disc:>10} {c.mc:>10.4g} {f'[{c.mc_low:.4g}, {c.mc_high:.4g}]':>21} "
              f"{_pct(c.difference(c.continuous)):>8} {_pct(c.difference(c.discrete)):>8}  {verdict_text(c, tolerance)}")
    return disagree, undecided


def write_points(path: Path, keys: tuple[str, ...], outcomes: list[Outcome], tolerance: float) -> None:
    """Per point, pilot and score: the prediction beside the Monte Carlo (``NAME.points.csv``)."""
    columns = ["point", *keys, "pilot", "score", "continuous", "discrete", "monte_carlo", "ci_low", "ci_high",
               "mc_over_continuous", "verdict", "replicas_to_decide", "note"]
    rows = []
    for o in outcomes:
        values = [o.point.index, *(v for _, v in o.point.values), o.pilot]
        if o.report is None:
            rows.append(values + [""] * 9 + [f"did not finish: {o.error}"])
            continue
        for c in o.report.checks:
            verdict = c.verdict(tolerance)
            rows.append(values + [c.name, c.continuous, c.discrete, c.mc, c.mc_low, c.mc_high,
                                  None if c.difference(c.continuous) is None else 1 + c.difference(c.continuous),
                                  verdict, c.replicas_to_decide(tolerance) if verdict == UNDECIDED else None, ""])
    with path.open("w", encoding="utf-8", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows([columns, *[[cell(v) for v in r] for r in rows]])


def main(args: argparse.Namespace) -> int:
    c = _campaign(args)
    base = load_task(c.task_path, c.disturbance, c.variant)
    print(base.title)
    print("  MC = sqrt(mean window mean square) [95% CI]; continuous = the pilot model's own prediction; "
          "discrete = exact statistics of the simulated loop with this disturbance")
    with executors.opened(args.cluster, args.scheduler) as executor:
        loaded = load_points(c)
        print(f"  {len(loaded.points)} point(s) x {len(c.pilots)} pilot(s) x "
              f"{len(chunk_sizes(c.n_replicas, c.chunks))} chunk(s) on {executor.description}")
        definition = c.definition(base)
        table = None if args.resume is None else ResultsTable.resume(  # checked before any pilot is designed
            _resumed(args, definition), definition, c.keys, loaded.scores, chunk_sizes(c.n_replicas, c.chunks))
        prep = prepare(c, loaded)
        table = table or _new_table(args, c, prep, definition)
        if table is not None:
            print(f"  table: {table.path}" + (f" ({len(table.done)} chunk(s) already in it)" if table.done else ""))
            for point, pilot, chunk in table.mismatched:
                print(f"  note: chunk {chunk} of the {pilot} pilot at point {point} does not match its digest "
                      "(edited or damaged since it was written): it runs again")
        n_jobs = len(prep.plans) * len(chunk_sizes(c.n_replicas, c.chunks)) - (0 if table is None else len(table.done))
        if 0 < n_jobs < executor.workers:
            print(f"  note: {n_jobs} chunk(s) to run on {executor.workers} workers; --chunks sets how many per point")
        try:
            outcomes = run_campaign(prep, table)
        except (KeyboardInterrupt, SimpilotError) as exc:
            if table is not None:
                print(f"  {'interrupted' if isinstance(exc, KeyboardInterrupt) else 'stopped by an error'}: "
                      f"{len(table.done)} chunk(s) are kept in {table.path}; the same command with "
                      f"--resume {table.path} runs the rest")
            raise
        finally:
            if table is not None:
                table.close()
    if len(outcomes) == 1 and outcomes[0].report is None:
        raise SimulationError(outcomes[0].error)
    disagree, undecided, unfinished = [], [], []
    for o in outcomes:
        print()
        if o.point.values:
            print(f"  point {o.point.index}: {o.point.label}")
        if o.report is None:
            print(f"  Monte Carlo: pilot {o.pilot}: did not finish: {o.error}")
            unfinished.append(f"{o.pilot} at point {o.point.index}" if o.point.values else o.pilot)
            continue
        where = f" at point {o.point.index}" if o.point.values else ""
        no, open_ = _print_report(o.report, c.seed, args.tolerance)
        disagree += [f"{o.pilot}{where} {name}" for name in no]
        undecided += [f"{o.pilot}{where} {name}" for name in open_]
    reports = [o.report for o in outcomes if o.report is not None]
    if not c.sweeps and len(reports) > 1:
        print("\n  side by side, Monte Carlo [95% CI]:")
        print(f"  {'score':<14} " + " ".join(f"{r.pilot:>28}" for r in reports))
        for i, check in enumerate(reports[0].checks):
            cells = [f"{r.checks[i].mc:.4g} [{r.checks[i].mc_low:.4g}, {r.checks[i].mc_high:.4g}]" for r in reports]
            print(f"  {check.name:<14} " + " ".join(f"{x:>28}" for x in cells))
    if table is not None:
        points_path = table.path.with_name(f"{table.path.stem}.points.csv")
        write_points(points_path, c.keys, outcomes, args.tolerance)
        written = [table.path, points_path, table.definition_path]
        parquet = table.finish(c.pilots)
        written += [parquet] if parquet else []
        print(f"\n  written: {', '.join(map(str, written))}" + ("" if parquet else " (no Parquet: pyarrow is not installed)"))
    if disagree or unfinished:
        print(f"\n  disagrees with its prediction: {', '.join(disagree + [f'{p} (did not finish)' for p in unfinished])}")
    if undecided:
        print(f"\n  undecided (the 95% interval is wider than the {100 * args.tolerance:g}% band): {', '.join(undecided)}; "
              "more replicas (--replicas) or a longer window (--window) decide")
    return EXIT_DISAGREES if disagree or unfinished else EXIT_UNDECIDED if undecided else 0
