"""Proof of no change: the same seed gives the same logged signals, printed scores, designed parameters and
predictions as the references in tests/data/reference/ (tests/reference.py, which goes back to commit 7b5dc83,
before the block framework), to the tolerances another machine's arithmetic allows (`reference.Tolerance`:
the rounding the run's loop amplifies, plus the design's own precision)."""

import json

import numpy as np
import pytest

from tests.reference import (EXIT, PRINTS, RUNS, STORE, UNCOMPARED, Tolerance, capture, numbers_agree,
                             printed_numbers, run_case)


def made_on(ref: dict) -> str:
    p = ref.get("platform", {})
    return f"(reference made on {p.get('cpu')}, numpy {p.get('numpy')}, scipy {p.get('scipy')})"


def same_numbers(got: dict[str, list[str]], ref: dict[str, list[str]], rtol: float, where: str) -> None:
    for key, numbers in ref.items():
        assert key in got, f"line {key!r} is no longer printed"
        assert len(got[key]) == len(numbers), (key, got[key], numbers)
        for a, b in zip(got[key], numbers):
            assert numbers_agree(a, b, rtol), (key, a, b, where)


def same_values(got, ref, rtol: float, where="") -> None:
    if isinstance(ref, dict):
        assert set(got) == set(ref), where
        for k in ref:
            if k not in UNCOMPARED:
                same_values(got[k], ref[k], rtol, f"{where}.{k}")
    elif isinstance(ref, list):
        assert len(got) == len(ref), where
        for i, (a, b) in enumerate(zip(got, ref)):
            same_values(a, b, rtol, f"{where}[{i}]")
    elif isinstance(ref, (int, float)) and not isinstance(ref, bool):
        assert got == pytest.approx(ref, rel=rtol, abs=1e-300), where
    else:
        assert got == ref, where


@pytest.mark.parametrize("name", RUNS)
def test_run_is_unchanged(name, tmp_path):
    signals, printed, params = run_case(name, tmp_path)
    stored = np.load(STORE / f"{name}.npz")
    ref = json.loads((STORE / f"{name}.json").read_text())
    tol = Tolerance.of_run(name, ref["tolerance"])
    assert stored.files
    for signal in stored.files:
        expected = stored[signal]
        assert signals[signal].shape == expected.shape, signal
        peak = np.max(np.abs(expected))
        np.testing.assert_allclose(signals[signal], expected, rtol=0, atol=tol.signal_rtol * peak,
                                   err_msg=f"{signal} {made_on(ref)}")
    same_numbers(printed, ref["printed"], tol.design_rtol, made_on(ref))
    if ref["pilot_parameters"]:
        same_values(params, ref["pilot_parameters"], tol.design_rtol)


@pytest.mark.parametrize("name", PRINTS)
def test_printed_predictions_are_unchanged(name):
    code, text = capture(PRINTS[name])
    assert code == EXIT.get(name, 0), text
    ref = json.loads((STORE / f"{name}.json").read_text())
    same_numbers(printed_numbers(text), ref["printed"], Tolerance.of_print(name).design_rtol, made_on(ref))


@pytest.mark.parametrize("got,ref,agree", [("0.01425", "0.01426", True), ("0.01425", "0.01427", False),
                                           ("0.1", "0.1001", True), ("0.1", "0.2", False), ("+0.00%", "-0.00%", True),
                                           ("2.301e-05", "2.302e-05", True), ("2.3e-05", "2.4e-05", False)])
def test_printed_numbers_agree_to_their_last_digit(got, ref, agree):
    assert numbers_agree(got.rstrip("%"), ref.rstrip("%"), 1e-9) is agree
