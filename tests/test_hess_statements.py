"""`simpilot.comparisons.hess_statements`: seed 003's statements measured, on all six Table 1 rows with 6 short
runs each. The critical-gain ratios of the unprinted Fig. 1's readings (hess.run_case computes six per row, ~1.5 s
each) are computed here only where a statement uses them: the reading used, for K/s(s-1)."""

import csv

import numpy as np
import pytest

from simpilot.comparisons import hess, hess_statements as hs
from tests.conftest import HESS

pytestmark = pytest.mark.xdist_group("hess_statements")  # one worker builds `statements` once

ISSUE_KEYS = {"K flat", "K/s rise", "K/s Pew", "K/s^2 first-order", "K/s(s-1) lead", "K/s(s-1) inner loops",
              "K/s(s-1) rate loop", "K/s(s-1) real switch", "peripheral hf_phase", "peripheral lf_phase", "peripheral wc",
              "peripheral pm", "peripheral lf_remnant", "peripheral P1", "peripheral K2", "peripheral K_e",
              "crossover regression"}


@pytest.fixture(scope="module")
def statements(tmp_path_factory):
    real = hess.rate_loop_critical_ratio

    def used_reading_only(case, model=None):
        used = model is None or (model.topology == "parallel" and len(model.m[0]) == 2 and model.m[0][-1] == 0)
        return real(case, model) if case.name == "K/s(s-1)" and used else 1.0

    mp = pytest.MonkeyPatch()
    mp.setattr(hess, "rate_loop_critical_ratio", used_reading_only)
    data = tmp_path_factory.mktemp("hs") / "hess_table1.toml"
    data.write_text(HESS.read_text().replace("run_in_s = 10.0", "run_in_s = 5.0"))
    try:
        return hs.evaluate(data, runs_per_case=6)
    finally:
        mp.undo()


def by(statements, key, source):
    return next(s for s in statements if s.key == key and s.source == source)


def test_every_statement_of_the_issue_has_a_row_with_a_stated_threshold(statements):
    keys = {s.key for s in statements}
    assert ISSUE_KEYS <= keys
    for key in ("K flat", "K/s rise", "K/s Pew", "K/s^2 first-order", "crossover regression", "peripheral wc"):
        assert {s.source for s in statements if s.key == key} == {"model", "real switch"}, key
    for s in statements:
        assert "holds if" in s.test and s.where and s.measured
        assert s.holds == (s.cause == ""), (s.key, s.source, s.cause)


def test_K_remnant_slope_measured_matches_the_model_and_is_not_flat(statements):
    """Eq. 5's prediction of the shape is met by the real switch within its CI; neither is flat (|n| <= 0.4)."""
    r = by(statements, "K flat", "real switch")
    m, h = (float(x) for x in r.measured.split("n = ")[1].split(" (")[0].replace("[±", "").replace("]", "").split())
    n_model = float(r.measured.rsplit("n = ", 1)[1])
    assert abs(m - n_model) <= h
    assert m > 0 and not r.holds
    assert not by(statements, "K flat", "model").holds
    assert "1/T_3" in by(statements, "K flat", "model").cause


def test_crossover_falls_with_order_from_k_1_as_measured(statements):
    """K/s > K/s^2 > K/s(s^2+1.414s+1) in the model and beyond the CIs of the real switch; the K row (k = 0) sits
    below K/s, which the cause pins on the element gain the seed does not give."""
    for source in ("model", "real switch"):
        s = by(statements, "crossover regression", source)
        values = {}
        for part in s.measured.replace(" rad/s", "").split("; not flown")[0].split(", "):
            name, *rest = part.split(" ")
            values[name] = float(rest[-1] if source == "model" else rest[0])
        assert values["K/s"] > values["K/s^2"] > values["K/s(s^2+1.414s+1)"], values
        assert not s.holds and "K/s (" in s.cause and "not below K (" in s.cause
    assert "K >" in by(statements, "crossover regression", "model").cause


def test_model_reproduces_the_seeds_peripheral_directions_and_lead(statements):
    for key in ("hf_phase", "lf_phase", "wc", "pm", "lf_remnant"):
        assert by(statements, f"peripheral {key}", "model").holds, key
    assert by(statements, "peripheral P1", "model").holds and by(statements, "peripheral K_e", "model").holds
    for key in ("K/s^2 lead", "K/s^2 inner loops", "K/s(s-1) lead", "K/s(s-1) inner loops"):
        assert by(statements, key, "model").holds, key
    assert by(statements, "K/s^2 first-order", "model").holds and by(statements, "K/s rise", "model").holds
    # no K_edot stabilises the error-rate loop of K/s(s-1): the seed's K_edot rule cannot hold there
    rate = by(statements, "K/s(s-1) rate loop", "model")
    assert rate.measured.startswith("none") and not rate.holds and "Y_f + Y_m" in rate.cause


def test_shape_fits_tell_flat_pew_and_first_order_apart():
    w = np.logspace(np.log10(0.15), 1, 30)
    pew = hs.PEW_LEVEL_DB - 8 * np.log10(w)
    first = -10 * np.log10(1 + (w / 2.0) ** 2)
    assert hs.loglog_slope(w, pew) == pytest.approx(-0.8)
    assert hs.loglog_slope(w, np.zeros_like(w)) == pytest.approx(0.0)
    e = hs.shape_errors(w, pew)
    assert e["pew"] < 1e-9 and e["pew_level_db"] == pytest.approx(hs.PEW_LEVEL_DB)
    e = hs.shape_errors(w, first)
    assert e["first-order"] < 0.05 < e["pew"] and e["w_b"] == pytest.approx(2.0, rel=0.02)
    assert hs.db_per_decade(w, 20 * np.log10(w)) == pytest.approx(20.0)


def test_write_outputs_one_row_per_statement(statements, tmp_path):
    md, path = hs.write_outputs(statements, tmp_path)
    rows = [line for line in md.read_text().splitlines() if line.startswith("| ") and not line.startswith("| statement")]
    assert len(rows) == len(statements)
    assert all(line.count(" | ") >= 6 for line in rows)
    table = list(csv.DictReader(open(path)))
    assert [r["key"] for r in table] == [s.key for s in statements]
    assert {r["holds"] for r in table} == {"True", "False"}
