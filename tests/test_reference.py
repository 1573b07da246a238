"""Proof of no change: the same seed gives the same logged signals, printed scores and predictions as
commit 7b5dc83 (before the block framework), stored in tests/data/reference/ by tests/reference.py.

Signals agree to 1e-12 of each signal's peak (the arithmetic is regrouped, e.g. fused products, so
a signal passing through zero cannot be held to a relative bound there); printed numbers are the same
strings, or agree to 1e-12 where they are printed in full (Python's repr, 16-17 digits)."""

import json

import numpy as np
import pytest

from tests.reference import EXIT, PRINTS, RUNS, STORE, capture, printed_numbers, run_case


def same_numbers(got: dict[str, list[str]], ref: dict[str, list[str]]) -> None:
    for key, numbers in ref.items():
        assert key in got, f"line {key!r} is no longer printed"
        assert len(got[key]) == len(numbers), (key, got[key], numbers)
        for a, b in zip(got[key], numbers):
            in_full = len(b.lstrip("-").split("e")[0].replace(".", "").lstrip("0")) >= 15
            assert a == b or (in_full and abs(float(a) - float(b)) <= 1e-12 * abs(float(b))), (key, a, b)


def same_values(got, ref, where="") -> None:
    if isinstance(ref, dict):
        assert set(got) == set(ref), where
        for k in ref:
            same_values(got[k], ref[k], f"{where}.{k}")
    elif isinstance(ref, (int, float)) and not isinstance(ref, bool):
        assert got == pytest.approx(ref, rel=1e-12, abs=1e-300), where
    else:
        assert got == ref, where


@pytest.mark.parametrize("name", RUNS)
def test_run_is_unchanged(name, tmp_path):
    signals, printed, params = run_case(name, tmp_path)
    stored = np.load(STORE / f"{name}.npz")
    ref = json.loads((STORE / f"{name}.json").read_text())
    assert stored.files
    for signal in stored.files:
        expected = stored[signal]
        assert signals[signal].shape == expected.shape, signal
        peak = np.max(np.abs(expected))
        np.testing.assert_allclose(signals[signal], expected, rtol=0, atol=1e-12 * peak, err_msg=signal)
    same_numbers(printed, ref["printed"])
    if ref["pilot_parameters"]:  # the structural pilot's designed parameters
        same_values(params, ref["pilot_parameters"])


@pytest.mark.parametrize("name", PRINTS)
def test_printed_predictions_are_unchanged(name):
    code, text = capture(PRINTS[name])
    assert code == EXIT.get(name, 0), text
    same_numbers(printed_numbers(text), json.loads((STORE / f"{name}.json").read_text())["printed"])
