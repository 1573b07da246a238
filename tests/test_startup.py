"""Start-up: parsing a command imports nothing heavy, and the command line's names are the registries' own."""

import os
import subprocess
import sys

from simpilot import catalogue, design_cache
from simpilot.comparisons import COMPARISONS
from simpilot.disturbances import make_disturbance
from simpilot.pilots import PILOTS
from simpilot.task import load_task
from tests.conftest import ROOT, SMALL

#: what `import simpilot.cli` (and so `simpilot --help`) must not load
PARSER_DENIED = ("numpy", "scipy", "dask", "distributed", "pygame", "rerun", "matplotlib", "jsbsim", "mcap", "tqdm",
                 "pandas")
#: what an unlogged run of a linear task with the crossover pilot must not load: the structural prediction's, the
#: statistics' and the variance decomposition's scipy modules, the viewers, the person's window, the cluster, the
#: log's libraries, JSBSim and the other pilots
RUN_DENIED = ("scipy.signal", "scipy.stats", "scipy.interpolate", "scipy.integrate", "dask", "distributed", "pygame",
              "rerun", "matplotlib", "mcap", "google.protobuf", "jsbsim", "simpilot.pilots.ocm",
              "simpilot.pilots.structural")
#: what a structural prediction (and so `simpilot run` with that pilot, `hq`, `compare hess`) must not load
STRUCTURAL_DENIED = ("scipy.signal", "scipy.stats", "scipy.interpolate", "scipy.integrate", "simpilot.comparisons")


def loaded(code: str, names, *then: tuple[str, tuple]) -> list[str] | list[list[str]]:
    """The `names` in sys.modules after `code` runs in a fresh process; with `then`, (code, names) run after it in
    the same process, one such list each."""
    steps = ((code, names),) + then
    probe = "import sys; " + "; ".join(f"{c}; print('loaded:', *(n for n in {tuple(n)!r} if n in sys.modules))"
                                       for c, n in steps)
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, text=True,
                         env=os.environ | {"PYTHONPATH": str(ROOT)}).stdout
    found = [line.split()[1:] for line in out.splitlines() if line.startswith("loaded:")]
    return found if then else found[0]


def test_the_parser_imports_nothing_heavy():
    assert loaded("import simpilot.cli", PARSER_DENIED) == []


def test_a_run_imports_only_what_it_uses():
    code = ("from simpilot.cli import main; "
            "assert main(['run', 'tasks/lab_ks_tracking.toml', '--duration', '1', '--no-log']) == 0")
    structural = "assert main(['predict', 'tasks/lab_ks_tracking.toml', '--pilot', 'structural']) == 0"
    assert loaded(f"import os; os.chdir({str(ROOT)!r}); {code}", RUN_DENIED,
                  (structural, STRUCTURAL_DENIED)) == [[], []]


def test_a_run_whose_designs_are_kept_imports_no_optimiser(tmp_path):
    """The second run of a task finds its sines and its adapted crossover pilot in the design cache, and so does
    not import scipy.optimize (nor scipy.special, which only a confidence interval needs); the first one does."""
    code = (f"import os; os.chdir({str(ROOT)!r}); os.environ[{design_cache.CACHE_ENV!r}] = {str(tmp_path)!r}; "
            "from simpilot.cli import main; "
            "assert main(['run', 'tasks/f14_tracking.toml', '--duration', '1', '--no-log']) == 0")
    names = ("scipy.optimize", "scipy.special")
    assert loaded(code, names) == ["scipy.optimize", "scipy.special"]
    assert sorted(p.parent.name for p in tmp_path.rglob("*.json")) == ["crossover", "sines"]
    assert loaded(code, names) == []


def test_the_catalogue_names_what_the_registries_hold():
    assert set(catalogue.PILOT_KINDS) == set(PILOTS)
    assert set(catalogue.COMPARISON_HELP) == set(COMPARISONS) | {"run"}  # `compare run LOG` is the command's own


def test_every_catalogued_disturbance_is_made():
    task = load_task(SMALL)
    kinds = {type(make_disturbance(kind, task.shaping_filter, task.sines, task.dt_s)).__name__
             for kind in catalogue.DISTURBANCE_KINDS}
    assert kinds == {"SumOfSines", "FilteredNoise"}
