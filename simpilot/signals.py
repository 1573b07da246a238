"""Every signal of a run by name: the blocks' outputs, the controls, and the task's derived signals.

Sources are the vehicle's outputs, the disturbance's outputs and the controls. A task adds derived
signals, each either a linear combination s = sum_i c_i x_i or a root sum of squares
s = sqrt(sum_i x_i^2) of signals declared before it (seed 000 Sec. 4: mu error = mu - pipper,
sigma_LOS = sqrt(sigma_mu^2 + sigma_lambda^2)).

* `SignalMap.plan(names)` compiles what one tick needs to produce the named signals from the
  blocks' outputs (`Plan.evaluate`); only what the names depend on is computed. A plan of linear
  signals is also a matrix over those outputs (`Plan.linear_map`, for a fused run).
* `SignalMap.linear_terms(name)` expands a linear signal over the sources, for the design plant.
* `SignalMap.mean_squares(ms)` carries predicted mean squares to the root sums of squares, exactly:
  E[s^2] = sum_i E[x_i^2].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .errors import ConfigError

SOURCES = ("vehicle", "disturbance", "control")


@dataclass(frozen=True)
class Signal:
    """A named quantity with its unit and a one-line description."""

    name: str
    unit: str
    description: str = ""


@dataclass(frozen=True)
class Derived:
    """s = sum_i c_i x_i over `terms` ((name, c_i), ...), or s = sqrt(sum_i x_i^2) over the term
    names when `root_sum_square`."""

    signal: Signal
    terms: tuple[tuple[str, float], ...]
    root_sum_square: bool = False


def refuse_repeats(names: Sequence[str], what: str) -> None:
    """One ConfigError naming the names listed more than once."""
    twice = [n for n in dict.fromkeys(names) if list(names).count(n) > 1]
    if twice:
        raise ConfigError(f"{what} {', '.join(map(repr, twice))} listed more than once")


class SignalMap:
    """The named signals of one run, in log order: vehicle outputs, disturbance outputs, controls,
    derived signals."""

    def __init__(self, vehicle: Sequence[Signal], disturbance: Sequence[Signal], controls: Sequence[Signal],
                 derived: Sequence[Derived] = ()):
        self.vehicle = tuple(vehicle)
        self.disturbance = tuple(disturbance)
        self.controls = tuple(controls)
        self.derived = tuple(derived)
        self._where: dict[str, tuple[str, int]] = {}
        for source, group in zip(SOURCES, (self.vehicle, self.disturbance, self.controls)):
            for i, s in enumerate(group):
                self._add(s.name, (source, i), f"{source} signal")
        for i, d in enumerate(self.derived):
            if not d.terms:
                raise ConfigError(f"derived signal {d.signal.name!r} has no terms")
            for name, _ in d.terms:
                if name not in self._where:
                    raise ConfigError(f"derived signal {d.signal.name!r}: unknown signal {name!r} (a term must be "
                                      f"declared before it); known: {', '.join(self._where)}")
            self._add(d.signal.name, ("derived", i), "derived signal")
        self.signals: tuple[Signal, ...] = self.vehicle + self.disturbance + self.controls + tuple(
            d.signal for d in self.derived)
        self.names: tuple[str, ...] = tuple(s.name for s in self.signals)
        self.units: dict[str, str] = {s.name: s.unit for s in self.signals}

    def _add(self, name: str, where: tuple[str, int], what: str) -> None:
        if name in self._where:
            raise ConfigError(f"{what} {name!r} has the name of another signal")
        self._where[name] = where

    def check(self, names: Sequence[str], what: str) -> tuple[str, ...]:
        """`names` as a tuple, or one ConfigError naming the unknown ones and the known signals, or the
        ones listed twice."""
        bad = [n for n in names if n not in self._where]
        if bad:
            raise ConfigError(f"unknown {what} {', '.join(map(repr, bad))}; known: {', '.join(self.names)}")
        refuse_repeats(names, what)
        return tuple(names)

    def source(self, name: str) -> tuple[str, int]:
        """('vehicle' | 'disturbance' | 'control' | 'derived', index in that group)."""
        return self._where[self.check([name], "signal")[0]]

    def is_linear(self, name: str) -> bool:
        kind, i = self.source(name)
        return kind != "derived" or (not self.derived[i].root_sum_square
                                     and all(self.is_linear(n) for n, _ in self.derived[i].terms))

    def linear_terms(self, name: str) -> dict[str, float]:
        """A linear signal as coefficients over source signals (vehicle, disturbance, control)."""
        kind, i = self.source(name)
        if kind != "derived":
            return {name: 1.0}
        d = self.derived[i]
        if not self.is_linear(name):
            raise ConfigError(f"signal {name!r} is not a linear combination of the blocks' signals")
        out: dict[str, float] = {}
        for term, c in d.terms:
            for source, b in self.linear_terms(term).items():
                out[source] = out.get(source, 0.0) + c * b
        return out

    def mean_square_terms(self, names: Sequence[str]) -> tuple[str, ...]:
        """The signals whose mean squares give those of `names` through `mean_squares`: a root sum of
        squares by its terms (recursively), any other signal by itself."""
        out: list[str] = []

        def add(name: str) -> None:
            kind, i = self.source(name)
            if kind == "derived" and self.derived[i].root_sum_square:
                for term, _ in self.derived[i].terms:
                    add(term)
            elif name not in out:
                out.append(name)

        for name in names:
            add(name)
        return tuple(out)

    def mean_squares(self, linear: dict[str, float]) -> dict[str, float]:
        """`linear` (mean squares of linear signals) with every root sum of squares added whose terms it
        has: E[s^2] = sum_i E[x_i^2]."""
        out = dict(linear)
        for d in self.derived:
            if d.root_sum_square and all(n in out for n, _ in d.terms):
                out[d.signal.name] = sum(out[n] for n, _ in d.terms)
        return out

    def plan(self, names: Sequence[str]) -> "Plan":
        return Plan(self, self.check(names, "signal"))


class Plan:
    """What one tick computes to give `names` from the vehicle's and disturbance's outputs and the
    controls. `bind` fixes the columns the blocks deliver; `evaluate` returns a (n_replicas,
    len(names)) array, signal-major in memory, valid until the next call.

    The buffer holds one row per requested signal, then one per derived signal only needed by others:
    a requested source signal is one row copy, a derived signal one operation or a few, reading its
    terms straight from the blocks' outputs or from earlier rows."""

    def __init__(self, signals: SignalMap, names: tuple[str, ...]):
        self.signals, self.names = signals, names
        needed: list[str] = []  # in order of first use, so that block outputs read in turn sit side by side

        def need(name: str) -> None:
            if name not in needed:
                kind, i = signals.source(name)
                if kind == "derived":
                    for term, _ in signals.derived[i].terms:
                        need(term)
                needed.append(name)

        for n in names:
            need(n)
        self.vehicle_outputs = tuple(n for n in needed if signals.source(n)[0] == "vehicle")
        self.disturbance_outputs = tuple(n for n in needed if signals.source(n)[0] == "disturbance")
        self._derived = [d for d in signals.derived if d.signal.name in needed]

    def bind(self, vehicle_observed: Sequence[str], disturbance_observed: Sequence[str]) -> None:
        """Columns of the arrays `evaluate` will receive: the observed vehicle and disturbance outputs
        (supersets of what this plan reads), and every control in declared order."""
        self._columns = columns = {"vehicle": list(vehicle_observed), "disturbance": list(disturbance_observed),
                                   "control": [c.name for c in self.signals.controls]}
        where = {"vehicle": 0, "disturbance": 1, "control": 2}
        rows = {n: i for i, n in enumerate(self.names)}
        for d in self._derived:
            rows.setdefault(d.signal.name, len(rows))
        self._rows = len(rows)

        def operand(name: str) -> tuple[int, int]:
            """(array, column): 3 is this plan's buffer (its row), else a block's output column."""
            kind, _ = self.signals.source(name)
            return (3, rows[name]) if kind == "derived" else (where[kind], columns[kind].index(name))

        copies = [(rows[n], *operand(n)) for n in self.names if self.signals.source(n)[0] != "derived"]
        self._copies = []  # (rows, array, columns) as slices where consecutive rows copy consecutive columns
        for row, a, col in sorted(copies):
            last = self._copies[-1] if self._copies else None
            if last and last[1] == a and last[0].stop == row and last[2].stop == col:
                self._copies[-1] = (slice(last[0].start, row + 1), a, slice(last[2].start, col + 1))
            else:
                self._copies.append((slice(row, row + 1), a, slice(col, col + 1)))
        self._ops = [_operation(rows[d.signal.name], d, [operand(n) for n, _ in d.terms]) for d in self._derived]
        self._buffer = np.zeros((self._rows, 0))

    def evaluate(self, vehicle: np.ndarray, disturbance: np.ndarray, controls: np.ndarray) -> np.ndarray:
        buf = self._buffer
        if buf.shape[1] != controls.shape[0]:
            buf = self._buffer = np.zeros((self._rows, controls.shape[0]))
        columns = (vehicle.T, disturbance.T, controls.T, buf)  # signal-major: a signal is a row
        for row, a, col in self._copies:
            buf[row] = columns[a][col]
        for op in self._ops:
            op(columns)
        return buf[:len(self.names)].T

    def linear_map(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(V, W, U) with `evaluate`'s signals = V vehicle + W disturbance + U controls over the bound columns
        (`SignalMap.linear_terms`), or None when one of them is a root sum of squares."""
        if not all(self.signals.is_linear(n) for n in self.names):
            return None
        maps = {kind: np.zeros((len(self.names), len(cols))) for kind, cols in self._columns.items()}
        for row, name in enumerate(self.names):
            for source, c in self.signals.linear_terms(name).items():
                kind, _ = self.signals.source(source)
                maps[kind][row, self._columns[kind].index(source)] += c
        return maps["vehicle"], maps["disturbance"], maps["control"]


def _operation(row: int, d: Derived, operands: list[tuple[int, int]]):
    """The evaluation of one derived signal into `row` of a plan's buffer (columns[3])."""
    coefficients = [c for _, c in d.terms]
    if d.root_sum_square:
        def rss(columns):
            out = columns[3][row]
            x = columns[operands[0][0]][operands[0][1]]
            np.multiply(x, x, out=out)
            for a, i in operands[1:]:
                x = columns[a][i]
                out += x * x
            np.sqrt(out, out=out)
        return rss
    if len(operands) == 2 and coefficients == [1.0, -1.0]:
        (a, i), (b, j) = operands

        def difference(columns):
            np.subtract(columns[a][i], columns[b][j], out=columns[3][row])
        return difference

    def linear(columns):
        out = columns[3][row]
        np.multiply(columns[operands[0][0]][operands[0][1]], coefficients[0], out=out)
        for (a, i), c in zip(operands[1:], coefficients[1:]):
            out += c * columns[a][i]
    return linear


def column_index(index: list[int]) -> slice | np.ndarray:
    """A slice when the columns are consecutive (a view, no gather), else an index array."""
    if index and index == list(range(index[0], index[0] + len(index))):
        return slice(index[0], index[0] + len(index))
    return np.array(index, dtype=int)
