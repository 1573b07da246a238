"""Progress lines: shown on a terminal for work longer than the delay, never otherwise."""

import time

from simpilot import progress


def test_progress_only_on_a_terminal(capsys, monkeypatch):
    monkeypatch.setattr(progress, "DELAY_S", 0.0)
    for shown in (False, True):
        monkeypatch.setattr(progress, "enabled", lambda shown=shown: shown)
        with progress.bar(10.0, "run", unit="s sim") as line:
            update = progress.run_ticks(line, 0.01)
            update(500, None)
            update(1000, None)
        with progress.stage("designing"):
            time.sleep(0.3)
        err = capsys.readouterr().err
        assert ("run:" in err and "designing ... 0 s" in err) if shown else err == ""
