"""A run of linear blocks as one exact discrete system, stepped by one product per tick.

The flown vehicle's own map (`blocks.VehicleSystem`), the signal plans' linear combinations
(`signals.Plan.linear_map`) and the pilot's `discrete_system()` close the loop that the generic loop runs
block by block (`linear.discrete.feedback`):

    z[k+1] = Phi z[k] + G [e[k]; n[k]],   [displays - y0_p; signals; u][k] = C z[k] + D [e[k]; n[k]]

with z = [x_v; u[k-1] (when a display sees the held control); x_p], e[k] the disturbance's observed outputs
(then a constant 1 where an operating point or a display offset y0_p enters) and n[k] the pilot's unit noises.

Delay lines are not multiplied: a pilot state whose row of Phi is a single 1 and whose row of G is zero holds
another's value of the last tick, so z_i[k] = z_r[k - L], r the root of its chain. Roots read over the same
lags a..b keep their past values on a tape of their own; what tick k reads of them, the window w[k] of ticks
k - b .. k - a, enters as itself, or as its fewer combinations Q w[k] where M's columns of it have a lower rank
(Q: rows of M that span the others; the F-14 OCM's 62 past commands enter through 4). The rest of z, the core
s, steps as

    [s[k+1]; signals[k]] = M [c[k]; e[k]; n[k]; s[k]],   c = [w or Q w of each group of roots]

by one product per tick (and one per Q); the windows of B ticks are taken at once, B the shortest lag read.
M is mostly zeros (the hover OCM's: 72 %: its vehicle's rows read neither the filter nor the delayed displays), and
is multiplied over its tiles (`_tiles`): consecutive rows grouped, a group over the runs of columns where it has
entries, each run after the first added to the group's rows. Ticks go in spans of at most a simulated second, the
span's records within SPAN_BYTES: the disturbance's outputs and the pilot's noises come for a span in one call each,
and the sinks receive its signals as one block. Only the grouping of the additions differs from the generic loop:
the numbers agree to rounding. In a large batch the tiles' zeros cost more than the generic loop's calls per tick
(`FusedSystem.pays`).

Around a vehicle that has no exact discrete map (JSBSim's), the pilot's map, its displays' and the sink signals'
combinations still fold into one system (`AroundSystem`), with the vehicle's outputs entering each tick: the states
its map copies gathered and one product for the rest per tick (the JSBSim A-4's OCM: 186 of 212 rows gathered, a
26 x 225 product), the sink signals one product a simulated second at a time; it pays for one replica only.
"""

from __future__ import annotations

import concurrent.futures
import sys
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import scipy.linalg

from .blocks import Disturbance, Pilot, Vehicle, VehicleSystem
from .linear.discrete import DiscreteSystem, feedback
from .signals import Plan

#: a Python call of the generic loop's tick in multiply-adds (~1.5 us: the call and its few replicas' work), what a
#: fused tick may spend on its tiles' zeros and its own calls in place of each (`FusedSystem.pays`); and what reading
#: or writing a value of a tile's operand or result costs beside its products (a tile of few rows reads its columns
#: for few products; an added run writes its rows twice)
CALL_MACS, TOUCH_MACS = 16_000, 4
#: the Python calls a generic tick makes at the least: the disturbance's and the vehicle's `outputs` and `advance`, the
#: displays' plan and the pilot's `step` (a batch that pays fused against these needs no count, `calls_per_tick`)
GENERIC_CALLS_AT_LEAST = 6
#: the most rows a tile groups (the tiling's cost grows with it; the filter of the hover's vestibular OCM: 80 rows)
GROUP_ROWS = 80
#: the most bytes of a span's records (every tick's [c; e; n; s; signals]): few enough to stay in cache
SPAN_BYTES = 1 << 22
#: a window enters through its fewer combinations where M's columns of it have a lower rank than its size: the rank
#: where QR's pivots fall below this fraction of the first (the F-14 OCM's 62 past commands enter through 4)
LOW_RANK_EPS = 1e-13


