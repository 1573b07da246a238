"""Command line: ``simpilot run | fly | replay | fit | info | predict | montecarlo | compare | hq | study | import |
recover``.

Exit codes: 0 done, 1 a Monte Carlo check disagrees, 2 bad input or an error (one line on stderr),
130 / 143 interrupted by SIGINT (Ctrl-C) / SIGTERM, 141 the output pipe was closed (``| head``).
Every option is checked when it is parsed; a usage error is one line too.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import math
import os
import signal
import sys
import warnings
from pathlib import Path

from . import __version__
from .catalogue import (AGREEMENT_TOLERANCE, COMPARISON_HELP, DISTURBANCE_KINDS, ENV_SCHEDULER, FITTED_PARAMETERS,
                        PILOT_KINDS, STICK_INPUTS)
from .errors import ConfigError, Interrupted, SimpilotError

#: the commands, each a module of `simpilot.commands` with ``main(args) -> exit code``, imported when it runs
COMMANDS = ("run", "fly", "replay", "fit", "info", "montecarlo", "predict", "compare", "recover", "hq", "study",
            "import")
#: a command whose module's name is not its own (`import` is Python's)
MODULES = {"import": "import_run"}
#: ``montecarlo --resume`` without a table: the campaign's latest
RESUME_LATEST = Path("(latest)")
EXIT_ERROR, EXIT_PIPE = 2, 128 + signal.SIGPIPE
#: SIMPILOT_DEBUG=1 lets an unexpected exception show its traceback
DEBUG = "SIMPILOT_DEBUG"


class _Parser(argparse.ArgumentParser):
    """Usage errors on one line: ``simpilot: error: ...``, exit 2."""

    def error(self, message: str):
        command = self.prog.removeprefix("simpilot").strip()
        self.exit(EXIT_ERROR, f"simpilot: error: {command + ': ' if command else ''}{message} (see {self.prog} --help)\n")


def integer(minimum: int, maximum: int | None = None):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if value < minimum or (maximum is not None and value > maximum):
            bound = f">= {minimum}" if maximum is None else f"in {minimum}..{maximum}"
            raise argparse.ArgumentTypeError(f"must be {bound}, got {value}")
        return value
    return parse


def seconds(positive: bool):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not math.isfinite(value) or value < 0 or (positive and value == 0):
            raise argparse.ArgumentTypeError(f"must be a finite number {'> 0' if positive else '>= 0'}, got {text}")
        return value
    return parse


def file_path(text: str) -> Path:
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path")
    return Path(text)


def csv_path(text: str) -> Path:
    """A campaign table's name: NAME.csv."""
    path = file_path(text)
    if path.suffix != ".csv":
        raise argparse.ArgumentTypeError(f"a campaign table is a NAME.csv file, got {text!r}")
    return path


def replica_span(text: str) -> slice:
    """``A:B`` (replicas A .. B-1), ``A:`` or ``N`` (replica N alone)."""
    parts = text.split(":")
    try:
        if len(parts) == 1:
            start = int(parts[0])
            stop = start + 1
        elif len(parts) == 2:
            start = int(parts[0]) if parts[0] else 0
            stop = int(parts[1]) if parts[1] else None
        else:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a replica span A:B: {text!r}") from None
    if start < 0 or (stop is not None and stop <= start):
        raise argparse.ArgumentTypeError(f"not a replica span with 0 <= A < B: {text!r}")
    return slice(start, stop)


SEED = integer(0, 2**128 - 1)
TASK_HELP = "task TOML file (or a shipped task's name, e.g. f14_tracking)"
COUNT = integer(1)


def checked(parse):
    """An argparse type from a parser raising ConfigError."""
    def parse_option(text: str):
        try:
            return parse(text)
        except ConfigError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    return parse_option


def _cluster(text: str) -> str:
    from .executors import parse_cluster

    parse_cluster(text)
    return text


def _sweep(text: str):
    from .campaigns import parse_sweep

    return parse_sweep(text)


