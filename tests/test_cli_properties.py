"""Generated option combinations thrown at the command line: every one either runs (exit 0, or 1 for a
Monte Carlo that disagrees) or gives one line on stderr and exit 2; never a traceback, never a log
left behind by a refused run."""

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from simpilot.cli import main
from tests.conftest import SMALL

NUMBERS = st.one_of(st.sampled_from(["0", "-1", "nan", "inf", "-inf", "1e400", "abc", "", "3:1", "0x10", "1_0"]),
                    st.integers(-5, 40).map(str), st.floats(-10, 40, allow_nan=False).map(lambda x: f"{x:.3g}"))
OPTIONS = {
    "run": {"--pilot": st.sampled_from(["none", "crossover", "ocm", "nope"]), "--duration": NUMBERS,
            "--seed": NUMBERS, "--replicas": NUMBERS, "--disturbance": st.sampled_from(["sum_of_sines", "x"]),
            "--log": st.sampled_from(["r.mcap", "", "logs", "r.mcap.partial", str(SMALL), "a/b/c.mcap"]),
            "--log-every": NUMBERS, "--log-replicas": st.sampled_from(["0:1", "1:3", "3:1", "0", "-1:2", "x", "2:"]),
            "--no-log": None, "--overwrite": None},
    "montecarlo": {"--pilot": st.sampled_from(["none", "crossover", "nope"]), "--replicas": NUMBERS,
                   "--seed": NUMBERS, "--run-in": NUMBERS, "--window": NUMBERS, "--tolerance": NUMBERS,
                   "--chunks": st.sampled_from(["0", "1", "-2", "x", "2000"])},
}


@st.composite
def command_lines(draw):
    command = draw(st.sampled_from(sorted(OPTIONS)))
    chosen = draw(st.lists(st.sampled_from(sorted(OPTIONS[command])), unique=True, max_size=5))
    argv = [command, str(SMALL)]
    for option in chosen:
        argv.append(option)
        if OPTIONS[command][option] is not None:
            argv.append(draw(OPTIONS[command][option]))
    # keep whatever runs short: a few seconds past the 5 s run-in, a few replicas
    if command == "run" and "--duration" not in chosen:
        argv += ["--duration", "5.5"]
    if command == "montecarlo":
        argv += [] if "--window" in chosen else ["--window", "0.5"]
        argv += [] if "--replicas" in chosen else ["--replicas", "3"]
    return argv


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(argv=command_lines())
def test_any_option_combination_gives_a_clear_answer(capsys, tmp_path_factory, monkeypatch, argv):
    folder = tmp_path_factory.mktemp("cli")
    monkeypatch.chdir(folder)
    code = main(argv)
    out, err = capsys.readouterr()
    assert "Traceback" not in err and "internal error" not in err, (argv, err)
    if code in (0, 1, 3):
        assert "error" not in err and ("Monte Carlo" in out if argv[0] == "montecarlo" else "RMS scores" in out)
        return
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("simpilot: error:"), (argv, err)
    assert not any(p.name.endswith(".partial") for p in folder.rglob("*")), argv
    assert list(folder.rglob("*.mcap")) == [], argv
