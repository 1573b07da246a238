"""Reference outputs of simpilot's commands, for the no-change test (tests/test_reference.py), and the
tolerances another machine is held to.

Every case runs a command through `simpilot.cli.main` and reads what it printed and, for runs,
the MCAP log it wrote (`read_log`), so the same code records the reference and checks it. The
stored files in tests/data/reference/ go back to commit 7b5dc83, before the block framework; the OCM
runs and printed predictions were re-recorded when the OCM's noise fixed point got its secant solver
(issue 10), the structural pilot its switching prediction, and the F-14 crossover run when its elevation
channel came to be adapted by McRuer's rules (issue 14). Issue 25 re-recorded every case, after checking
that the code reproduced the previous files within the tolerances below, so that each file names the
platform it was made on (its ``platform``: CPU, BLAS kernel, numpy's SIMD, versions).

**Tolerances** (`Tolerance`). Another CPU, BLAS kernel or numpy/scipy version regroups the arithmetic,
so a stored number is reproduced only to the rounding the computation amplifies, and a design found
iteratively only to its own stopping tolerance. For a run of N ticks, every logged signal s must satisfy

    |s - s_ref| <= peak|s_ref| * (N * eps * kappa + tau)

* eps * kappa: each tick's products round the loop's state by about eps of its size, and the loop carries
  that error forward: after j ticks its size is at most ||M^j|| times, M the run's exact discrete loop
  (`closed_loop.discrete_loop`), balanced (`scipy.linalg.matrix_balance`) so that the states' units drop
  out. kappa = max_{j<N} ||M^j||_F, over every switch position of a structural pilot (each position's
  loop carries the rounding while it is held); N of these errors add. The writer computes kappa with the
  reference (``tolerance`` in its file: a property of the loop, which the reference fixes too).
* tau, the design's own precision (`DESIGN_TOLERANCE`): the OCM's noise fixed point stops when no log
  intensity changes by `FIXED_POINT_TOL`, so a platform whose rounding takes another path ends elsewhere
  within it; the intensities, the gains they give and the loop's signals then move by less (measured
  here: 3e-8 in the intensities, 5e-9 of the signals' peaks, from another BLAS kernel). The other pilots'
  designs are found by root finding, bisection on stability flags and bounded minimisation, which give
  their result to sqrt(eps) of the arithmetic at worst (Brent's bound on a minimiser).

The designed parameters are held to tau + sqrt(eps) relative (the OCM's iteration count is left out: a
platform may need one more or fewer). A printed number may also differ by one unit in its last printed
digit (two values within the tolerance can round either side of a boundary; with at least 3
significant digits counted, as every print has).
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import platform
import re
import sys
import tempfile
from dataclasses import dataclass
from decimal import Decimal
from pathlib import Path

import numpy as np
import scipy
import scipy.linalg
from threadpoolctl import threadpool_info

from simpilot.cli import main
from simpilot.closed_loop import discrete_loop
from simpilot.pilots.ocm.solver import FIXED_POINT_TOL
from simpilot.sinks.mcap_log import read_log
from simpilot.task import load_task

ROOT = Path(__file__).resolve().parents[1]
F14 = ROOT / "tasks" / "f14_tracking.toml"
SMALL = ROOT / "tasks" / "lab_ks_tracking.toml"
STORE = ROOT / "tests" / "data" / "reference"
#: logged signals are stored every DECIMATE-th tick
DECIMATE = 3
EPS = float(np.finfo(float).eps)
#: how precisely each pilot's design is determined, relative (module docstring)
DESIGN_TOLERANCE = {"ocm": FIXED_POINT_TOL, "crossover": EPS**0.5, "structural": EPS**0.5, "none": 0.0}
#: designed parameters that count iterations, not results
UNCOMPARED = ("iterations",)

#: the F-14 runs fly the pipper intensity they were recorded with (1, the former default)
UNIT = ["--variant", "unit_intensity"]
#: name -> (task, pilot, disturbance, seed, replicas, duration s, extra arguments)
RUNS = {
    "f14_crossover_sines": (F14, "crossover", "sum_of_sines", 11, 2, 22.0, UNIT),
    "f14_ocm_noise": (F14, "ocm", "filtered_noise", 12, 2, 22.0, UNIT),
    "f14_ocm_sines": (F14, "ocm", "sum_of_sines", 13, 2, 22.0, UNIT),
    "f14_structural_sines": (F14, "structural", "sum_of_sines", 14, 2, 22.0, UNIT),
    "f14_none_noise": (F14, "none", "filtered_noise", 15, 1, 21.0, UNIT),
    "small_structural_noise": (SMALL, "structural", "filtered_noise", 16, 2, 8.0, []),
    "small_ocm_sines": (SMALL, "ocm", "sum_of_sines", 17, 2, 8.0, []),
}
#: name -> command-line arguments
PRINTS = {
    "predict_ocm": ["predict", F14, "--all", *UNIT],
    "predict_ocm_baseline": ["predict", F14, "--all"],
    "predict_ocm_motion": ["predict", F14, "--variant", "motion"],
    "predict_ocm_visual_resolution": ["predict", F14, "--variant", "visual_resolution"],
    "predict_structural": ["predict", F14, "--pilot", "structural"],
    "predict_small_ocm": ["predict", SMALL, "--all"],
    "montecarlo_small": ["montecarlo", SMALL, "--pilot", "ocm", "--pilot", "structural", "--replicas", "8",
                         "--chunks", "1", "--run-in", "10", "--window", "10"],
    "montecarlo_small_chunks": ["montecarlo", SMALL, "--pilot", "ocm", "--replicas", "6", "--chunks", "2",
                                "--run-in", "6", "--window", "4", "--disturbance", "sum_of_sines"],
}
#: exit codes other than 0: the structural pilot's real switch errs above its averaged prediction on
#: the control (its "NO" is in the recorded print), so that Monte Carlo exits 1; 6 replicas of 4 s leave the
#: other undecided (exit 3)
EXIT = {"montecarlo_small": 1, "montecarlo_small_chunks": 3}
#: numbers with a decimal point or exponent (the printed values), and the replicas an undecided check needs
#: ("~2,868"), not bare integers like "95%"
NUMBER = re.compile(r"[-+]?\d+\.\d*(?:e[-+]?\d+)?|[-+]?\d+e[-+]?\d+|(?<=~)\d[\d,]*")
#: printed lines whose numbers are timings, or sizes of a log in a temporary folder
TIMED = ("wall", "solved in", "designed in", "log: ")


def capture(args: list) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = main([str(a) for a in args])
    return code, out.getvalue()


def printed_numbers(text: str) -> dict[str, list[str]]:
    """Printed numbers keyed by the words of their line (timings left out)."""
    out = {}
    for line in text.splitlines():
        if any(t in line for t in TIMED):
            continue
        numbers = NUMBER.findall(line)
        if numbers:
            key = " ".join(NUMBER.sub("#", line).split())
            out.setdefault(key, []).extend(numbers)
    return out


def platform_record() -> dict:
    """The machine and numerical stack a reference was made on."""
    cpu = platform.processor()
    with contextlib.suppress(OSError):
        cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                    if line.startswith(("model name", "Model"))), cpu)
    from numpy._core._multiarray_umath import __cpu_features__ as features  # noqa: PLC0415 (numpy >= 2)

    return {"machine": platform.machine(), "cpu": cpu, "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__,
            "numpy_simd": sorted(k for k, on in features.items() if on and k.startswith(("AVX", "SSE", "FMA",
                                                                                           "ASIMD", "NEON", "X86"))),
            "blas": [{k: lib.get(k) for k in ("internal_api", "version", "architecture")}
                     for lib in threadpool_info() if lib.get("user_api") == "blas"]}


def run_case(name: str, folder: Path) -> tuple[dict[str, np.ndarray], dict[str, list[str]], dict]:
    task, pilot, disturbance, seed, replicas, duration, extra = RUNS[name]
    log = folder / f"{name}.mcap"
    code, text = capture(["run", task, "--pilot", pilot, "--disturbance", disturbance, "--seed", seed,
                          "--replicas", replicas, "--duration", duration, "--log", log, *extra])
    assert code == 0, text
    got = read_log(log)
    signals = {k: v[:, ::DECIMATE].copy() for k, v in got.signals.items()}
    params = json.loads(got.metadata.get("pilot_parameters", "{}"))
    return signals, printed_numbers(text), params


# ---- the tolerances ----

def loop_growth(M: np.ndarray, n_ticks: int) -> float:
    """max_{j<n_ticks} ||M^j||_F of M balanced (its states' units dropped out); at least 1."""
    if not M.size:
        return 1.0
    B = scipy.linalg.matrix_balance(M, permute=False)[0]
    P, growth = np.eye(B.shape[0]), 1.0
    for _ in range(n_ticks):
        P = B @ P
        growth = max(growth, float(np.sqrt(np.einsum("ij,ij->", P, P))))
    return growth


def run_growth(name: str) -> tuple[float, int]:
    """(kappa, N) of a run case: its exact discrete loop's growth over its N ticks, over a structural pilot's
    switch positions."""
    task_path, pilot_name, disturbance, _seed, _n, duration, extra = RUNS[name]
    task = load_task(task_path, disturbance, extra[1] if extra else None)
    pilot = task.make_pilot(pilot_name)
    if callable(getattr(pilot, "discrete_system", None)):
        systems = [pilot.discrete_system()]
    elif hasattr(pilot, "axes"):
        systems = [pilot.frozen_system(p) for p in itertools.product((0, 1), repeat=len(pilot.axes))]
    else:
        systems = [pilot.frozen_system(p) for p in (0, 1)]
    n_ticks = int(round(duration / task.dt_s))
    return max(loop_growth(discrete_loop(task.plant, pilot.displays, s, task.dt_s).M, n_ticks)
               for s in systems), n_ticks


@dataclass(frozen=True)
class Tolerance:
    """How far a case on this machine may lie from its reference (module docstring)."""

    signal_rtol: float  # of each signal's peak
    design_rtol: float  # of the designed parameters and the printed numbers

    @classmethod
    def of_run(cls, name: str, stored: dict) -> "Tolerance":
        """From the loop's growth the reference file holds (`write`)."""
        kappa, n_ticks = stored["kappa"], stored["ticks"]
        tau = DESIGN_TOLERANCE[RUNS[name][1]]
        return cls(n_ticks * EPS * kappa + tau, tau + EPS**0.5)

    @classmethod
    def of_print(cls, name: str) -> "Tolerance":
        args = [str(a) for a in PRINTS[name]]
        pilots = [args[i + 1] for i, a in enumerate(args) if a == "--pilot"] or ["ocm"]
        tau = max(DESIGN_TOLERANCE[p] for p in pilots)
        return cls(0.0, tau + EPS**0.5)


def last_digit_unit(text: str) -> Decimal:
    """One unit in the last digit printed (``0.01425`` -> 1e-5, ``2.3e-05`` -> 1e-6)."""
    exponent = Decimal(text.lstrip("+").replace(",", "")).as_tuple().exponent
    return Decimal(1).scaleb(exponent)


def numbers_agree(got: str, ref: str, rtol: float) -> bool:
    """Two printed numbers within `rtol` of each other, or one unit in the last printed digit apart (at least 3
    significant digits counted: %g drops trailing zeros)."""
    got, ref = got.replace(",", ""), ref.replace(",", "")
    a, b = Decimal(got.lstrip("+")), Decimal(ref.lstrip("+"))
    if a == b:
        return True
    unit = min(last_digit_unit(got), last_digit_unit(ref))
    biggest = max(abs(a), abs(b))
    if biggest:
        unit = min(unit, Decimal(1).scaleb(biggest.adjusted() - 2))
    return abs(a - b) <= unit + Decimal(rtol) * abs(b)


def write(names: list[str]) -> None:
    """Record the cases `names` (all when empty)."""
    STORE.mkdir(parents=True, exist_ok=True)
    made_on = platform_record()
    with tempfile.TemporaryDirectory() as tmp:
        for name in [n for n in RUNS if not names or n in names]:
            signals, numbers, params = run_case(name, Path(tmp))
            kappa, ticks = run_growth(name)
            np.savez_compressed(STORE / f"{name}.npz", **signals)
            (STORE / f"{name}.json").write_text(json.dumps({"printed": numbers, "pilot_parameters": params,
                                                            "tolerance": {"kappa": kappa, "ticks": ticks},
                                                            "platform": made_on}, indent=1, sort_keys=True) + "\n")
            print(name, file=sys.stderr)
    for name, args in PRINTS.items():
        if names and name not in names:
            continue
        code, text = capture(args)
        assert code == EXIT.get(name, 0), text
        (STORE / f"{name}.json").write_text(json.dumps({"printed": printed_numbers(text), "platform": made_on},
                                                       indent=1) + "\n")
        print(name, file=sys.stderr)


if __name__ == "__main__":
    write(sys.argv[1:])