def add_executor_options(parser: argparse.ArgumentParser) -> None:
    """Where a command's batches run (default: this machine's processes)."""
    parser.add_argument("--cluster", type=checked(_cluster), default=None, metavar="local:N",
                        help="run on a Dask LocalCluster of N worker processes started here")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                        help=f"run on the Dask cluster of this scheduler (default: ${ENV_SCHEDULER} if set)")


@functools.cache  # built once per process (about 15 ms: argparse looks up a translation for every help string)
def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="simpilot", description="Pilot-in-the-loop flight simulator.",
                epilog="exit codes: 0 ok, 1 a Monte Carlo check disagrees, 2 bad input or error, 3 a Monte Carlo "
                       "check is undecided (more replicas decide it), 130/143 interrupted (SIGINT/SIGTERM), 141 "
                       "output pipe closed")
    p.add_argument("--version", action="version", version=f"simpilot {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p.subparsers = sub

    r = sub.add_parser("run", help="fly a task and print its RMS scores")
    r.add_argument("task", type=file_path, help=TASK_HELP)
    r.add_argument("--pilot", default="crossover", choices=sorted(PILOT_KINDS), help="pilot model (default crossover)")
    r.add_argument("--duration", type=seconds(True), default=None,
                   help="seconds of sim time (default: run-in + window)")
    r.add_argument("--seed", type=SEED, default=0, help="seed of the run's random generator (default 0)")
    r.add_argument("--replicas", type=COUNT, default=1, help="independent replicas in one batch (default 1)")
    r.add_argument("--realtime", action="store_true", help="pace ticks to the wall clock and report lateness")
    r.add_argument("--disturbance", choices=DISTURBANCE_KINDS, default=None,
                   help="override the task's reticle disturbance")
    r.add_argument("--variant", default=None, help="a [variants.NAME] of the task (see `simpilot info TASK`)")
    r.add_argument("--log", type=file_path, default=None,
                   help="MCAP output (default logs/<task>-<pilot>-seed<N>.mcap; a taken name gives NAME-1, ...)")
    r.add_argument("--overwrite", action="store_true", help="replace an existing log of that name")
    r.add_argument("--log-every", type=COUNT, default=1, metavar="N", help="log every N-th tick (default 1)")
    r.add_argument("--log-replicas", type=replica_span, default=None, metavar="A:B",
                   help="log replicas A .. B-1 only (default all)")
    r.add_argument("--no-log", action="store_true", help="write no log")

    r.add_argument("--rerun", nargs="?", const="spawn", default=None, metavar="OUT.rrd | URL",
                   help="stream the run live to Rerun while it flies: a spawned viewer (alone), a file (OUT.rrd), or "
                        "a running viewer or server (rerun+http://HOST:PORT/proxy)")

    f = sub.add_parser("fly", help="a person flies a task in a window, by the head-up display, with the stick")
    f.add_argument("task", type=file_path, help="task TOML file with a [hud] table (or a shipped task's name)")
    f.add_argument("--input", choices=STICK_INPUTS, default="auto",
                   help="auto (default): a joystick if one is connected, else the mouse and arrow keys; joystick: "
                        "refuse to start without one; mouse; virtual: a virtual joystick driven by --virtual-pilot")
    f.add_argument("--virtual-pilot", choices=sorted(PILOT_KINDS), default=None,
                   help="the model pilot that moves the virtual joystick (default ocm; with --input virtual)")
    f.add_argument("--unpaced", action="store_true", help="a virtual joystick flies as fast as it can")
    f.add_argument("--stick", type=file_path, default=None,
                   help="stick file: axis per control, inversion, dead band, travel (default: the shipped stick.toml)")
    f.add_argument("--display", type=file_path, default=None,
                   help="display file: the screen's size in mm and px, the eye's distance, the window; the HUD is "
                        "drawn in visual angle from it (default: the shipped screen.toml, a 24-inch monitor at 600 mm)")
    f.add_argument("--duration", type=seconds(True), default=None, help="seconds (default: run-in + window)")
    f.add_argument("--seed", type=SEED, default=0, help="seed of the run's random generator (default 0)")
    f.add_argument("--variant", default=None, help="a [variants.NAME] of the task")
    f.add_argument("--disturbance", choices=DISTURBANCE_KINDS, default=None,
                   help="override the task's reticle disturbance (`fit` needs the sum of sines)")
    f.add_argument("--log", type=file_path, default=None,
                   help="MCAP output (default logs/<task>-person-seed<N>.mcap; a taken name gives NAME-1, ...)")
    f.add_argument("--overwrite", action="store_true", help="replace an existing log of that name")
    f.add_argument("--no-log", action="store_true", help="write no log")

    rp = sub.add_parser("replay", help="open a run's log in the Rerun viewer, with its blueprint")
    rp.add_argument("log", type=file_path, help="a simpilot MCAP log")
    rp.add_argument("--save", type=file_path, default=None, metavar="OUT.rrd", help="write a Rerun file instead")
    rp.add_argument("--overwrite", action="store_true", help="with --save: replace an existing OUT.rrd")
    rp.add_argument("--web", action="store_true", help="serve the web viewer instead of spawning the native one")
    rp.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                    help="with --web: the address the web server listens on (default 127.0.0.1, this machine only; "
                         "0.0.0.0 for every interface)")
    rp.add_argument("--replicas", type=replica_span, default=None, metavar="A:B",
                    help="replay replicas A .. B-1 only (default all)")

    ft = sub.add_parser("fit", help="the OCM's free parameters estimated from a run's log, with confidence intervals")
    ft.add_argument("log", type=file_path, help="a simpilot MCAP log of a run flown with the sum of sines")
    ft.add_argument("--fix", action="append", default=[], metavar="PARAMETER",
                    help=f"hold a parameter at the task's value (repeatable): {', '.join(FITTED_PARAMETERS)}, or attention_GROUP "
                         "for each of the task's OCM attention groups but the last (attention_elevation on the F-14)")
    ft.add_argument("--out", type=file_path, default=None, help="also write the fit here (markdown and JSON)")

    i = sub.add_parser("info", help="summarise a task or aircraft file, eigenvalues beside the printed ones")
    i.add_argument("file", type=file_path, help="a task, aircraft or disturbance-filter TOML file (or a shipped "
                                                "task's name, e.g. f14_tracking)")

    mc = sub.add_parser("montecarlo", help="replicas against the pilot model's steady-state predictions",
                        epilog="exit codes: 0 every check agrees, 1 one disagrees (or a point did not finish), 3 none "
                               "disagrees but one is undecided (its interval is wider than the tolerance band: it says "
                               "how many replicas would decide it), 2 bad input or error")
    mc.add_argument("task", type=file_path, help=TASK_HELP)
    mc.add_argument("--pilot", action="append", choices=sorted(PILOT_KINDS),
                    help="pilot model (default ocm); repeat to run several and print their scores side by side")
    mc.add_argument("--replicas", type=integer(2), default=200, help="replicas (>= 2, default 200)")
    mc.add_argument("--seed", type=SEED, default=0,
                    help="seed of the replicas' generators (default 0; chunk i of several draws from "
                         "SeedSequence(seed).spawn(chunks)[i])")
    mc.add_argument("--run-in", type=seconds(False), default=None,
                    help="seconds before the window (default: long enough for the slowest loop mode)")
    mc.add_argument("--window", type=seconds(True), default=None, help="scoring window, s (default: the task's)")
    mc.add_argument("--disturbance", choices=DISTURBANCE_KINDS, default="filtered_noise",
                    help="reticle disturbance (default filtered_noise: the OCM's own model)")
    mc.add_argument("--variant", default=None, help="a [variants.NAME] of the task (see `simpilot info TASK`)")
    mc.add_argument("--tolerance", type=seconds(False), default=AGREEMENT_TOLERANCE,
                    help="relative agreement bound, >= 0 (default 0.02): a score agrees within it of the model's "
                         "prediction (or in the 95%% interval), or within it of the simulated loop's exact "
                         "statistics when those lie within it of the model's; an interval wider than the band "
                         "(2 x tolerance x prediction) leaves the check undecided")
    mc.add_argument("--chunks", type=integer(1, 100000), default=2,
                    help="seeded sub-batches per point, run in parallel (default 2; results depend on it and the seed "
                         "only, not on where they run)")
    mc.add_argument("--sweep", type=checked(_sweep), action="append", default=[], metavar="KEY=V1,V2,...",
                    help="a campaign: every combination of the values of the dotted task-file keys swept (e.g. "
                         "pilots.ocm.delay_s=0.2,0.3); repeat for a grid")
    mc.add_argument("--table", type=csv_path, default=None, metavar="NAME.csv",
                    help="the campaign's per-replica table (default with --sweep: logs/campaigns/TASK-PILOTS-seedN.csv)")
    mc.add_argument("--resume", type=csv_path, nargs="?", const=RESUME_LATEST, default=None,
                    metavar="NAME.csv", help="go on with a campaign's table: run only the chunks it does not hold, "
                                             "or whose rows no longer match their digest (the same options); alone: "
                                             "this campaign's latest table in logs/campaigns/ (or --table's folder)")
    add_executor_options(mc)

    cp = sub.add_parser("compare", help="redraw a seed's tables and figures (PNG, markdown, CSV)")
    cp.add_argument("name", choices=sorted(COMPARISON_HELP),
                    help="the comparison: " + "; ".join(f"{k}: {v}" for k, v in sorted(COMPARISON_HELP.items())))
    cp.add_argument("log", type=file_path, nargs="?", default=None, metavar="LOG.mcap",
                    help="with `run`: the log whose describing function and remnant are drawn")
    cp.add_argument("--task", type=file_path, default=None, help="task file (default: the shipped one)")
    cp.add_argument("--out", type=file_path, default=None, help="output folder (default logs/compare/NAME)")
    add_executor_options(cp)

    pr = sub.add_parser("predict", help="a pilot model's steady-state predictions for a task")
    pr.add_argument("task", type=file_path, help=TASK_HELP)
    pr.add_argument("--pilot", choices=sorted(PILOT_KINDS), default="ocm",
                    help="ocm (default): covariance solution; structural: designed parameters and the switching "
                         "prediction (the loop of the switch's mean describing function with the switch's own "
                         "injection as a remnant: what montecarlo checks, not Hess's averaged loop); crossover, none: "
                         "the frequency-domain loop; each beside the exact statistics of the simulated loop where the "
                         "pilot is linear")
    pr.add_argument("--variant", default=None, help="a [variants.NAME] of the task (see `simpilot info TASK`)")
    pr.add_argument("--disturbance", choices=DISTURBANCE_KINDS, default=None,
                    help="override the task's reticle disturbance")
    pr.add_argument("--all", action="store_true", help="every signal, state and control, not just the scores")
    pr.add_argument("--decompose", action="store_true",
                    help="each score's variance by source (disturbance, each observation and motor noise or remnant) "
                         "and by frequency band, and the displays the pilot uses (simpilot/decomposition.py)")

    hq = sub.add_parser("hq", help="handling qualities from the pilot-vehicle loops: criteria, levels, predicted PR")
    hq.add_argument("task", type=file_path, help=TASK_HELP + ", or a table of Hess's elements (hess_table1)")
    hq.add_argument("--pilot", choices=["crossover", "ocm", "structural"], action="append", default=None,
                    help="a pilot model to close the loop with (repeatable; default: every one the task defines)")
    hq.add_argument("--variant", default=None, help="a [variants.NAME] of the task (see `simpilot info TASK`)")
    hq.add_argument("--disturbance", choices=DISTURBANCE_KINDS, default=None,
                    help="override the task's disturbance (the OCM always models it by its filter)")

    st = sub.add_parser("study", help="an experiment with people or virtual subjects: fly a subject's runs, or report")
    st_sub = st.add_subparsers(dest="action", required=True, parser_class=_Parser,
                               help="run: fly a subject's runs; import: add runs recorded elsewhere; report: the "
                                    "study's report")
    st_run = st_sub.add_parser("run", help="fly a subject's sequence of the study, from its first unfinished run")
    st_run.add_argument("study", type=file_path, help="a study file (e.g. studies/f14_section4.toml)")
    st_run.add_argument("--subject", required=True, help="the subject's id in the study file (e.g. S01)")
    st_run.add_argument("--input", choices=STICK_INPUTS, default="auto",
                        help="a person's stick (as fly's --input; a virtual subject flies the virtual stick)")
    st_run.add_argument("--unpaced", action="store_true", help="virtual subjects fly as fast as they can")
    st_run.add_argument("--stick", type=file_path, default=None, help="stick file (default: the shipped stick.toml)")
    st_run.add_argument("--display", type=file_path, default=None, help="display file (default: the shipped screen.toml)")
    st_run.add_argument("--folder", type=file_path, default=None,
                        help="the study's folder of tables and logs (default logs/studies/STUDY)")
    st_imp = st_sub.add_parser("import", help="runs recorded elsewhere (as `simpilot import`) as a subject's runs of "
                                              "a condition, on the condition's task")
    st_imp.add_argument("study", type=file_path, help="a study file (e.g. studies/pursuit_imported.toml)")
    st_imp.add_argument("data", type=file_path, nargs="+", help="the runs: CSV or NPZ files, one repetition each")
    st_imp.add_argument("--subject", required=True, help="the subject's id in the study file")
    st_imp.add_argument("--condition", required=True, help="the condition the runs were recorded in")
    st_imp.add_argument("--column", action="append", default=[], metavar="COLUMN=SIGNAL",
                        help="map a column to a signal of the task (as `simpilot import`); repeatable")
    st_imp.add_argument("--time", default=None, metavar="COLUMN", help="the time column (default the task's)")
    st_imp.add_argument("--control-shift", type=int, default=0, metavar="N",
                        help="the control of row k's tick is the file's at row k + N (as `simpilot import`)")
    st_imp.add_argument("--folder", type=file_path, default=None,
                        help="the study's folder of tables and logs (default logs/studies/STUDY)")
    st_rep = st_sub.add_parser("report", help="the study's scores per condition beside the models', the fits, plots")
    st_rep.add_argument("study", type=file_path, help="a study file")
    st_rep.add_argument("--folder", type=file_path, default=None,
                        help="the study's folder of tables and logs (default logs/studies/STUDY)")
    st_rep.add_argument("--out", type=file_path, default=None, help="where the report goes (default FOLDER/report)")

    im = sub.add_parser("import", help="a tracking run recorded elsewhere (CSV / NPZ columns), checked against a task "
                                       "and logged as a run, for fit, compare run and replay")
    im.add_argument("data", type=file_path, help="the run: a CSV file with a header row, or an NPZ of 1-D arrays")
    im.add_argument("--task", type=file_path, required=True,
                    help="the task describing its plant and forcing, with an [import] column map (e.g. "
                         "pursuit_first_order for the layout of Yamagami et al.'s data set)")
    im.add_argument("--column", action="append", default=[], metavar="COLUMN=SIGNAL",
                    help="map a column of the file to a signal of the task (beside or over the task's [import]; "
                         "COLUMN= drops one); repeatable")
    im.add_argument("--time", default=None, metavar="COLUMN", help="the time column (default the task's, else time)")
    im.add_argument("--control-shift", type=int, default=0, metavar="N",
                    help="the control that acted over row k's tick is the file's at row k + N (default 0)")
    im.add_argument("--variant", default=None, help="a [variants.NAME] of the task")
    im.add_argument("--subject", default=None, help="whose run it is (kept in the log)")
    im.add_argument("--out", type=file_path, default=None,
                    help="MCAP output (default logs/<task>-imported-<data>.mcap; a taken name gives NAME-1, ...)")
    im.add_argument("--overwrite", action="store_true", help="replace an existing log of that name")

    rc = sub.add_parser("recover", help="finalise what a killed run's LOG.mcap.partial holds")
    rc.add_argument("log", type=file_path, help="the LOG.mcap.partial a killed run left (recovered as LOG.mcap)")
    return p