def fuse(vehicle: Vehicle, disturbance: Disturbance, pilot: Pilot, displays: Plan, recorded: Plan | None,
         inputs: Sequence[str], n_disturbance: int, exogenous: slice | np.ndarray, dt: float) -> "FusedSystem | None":
    """The run as one system (module docstring), or None when a block does not offer what that needs
    (`blocks.DiscreteVehicle`, `blocks.SpanDisturbance`, `blocks.LinearPilot` at the loop's dt) or a plan
    has a root sum of squares. `displays` and `recorded` are the loop's plans bound to the vehicle's
    observed outputs and the disturbance's (`n_disturbance` of them, the vehicle's `exogenous` among
    them); `inputs` are the vehicle's inputs."""
    realised = getattr(vehicle, "discrete_system", None)
    vs = None if realised is None else realised()
    blocks = None if vs is None else _linear_blocks(disturbance, pilot, displays, recorded, inputs, dt)
    if blocks is None:
        return None
    P, offsets, maps, to_inputs = blocks
    n_out, n_in, m = vs.system.C.shape[0], len(inputs), len(pilot.controls)
    if maps[1] is None:
        maps[1] = (np.zeros((0, n_out)), np.zeros((0, n_disturbance)), np.zeros((0, n_in)))
    columns = np.arange(n_disturbance)[exogenous]
    to_exogenous = np.zeros((len(columns), n_disturbance))  # the vehicle's exogenous inputs among the outputs
    to_exogenous[np.arange(len(columns)), columns] = 1.0
    plant, constant = _plant(vs, to_inputs, to_exogenous, maps, offsets)
    closed = feedback(plant, P, n_fed=m, n_seen=len(pilot.displays))
    return FusedSystem(closed, plant.n_states, vs.system.n_states, n_disturbance, constant, P.noise_inputs,
                       (len(pilot.displays), maps[1][0].shape[0], m), offsets)


def _linear_blocks(disturbance: Disturbance, pilot: Pilot, displays: Plan, recorded: Plan | None,
                   inputs: Sequence[str], dt: float):
    """(P, display offsets, [displays' map, sinks' map or None without sinks], the pilot's controls among the
    vehicle's inputs)
    of a pilot map at dt (`blocks.LinearPilot`, its noises), a disturbance over spans (`blocks.SpanDisturbance`)
    and plans of linear combinations (`signals.Plan.linear_map`); None when one of them is not so."""
    system = getattr(pilot, "discrete_system", None)
    if system is None or getattr(pilot, "dt", None) != dt or getattr(disturbance, "outputs_over", None) is None:
        return None
    offsets = getattr(pilot, "display_offsets", None) if pilot.displays else np.zeros(0)
    P = system()
    if offsets is None or (P.noise_inputs and getattr(pilot, "noises", None) is None):
        return None
    maps = [displays.linear_map(), None if recorded is None else recorded.linear_map()]
    if maps[0] is None or (recorded is not None and maps[1] is None):
        return None
    to_inputs = np.zeros((len(inputs), len(pilot.controls)))  # the pilot's controls among the vehicle's inputs
    to_inputs[[list(inputs).index(c) for c in pilot.controls], np.arange(len(pilot.controls))] = 1.0
    return P, np.asarray(offsets, float), maps, to_inputs


def calls_per_tick(run: Callable[[int], object]) -> int:
    """The Python calls that one more tick of `run(n_ticks)` (the generic loop's, from a reset) makes: `run(2)`'s less
    `run(1)`'s, after a `run(1)` that warms the blocks up, counted by a profile hook in a thread of their own (a
    profiler or tracer of the caller's stays as it is). A count of the loop's per-tick work that does not depend on
    the machine's speed or load, so that whether a run is fused, and so its rounding, is the same wherever and
    whenever it runs (`FusedSystem.pays`)."""
    def count() -> list[int]:
        run(1)
        counts = []
        for n_ticks in (1, 2):
            calls = [0]

            def hook(frame, event, arg, calls=calls):
                if event == "call":
                    calls[0] += 1

            sys.setprofile(hook)
            try:
                run(n_ticks)
            finally:
                sys.setprofile(None)
            counts.append(calls[0])
        return counts

    with concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="simpilot-calls-per-tick") as thread:
        one, two = thread.submit(count).result()  # what the run raises is raised here
    return two - one


