"""The README's Tour as `tests.tour` reads it (CI runs every line; this checks the reading): every line is a
simpilot, benchmark or Rerun command, the ones needing a display are named with the reason, and every quoted
output names the command that prints it."""

from tests.tour import QUOTED, README, SMALLER, smaller, tour_lines


def test_the_tour_is_read_line_by_line():
    lines = tour_lines(README.read_text())
    assert len(lines) > 40
    for line in lines:
        assert ".venv/bin/" in line.command, line
    shown = [line.command for line in lines if line.display]
    assert any("simpilot fly tasks/f14_tracking.toml" in c for c in shown) and any("--rerun" in c for c in shown)
    assert not any("SDL_VIDEODRIVER=dummy" in c for c in shown)  # the dummy driver needs no display
    assert [line.expected for line in lines if "recover" in line.command or "timeout -s KILL" in line.command] == [137, 0]


def test_smaller_sizes_leave_a_line_as_it_is_meant():
    assert smaller(".venv/bin/simpilot run tasks/f14_tracking.toml --pilot none --realtime").endswith(
        " ".join(SMALLER["--realtime"]))
    killed = "timeout -s KILL 6 .venv/bin/simpilot run tasks/f14_tracking.toml --realtime --log logs/killed.mcap"
    assert smaller(killed) == killed  # its length is what it shows
    assert smaller(".venv/bin/python benchmarks/loop.py && .venv/bin/python benchmarks/ocm.py").count("--duration") == 2


def test_every_quoted_output_names_its_command():
    quoted = list(QUOTED.finditer(README.read_text()))
    assert len(quoted) >= 3 and all(m.group("command").startswith(".venv/bin/simpilot ") for m in quoted)