def _conflicts(args: argparse.Namespace) -> str | None:
    if args.command in ("run", "fly") and args.no_log:
        given = [opt for opt, on in (("--log", args.log is not None), ("--overwrite", args.overwrite),
                                     ("--log-every", getattr(args, "log_every", 1) != 1),
                                     ("--log-replicas", getattr(args, "log_replicas", None))) if on]
        if given:
            return f"{args.command}: --no-log conflicts with {', '.join(given)}"
    if args.command == "fly" and args.input != "virtual" and (args.virtual_pilot or args.unpaced):
        return f"fly: {'--virtual-pilot' if args.virtual_pilot else '--unpaced'} needs --input virtual"
    if args.command == "replay" and args.save and args.web:
        return "replay: --save conflicts with --web"
    if args.command == "replay" and args.overwrite and not args.save:
        return "replay: --overwrite needs --save"
    if args.command == "replay" and args.bind != "127.0.0.1" and not args.web:
        return "replay: --bind needs --web"
    if args.command == "compare" and (args.name == "run") != (args.log is not None):
        return ("compare: `run` takes the LOG.mcap to draw" if args.name == "run"
                else f"compare: {args.name} takes no log (only `compare run LOG.mcap` does)")
    if args.command in ("montecarlo", "compare") and args.cluster and args.scheduler:
        return f"{args.command}: --cluster conflicts with --scheduler"
    if args.command == "montecarlo" and args.table and args.resume not in (None, args.table, RESUME_LATEST):
        return "montecarlo: --table names another table than --resume (the resumed table is the campaign's)"
    if args.command == "run" and args.log_replicas is not None:
        if args.log_replicas.start >= args.replicas:
            return f"run: --log-replicas starts at replica {args.log_replicas.start}, beyond the {args.replicas} run"
    return None