def _plant(vs: VehicleSystem, to_inputs: np.ndarray, to_exogenous: np.ndarray, maps, offsets: np.ndarray):
    """(plant, constant): the vehicle with its displays and signals, state [x_v; u[k-1] if a display sees it],
    inputs [u; e; 1 if constant], outputs [displays - y0_p; signals] (the signals seeing u[k])."""
    s = vs.system
    n_in = to_inputs.shape[0]
    D_u, D_e = s.D[:, :n_in] @ to_inputs, s.D[:, n_in:] @ to_exogenous
    (Cx_y, Du_y, De_y, c_y), (Cx_s, Du_s, De_s, c_s) = (
        (V @ s.C, V @ D_u + U @ to_inputs, V @ D_e + W, V @ vs.output_offsets) for V, W, U in maps)
    c_y = c_y - offsets
    hold, constant = bool(np.any(Du_y)), bool(np.any(c_y) or np.any(c_s))
    nv, m, n_e = s.n_states, to_inputs.shape[1], to_exogenous.shape[1]
    n_p, ny = nv + (m if hold else 0), len(c_y)
    Phi, G = np.zeros((n_p, n_p)), np.zeros((n_p, m + n_e + constant))
    C, D = np.zeros((ny + len(c_s), n_p)), np.zeros((ny + len(c_s), m + n_e + constant))
    Phi[:nv, :nv], G[:nv, :m], G[:nv, m:m + n_e] = s.Phi, s.G[:, :n_in] @ to_inputs, s.G[:, n_in:] @ to_exogenous
    C[:ny, :nv], C[ny:, :nv], D[:ny, m:m + n_e], D[ny:, :m], D[ny:, m:m + n_e] = Cx_y, Cx_s, De_y, Du_s, De_s
    if hold:
        G[nv:, :m], C[:ny, nv:] = np.eye(m), Du_y
    if constant:
        D[:ny, -1], D[ny:, -1] = c_y, c_s
    return DiscreteSystem(Phi, G, C, D), constant


def delay_lines(Phi: np.ndarray, G: np.ndarray, first: int) -> tuple[np.ndarray, np.ndarray]:
    """(root, lag) of every state, z_i[k] = z_root[k - lag]: through the states from `first` on that hold the last
    tick's value of another from `first` on (a row of Phi a single 1, a row of G zero); lag 0 for the others, and
    for a cycle of such states (never fed: it is stepped)."""
    n = Phi.shape[0]
    states, nonzero = np.arange(n), Phi != 0
    j = np.argmax(nonzero, axis=1)
    copy = (states >= first) & (j >= first) & (nonzero.sum(axis=1) == 1) & (Phi[states, j] == 1.0) & (j != states)
    source = np.where(copy & ~np.any(G, axis=1), j, states)
    while True:
        root, lag = states.copy(), np.zeros(n, dtype=int)
        for _ in range(n):
            moving = source[root] != root
            if not moving.any():
                return root, lag
            root, lag = np.where(moving, source[root], root), lag + moving
        stuck = source[root] != root
        source[stuck] = states[stuck]


@dataclass
class _Line:
    """Roots read over the same lags a..b (module docstring): their rows of a record, the lags, their rows of c, and
    Q (None: the window enters itself)."""

    rows: slice
    lags: tuple[int, int]
    c: slice
    Q: np.ndarray | None


