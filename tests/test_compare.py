"""`simpilot compare f14-sensitivity`: files written, and the trends seed 000 Sec. 4 describes."""

import csv

from simpilot.cli import main
from tests.conftest import TASK


def test_f14_sensitivity_writes_plots_and_tables(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "f14-sensitivity", "--task", str(TASK), "--out", str(out)]) == 0
    for name in ("attention.png", "observation_noise.png", "motor_noise.png", "delay.png",
                 "f14_sensitivity.md", "f14_sensitivity.csv"):
        assert (out / name).stat().st_size > 0
    rows = list(csv.DictReader(open(out / "f14_sensitivity.csv")))
    by = {}
    for r in rows:
        by.setdefault((r["study"], r["series"]), []).append((float(r["x"]), {k: float(r[k]) for k in r if k not in ("study", "series", "x")}))
    los = lambda study, series: [s["los_deg"] for _, s in sorted(by[(study, series)], key=lambda p: p[0])]  # noqa: E731
    # more observation noise or more delay: larger LOS error (Figs 4.2, 4.4)
    assert all(b > a for a, b in zip(los("observation_noise", "visual"), los("observation_noise", "visual")[1:]))
    assert all(b > a for a, b in zip(los("delay", "baseline"), los("delay", "baseline")[1:]))
    # motion cues never hurt, and help little with the disturbance on the reticle (Fig 4.5)
    for v, mo in zip(los("observation_noise", "visual"), los("observation_noise", "visual+motion")):
        assert mo <= v * (1 + 1e-9) and mo > 0.9 * v
    # finer thresholds cut the azimuth error most (Fig 4.6)
    vis = dict(by[("observation_noise", "visual")])[-20.0]
    res = dict(by[("observation_noise", "visual resolution 0.05 deg")])[-20.0]
    assert res["lambda_deg"] / vis["lambda_deg"] < res["mu_error_deg"] / vis["mu_error_deg"] < 1
    # attention: the optimum is no worse than any swept split (Fig 4.1)
    optimum = next(r for r in rows if r["study"] == "attention_optimum")
    assert float(optimum["los_deg"]) <= min(los("attention", "baseline")) * 1.01


def test_hess_comparison_writes_bode_plots_and_table(tmp_path):
    """The real command on a smaller case: two Table 1 rows (K/s, and K/s(s-1), whose element gain is
    found automatically and whose error-rate loop no gain stabilises), 2 runs of a 20.48 s window."""
    import re

    text = (TASK.parent / "hess_table1.toml").read_text()
    head, *cases = re.split(r"(?m)^\[\[cases\]\]\n", text)
    keep = [c for c in cases if c.startswith('name = "K/s"\n') or c.startswith('name = "K/s(s-1)"\n')]
    assert len(keep) == 2
    experiment = cases[-1][cases[-1].index("# The simulated experiment"):]
    short = head + "".join("[[cases]]\n" + c for c in keep) + experiment
    short = short.replace("period_s = 40.96", "period_s = 20.48").replace("runs_per_case = 8", "runs_per_case = 2")
    data = tmp_path / "hess_table1.toml"
    data.write_text(short)
    out = tmp_path / "hess"
    assert main(["compare", "hess", "--task", str(data), "--out", str(out)]) == 0
    md = (out / "hess.md").read_text().splitlines()
    ks = next(line for line in md if line.startswith("| K/s |")).split(" | ")
    unstable = next(line for line in md if line.startswith("| K/s(s-1) |")).split(" | ")
    # critical K_edot / Table K_edot under the reading used (seed 003's K_edot sits at the stability limit),
    # and the gain centring the error loop of K/s(s-1) in its stable range 1.07 < K < 1.46
    assert ks[4] == "0.968" and ks[1] == "1"
    assert unstable[4] == "none" and unstable[1] == "1.25" and unstable[5].count("none") == 5
    assert sorted(p.name for p in out.glob("hess_*.png")) == ["hess_K_s.png", "hess_K_s_s_1.png"]
    rows = list(csv.DictReader(open(out / "hess.csv")))
    assert {r["case"] for r in rows} == {"K/s", "K/s(s-1)"}
    assert sum(r["quantity"] == "describing_function" for r in rows) == 2 * 12  # the 12 forcing harmonics
    assert {r["quantity"] for r in rows} == {"describing_function", "remnant_error_injected"}