def _terminated(signum, _frame):
    raise Interrupted(signum)


def _report(message: str) -> int:
    print(f"simpilot: error: {message}", file=sys.stderr)
    return EXIT_ERROR


#: the BLAS thread counts the command line sets to one unless the environment sets them: simpilot's products are
#: small (designs, predictions and the loop: a second thread only adds contention, 1.8x slower on `predict
#: ah1_hover`, up to 10x on a loaded 2-core machine); its batches use processes (`executors`)
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def main(argv: list[str] | None = None) -> int:
    if "numpy" not in sys.modules:  # read when numpy loads its BLAS (in-process callers keep theirs)
        for name in BLAS_THREADS:
            os.environ.setdefault(name, "1")
    parser = _parser()
    try:
        args, extra = parser.parse_known_args(argv)
        if extra:  # named by the command's own parser, whose help lists what it takes
            parser.subparsers.choices[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    except SystemExit as exc:  # --help, --version, a usage error (already printed)
        return exc.code if isinstance(exc.code, int) else EXIT_ERROR
    conflict = _conflicts(args)
    if conflict:
        return _report(conflict)
    previous = signal.signal(signal.SIGTERM, _terminated)  # SIGTERM ends work like Ctrl-C
    try:
        with warnings.catch_warnings():
            if not os.environ.get(DEBUG):  # numpy's overflow warnings: the checks that follow give the message
                warnings.simplefilter("ignore", RuntimeWarning)
            module = MODULES.get(args.command, args.command)
            return importlib.import_module(f"{__package__}.commands.{module}").main(args)
    except SimpilotError as exc:
        return _report(str(exc))
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"simpilot: interrupted ({signal.Signals(signum).name})", file=sys.stderr)
        return 128 + signum
    except BrokenPipeError:  # the reader went away (| head): no message, no traceback at exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_PIPE
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        return _report(f"{where}{exc.strerror or exc}")
    except MemoryError:
        return _report("out of memory: run fewer replicas at once")
    except Exception as exc:  # a bug: one line, the traceback on request
        if os.environ.get(DEBUG):
            raise
        return _report(f"internal error {type(exc).__name__}: {exc} (set {DEBUG}=1 for the traceback; please report it)")
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