class FusedSystem:
    """The fused run of `fuse` (module docstring): `reset` for a batch, then `step` span by span; `signals`,
    `first_tick` and `vehicle_state` read the span last stepped.

    A span's records, one per tick and one after, hold [c; e; n; s; signals of the tick before]: a tick's product
    reads its record's [c; e; n; s] and writes the next's [s; signals]. Q comes from an interpolative decomposition
    of M's columns of the window (`_combinations`); the roots' values go to their tapes after every B ticks."""

    def __init__(self, closed: DiscreteSystem, n_plant: int, n_vehicle: int, n_disturbance: int, constant: bool,
                 n_noises: int, sizes: tuple[int, int, int], display_offsets: np.ndarray):
        ny, ns, m = sizes
        root, lag = delay_lines(closed.Phi, closed.G, n_plant)
        core = np.flatnonzero(lag == 0)
        read = (lag > 0) & np.any(np.vstack([closed.Phi[core], closed.C]) != 0, axis=0)
        lags_of: dict[int, list[int]] = {}
        for i in np.flatnonzero(read):
            lags_of.setdefault(int(root[i]), []).append(int(lag[i]))
        groups: dict[tuple[int, int], list[int]] = {}  # (a, b) -> its roots
        for r in sorted(lags_of):
            groups.setdefault((min(lags_of[r]), max(lags_of[r])), []).append(r)
        grouped = [r for g in groups.values() for r in g]
        order = [i for i in core if i not in grouped] + grouped  # s: its roots last, group by group
        # the columns of l: each group's window, tick k - b first, root by root within a tick
        columns = [(r, L) for (a, b), g in groups.items() for L in range(b, a - 1, -1) for r in g]
        n_l, n_v, n_s = len(columns), n_disturbance + constant + n_noises, len(order)
        select = np.zeros((closed.Phi.shape[0], n_l + n_v + n_s))  # each state's column of [l; e; n; s]
        for j, (r, L) in enumerate(columns):
            select[(root == r) & (lag == L), j] = 1.0
        select[order, n_l + n_v + np.arange(n_s)] = 1.0
        rows = np.r_[ny:ny + ns, 0:ny, ny + ns:ny + ns + m]  # the signals, then the displays and controls
        A = np.vstack([closed.Phi[order], closed.C[rows]]) @ select
        A[:, n_l:n_l + n_v] += np.vstack([closed.G[order], closed.D[rows]])
        entered, at = [], 0  # each group's columns of M: of its window, or of its combinations (P, with Q)
        for (a, b), g in groups.items():
            width = (b - a + 1) * len(g)
            window, Q = A[:, at:at + width], None
            P, spanning = _combinations(window)
            if P.shape[1] * (width + A.shape[0]) < width * A.shape[0]:
                window, Q = P, window[spanning]
            entered.append((window, Q))
            at += width
        A = np.hstack([w for w, _ in entered] + [A[:, n_l:]])
        #: M: [s[k+1]; signals[k]] = M [c; e; n; s][k]
        self.step_matrix = A[:n_s + ns]
        self._check = A[n_s + ns:]  # [displays - y0_p; u][k] = check [c; e; n; s][k]
        self._offsets = np.concatenate([display_offsets, np.zeros(m)])[:, None]
        self.noise_inputs, self._ny, self._constant = n_noises, ny, constant
        n_c = A.shape[1] - n_v - n_s
        base = n_c + n_v  # the record's rows: [c; e; n] up to base, then s, then the signals
        self._lines, c, root_row = [], 0, base + n_s - len(grouped)
        for ((a, b), g), (window, Q) in zip(groups.items(), entered):
            self._lines.append(_Line(slice(root_row, root_row + len(g)), (a, b), slice(c, c + window.shape[1]), Q))
            c, root_row = c + window.shape[1], root_row + len(g)
        self._rows = {"e": slice(n_c, n_c + n_disturbance), "n": slice(base - n_noises, base),
                      "s": slice(base, base + n_s), "x_v": slice(base, base + n_vehicle),
                      "signals": slice(base + n_s, base + n_s + ns), "operand": slice(0, base + n_s),
                      "next": slice(base, base + n_s + ns)}
        self._record_rows = base + n_s + ns
        self._history = max((b for _, b in groups), default=0)  # H
        self._chunk = min((a for a, _ in groups), default=None)  # B
        self._tiles: dict[int, list[tuple[slice, slice, bool]]] = {}

    def span_ticks(self, n_replicas: int, at_most: int) -> int:
        """The longest span (<= at_most ticks) whose records fit in SPAN_BYTES."""
        return int(np.clip(SPAN_BYTES // (8 * self._record_rows * n_replicas) - 1, 1, at_most))

    def tiles(self, n_replicas: int) -> list[tuple[slice, slice, bool]]:
        """M's tiles for n_replicas (`_tiles`, remembered per batch size)."""
        if n_replicas not in self._tiles:
            self._tiles[n_replicas] = _tiles(self.step_matrix != 0, n_replicas)
        return self._tiles[n_replicas]

    def products(self, n_replicas: int) -> list[np.ndarray]:
        """The matrices a tick of n_replicas multiplies (rows, cols) by (cols, n_replicas): M's tiles, and each
        window's Q."""
        return ([self.step_matrix[rows, cols] for rows, cols, _ in self.tiles(n_replicas)]
                + [line.Q for line in self._lines if line.Q is not None])

    def pays(self, n_replicas: int, generic_calls: int) -> bool:
        """Whether n_replicas are faster fused than by the generic loop, whose tick makes `generic_calls` Python calls
        (`calls_per_tick`): the zeros its products multiply, n_replicas times, with CALL_MACS per call beyond the first
        (a product, or the addition of a run's result), within CALL_MACS per generic call. Measured here (2 shared
        cores, +-20 %), generic / fused time per tick, the generic calls in brackets: the F-14 crossover (22) 6x at 1
        replica, 3x at 100, 1.17x at 1,000, 0.95x at 2,000 (fused to 1,684); the F-14 OCM (30) 2.6x at 1, 1.3x at 100,
        0.99x at 300, 0.91x at 1,000 (fused to 536); the hover's OCM in condition 1 (28) 2.3x at 1, 1.25x at 50, 1.03x
        at 100, 0.79x at 300 (fused to 105), in condition 12 (46) 2.6x at 1, 1.4x at 50, 1.19x at 100, 0.95x at 300
        (fused to 167), with the vestibular model (46) 2.6x at 1, 1.3x at 50, 1.09x at 100, 0.96x at 300 (fused to 82),
        condition 12 under the sines (62) 3.3x at 1, 1.7x at 50, 1.3x at 100, 0.97x at 300 (fused to 268)."""
        tiles, products = self.tiles(n_replicas), self.products(n_replicas)
        calls = len(products) + sum(added for _, _, added in tiles) - 1
        zeros = n_replicas * sum(A.size - np.count_nonzero(A) for A in products)
        return zeros + calls * CALL_MACS <= generic_calls * CALL_MACS

    def flops_per_tick(self, n_replicas: int) -> int:
        """2 rows cols n_replicas for each of the tick's `products` (a span's other work is not counted)."""
        return sum(2 * A.size * n_replicas for A in self.products(n_replicas))

    def reset(self, n_replicas: int, span_ticks: int) -> None:
        """Every replica at x = 0 (the blocks' reset), spans of at most `span_ticks`."""
        S, H, rows = span_ticks, self._history, self._rows
        self._records = R = np.zeros((S + 1, self._record_rows, n_replicas))
        if self._constant:
            R[:, rows["e"].stop] = 1.0
        # each line's values by tick, span tick j at row at + j; moved back to row H when a span would pass the end
        self._tapes = [np.zeros((H + 2 * max(S, H) + 1, line.rows.stop - line.rows.start, n_replicas))
                       for line in self._lines]
        self._at = H
        operand, after = R[:, rows["operand"]], R[:, rows["next"]]
        # per tick and tile: (its entries, its columns of the record, its rows of the next record, and for a run added
        # to its rows the scratch its product goes to)
        tiles = [(np.ascontiguousarray(self.step_matrix[r, c]), c, r,
                  np.zeros((r.stop - r.start, n_replicas)) if added else None) for r, c, added in self.tiles(n_replicas)]
        self._steps = [[(A, operand[j, c], after[j + 1, r], scratch) for A, c, r, scratch in tiles] for j in range(S)]
        self._ticks = 0  # of the span last stepped

    def step(self, disturbance: np.ndarray, noises: np.ndarray | None) -> None:
        """One span: the disturbance's outputs and the pilot's noises of its ticks, (n_ticks, n_replicas, n)."""
        R, H, rows, T = self._records, self._history, self._rows, len(disturbance)
        if self._ticks:  # the last span's end starts this one
            R[0, rows["s"]] = R[self._ticks, rows["s"]]
            self._at += self._ticks
            if self._lines and self._at + len(R) > len(self._tapes[0]):
                for tape in self._tapes:
                    tape[:H + 1] = tape[self._at - H:self._at + 1]
                self._at = H
        R[:T, rows["e"]] = disturbance.transpose(0, 2, 1)
        if self.noise_inputs:
            R[:T, rows["n"]] = noises.transpose(0, 2, 1)
        at, chunk, dot, add, steps = self._at, self._chunk or T, np.dot, np.add, self._steps
        windows = [_windows(tape, at - line.lags[1], T, line.lags[1] - line.lags[0] + 1)
                   for tape, line in zip(self._tapes, self._lines)]
        for j0 in range(0, T, chunk):
            j1 = min(j0 + chunk, T)
            for line, window in zip(self._lines, windows):
                if line.Q is None:
                    R[j0:j1, line.c] = window[j0:j1]
                else:
                    np.matmul(line.Q, window[j0:j1], out=R[j0:j1, line.c])
            for tick in steps[j0:j1]:
                for A, x, out, scratch in tick:
                    if scratch is None:
                        dot(A, x, out=out)
                    else:
                        add(out, dot(A, x, out=scratch), out=out)
            for line, tape in zip(self._lines, self._tapes):
                tape[at + j0 + 1:at + j1 + 1] = R[j0 + 1:j1 + 1, line.rows]
        self._ticks = T

    def signals(self) -> np.ndarray:
        """The recorded signals of the span's ticks, (n_ticks, n_replicas, n_signals) (a view, valid until the next
        `step`)."""
        return self._records[1:self._ticks + 1, self._rows["signals"]].transpose(0, 2, 1)

    def first_tick(self) -> tuple[np.ndarray, np.ndarray]:
        """(displays, controls) at the span's first tick, (n_replicas, n) each."""
        values = (self._check @ self._records[0, self._rows["operand"]] + self._offsets).T
        return values[:, :self._ny], values[:, self._ny:]

    def vehicle_state(self) -> np.ndarray:
        """x_v at the tick after the span, (n_replicas, n_states)."""
        return self._records[self._ticks, self._rows["x_v"]].T


def _tiles(nonzero: np.ndarray, n_replicas: int) -> list[tuple[slice, slice, bool]]:
    """(rows, columns, added) of the tiles M is multiplied over for n_replicas (module docstring), `nonzero` its
    pattern: the grouping of consecutive rows (at most GROUP_ROWS) that costs the least, by dynamic programming over
    the groups' last rows. A tick's products cost, in multiply-adds: a tile's entries times n_replicas, CALL_MACS per
    call, TOUCH_MACS per value its operand and result hold (an added run writes its rows twice more); a group's runs
    of columns with entries are joined across a gap of zeros where multiplying it costs less than a run of its own. A
    row without entries may end in no tile (its rows of the records then stay zero)."""
    n_rows = nonzero.shape[0]
    best, start = np.zeros(n_rows + 1), np.zeros(n_rows + 1, dtype=int)  # the cheapest tiling of rows [0, i)
    for stop in range(1, n_rows + 1):
        first = np.arange(stop - 1, max(stop - GROUP_ROWS, 0) - 1, -1)
        cost = best[first] + _group_costs(np.logical_or.accumulate(nonzero[first], axis=0), stop - first, n_replicas)
        best[stop], start[stop] = cost.min(), first[np.argmin(cost)]
    tiles, stop = [], n_rows
    while stop:
        first = start[stop]
        columns = np.flatnonzero(np.any(nonzero[first:stop], axis=0))
        if len(columns):
            split = np.flatnonzero(_splits(np.diff(columns) - 1, stop - first, n_replicas)) + 1
            runs = zip(columns[np.r_[0, split]], columns[np.r_[split - 1, len(columns) - 1]] + 1)
            tiles[:0] = [(slice(first, stop), slice(a, b), k > 0) for k, (a, b) in enumerate(runs)]
        stop = first
    return tiles


def _splits(gaps: np.ndarray, n_rows: int | np.ndarray, n_replicas: int) -> np.ndarray:
    """Whether a group of n_rows splits its runs of columns at each gap of zeros: multiplied, the gap would cost more
    than a run of its own (a product and an addition, its rows written twice more)."""
    return gaps * n_rows * n_replicas > 2 * CALL_MACS + 3 * TOUCH_MACS * n_rows * n_replicas


def _group_costs(columns: np.ndarray, n_rows: np.ndarray, n_replicas: int) -> np.ndarray:
    """The products of groups (`_tiles`) in multiply-adds: columns (n_groups, n_cols) the columns with entries of
    each, n_rows its rows."""
    n_cols = columns.shape[1]
    at = np.where(columns, np.arange(n_cols), -1)
    last = np.maximum.accumulate(at, axis=1)  # the last column with entries up to each
    gaps = np.where(columns[:, 1:] & (last[:, :-1] >= 0), np.arange(1, n_cols) - last[:, :-1] - 1, 0)
    rows = n_rows[:, None]
    split = _splits(gaps, rows, n_replicas)
    runs = 1 + split.sum(axis=1)
    first = np.argmax(columns, axis=1)
    width = last[:, -1] - first + 1 - np.sum(np.where(split, gaps, 0), axis=1)
    cost = (n_replicas * (n_rows * width + TOUCH_MACS * (width + n_rows * (3 * runs - 2)))
            + (2 * runs - 1) * CALL_MACS)
    return np.where(last[:, -1] >= 0, cost, 0.0)


def _combinations(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(P, rows): A = P A[rows] to rounding, A[rows] the rows that span A (an interpolative decomposition: QR with
    column pivoting of A', its rank where the pivots fall below LOW_RANK_EPS of the first; scipy's own
    `linalg.interpolative` imports scipy.fft and scipy.sparse, 90 ms, for this)."""
    _, R, pivots = scipy.linalg.qr(A.T, mode="economic", pivoting=True)
    size = np.abs(np.diag(R))
    k = int(np.sum(size > LOW_RANK_EPS * size[0]))
    P = np.zeros((A.shape[0], k))
    P[pivots[:k]] = np.eye(k)
    P[pivots[k:]] = scipy.linalg.solve_triangular(R[:k, :k], R[:k, k:]).T
    return P, pivots[:k]


def _windows(tape: np.ndarray, first: int, count: int, ticks: int) -> np.ndarray:
    """The `count` windows of `ticks` consecutive ticks of tape (n_ticks, n_roots, n_replicas) from tick `first`
    on, one tick further each: a read-only view (count, ticks n_roots, n_replicas)."""
    _, n_roots, n = tape.shape
    return np.lib.stride_tricks.as_strided(tape[first:], (count, ticks * n_roots, n), tape.strides, writeable=False)


#: the numpy calls a tick around the vehicle makes in place of the blocks' (`AroundSystem.pays`): the vehicle's
#: outputs into the record, the gather and the product (`AroundSystem.step`), the controls held, and the vehicle's
#: outputs into the sinks' operand (whose product is a second's at a time)
AROUND_CALLS = 5


def fuse_around(vehicle: Vehicle, disturbance: Disturbance, pilot: Pilot, displays: Plan, recorded: Plan | None,
                inputs: Sequence[str], dt: float) -> "AroundSystem | None":
    """The pilot, its displays and the sink signals as one system around a vehicle that has no exact discrete map
    (`AroundSystem`), or None when a block does not offer what that needs (`blocks.SpanDisturbance`,
    `blocks.LinearPilot` at the loop's dt) or a plan has a root sum of squares; the plans bound as for `fuse`."""
    blocks = _linear_blocks(disturbance, pilot, displays, recorded, inputs, dt)
    return None if blocks is None else AroundSystem(*blocks)


class AroundSystem:
    """The linear blocks around a vehicle that is not linear: with the vehicle's observed outputs y[k] (seeing the
    controls held since the last tick), the disturbance's outputs e[k] and the pilot's unit noises n[k], the
    displays d = V_d y + W_d e + U_d u[k-1] - y0_p enter the pilot's map (`discrete_system`), so that

        [x_p[k+1]; u[k]] = F [x_p; u[k-1]; y; e; n; 1][k],    signals[k] = S [u[k]; y'[k]; e[k]]

    (y' the vehicle's outputs seeing u[k]): for the pilot and its displays one gather and one product per tick
    (`step`), one product for the sinks' signals, the vehicle stepped as it is. The pilot's states are ordered
    with those F copies first (a row whose one entry is 1: the delay lines' shifts, 186 of the A-4 OCM's 210), so
    that they are gathered; the other rows of F are one dense product."""

    def __init__(self, P: DiscreteSystem, offsets: np.ndarray, maps, to_inputs: np.ndarray):
        (V_d, W_d, U_d), sink_map = maps
        n_p, m, ny, n_y, n_e = P.n_states, to_inputs.shape[1], len(offsets), V_d.shape[1], W_d.shape[1]
        into = np.vstack([np.hstack([P.Phi, P.G[:, :ny]]), np.hstack([P.C, P.D[:, :ny]])])  # [x_p'; u] of [x_p; d]
        F = np.zeros((n_p + m, n_p + m + n_y + n_e + P.noise_inputs + 1))
        F[:, :n_p] = into[:, :n_p]
        F[:, n_p:n_p + m + n_y + n_e] = into[:, n_p:] @ np.hstack([U_d @ to_inputs, V_d, W_d])
        F[:, n_p + m + n_y + n_e:-1] = np.vstack([P.G[:, ny:], P.D[:, ny:]])
        F[:, -1] = -(into[:, n_p:] @ offsets)
        copied = ((F[:n_p] != 0).sum(axis=1) == 1) & (F[:n_p].max(axis=1) == 1.0)
        order = np.concatenate([np.flatnonzero(copied), np.flatnonzero(~copied), np.arange(n_p, n_p + m)])
        F = F[order][:, np.concatenate([order, np.arange(n_p + m, F.shape[1])])]
        #: F with the pilot's states in the order of the run (those it copies first)
        self.step_matrix = F
        self.n_copied = int(copied.sum())
        #: the record's rows the copied states take, and the rest of F
        self.sources = np.argmax(F[:self.n_copied] != 0, axis=1)
        self.dense_step = np.ascontiguousarray(F[self.n_copied:])
        #: the sinks' signals over [u; y'; e] (None: no sink reads a signal)
        self.sink_matrix = None if sink_map is None else np.hstack([sink_map[2] @ to_inputs, sink_map[0], sink_map[1]])
        self.noise_inputs = P.noise_inputs
        at = np.cumsum([0, n_p, m, n_y, n_e, P.noise_inputs, 1])
        #: the rows of a tick's record [x_p; u[k-1]; y; e; n; 1], and of the next tick's that the step writes
        self.rows = {name: slice(a, b) for name, a, b in zip(("x_p", "u", "y", "e", "n", "one"), at[:-1], at[1:])}
        self.rows["state"] = slice(0, n_p + m)
        self._copied, self._rest = slice(0, self.n_copied), slice(self.n_copied, n_p + m)

    def step(self, record: np.ndarray, after: np.ndarray) -> None:
        """The state rows of `after`, the next tick's record, from `record` (rows, n_replicas): F record."""
        record.take(self.sources, axis=0, out=after[self._copied], mode="clip")
        np.dot(self.dense_step, record, out=after[self._rest])

    def pays(self, n_replicas: int, replaced_calls: int) -> bool:
        """Whether n_replicas are faster around the vehicle than block by block, the blocks' part of a generic tick
        making `replaced_calls` Python calls (`calls_per_tick`): one replica (BLAS's matrix-vector product; of 2 to 4
        columns its matrix product is the slower), its products' multiply-adds and AROUND_CALLS calls within CALL_MACS
        per call replaced. Measured here on the JSBSim A-4 with the OCM (20 calls replaced, 186 states gathered and a
        26 x 225 product), block by block / around per tick, best of 5: 1.30x at 1 replica, 0.98x at 2, 1.11x at 4
        (and 1.09x, 0.94x, 0.93x with the whole 212 x 225 product)."""
        products = (self.dense_step.size + self.n_copied
                    + (0 if self.sink_matrix is None else self.sink_matrix.size))
        return n_replicas == 1 and products + AROUND_CALLS * CALL_MACS <= replaced_calls * CALL_MACS
