"""Linear-model TOML (aircraft files, disturbance filters) -> `StateSpace`.

The file lists named states, inputs (controls), exogenous inputs (driven by a disturbance),
noises (white) and outputs, matrix rows as ``[[A]]``/``[[B]]``/``[[E]]`` tables (entry key =
column name; B columns are the inputs, then the exogenous inputs), and optional control surfaces
s = K x + Ds u with their effect columns S on the state derivatives. The loader forms

    A = A_direct + S K,   B = B_direct + S Ds,
    output row = sum c_x x + sum c_s s + sum c_r x'_r   (x'_r = A_r x + B_r u),

refusing any unknown name or key, duplicate entry, non-finite value or an output that would
differentiate a noise-driven state. ``[operating_point]`` gives output values at the point the
model is taken about (outputs are reported as operating point + perturbation; absent: 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import Section, check_number, read_toml
from ..errors import ConfigError
from ..signals import Signal
from .statespace import StateSpace


@dataclass(frozen=True)
class ReferenceRow:
    """A printed row of the seed used only to check the composed model."""

    name: str
    source: str
    states: dict[str, float]
    inputs: dict[str, float]


@dataclass(frozen=True)
class ModelFile:
    """A linear model with its provenance and the seed's printed reference values."""

    name: str
    source: str
    path: Path
    model: StateSpace  # inputs: the controls, then the exogenous inputs
    n_exogenous: int
    operating_point: dict[str, float]
    reference_eigenvalues: np.ndarray | None = None
    reference_eigenvalues_source: str = ""
    reference_B: list[ReferenceRow] = field(default_factory=list)
    reference_outputs: list[ReferenceRow] = field(default_factory=list)


def _signals(root: Section, key: str) -> tuple[Signal, ...]:
    out = []
    for sec in root.sections(key):
        out.append(Signal(sec.name("name"), sec.string("unit"), sec.string("description", "")))
    return tuple(out)


def _coefficients(sec: Section, key: str, known: dict[str, int], what: str) -> dict[int, float]:
    """An inline table name -> coefficient, with names checked against `known`."""
    if not sec.has(key):
        return {}
    values = _coefficients_by_name(sec.section(key), list(known), what)
    return {known[k]: v for k, v in values.items()}


def _coefficients_by_name(table: Section, known: list[str], what: str) -> dict[str, float]:
    values = table.numbers_except(())
    bad = [k for k in values if k not in known]
    if bad:
        raise ConfigError(f"{table.where}: unknown {what} {', '.join(map(repr, bad))}; known: {', '.join(known)}")
    return values


class _Rows:
    """Collects the entries of one matrix, refusing unknown rows/columns and duplicates."""

    def __init__(self, label: str, rows: dict[str, int], cols: dict[str, int], col_kind: str):
        self.label, self.rows, self.cols, self.col_kind = label, rows, cols, col_kind
        self.M = np.zeros((len(rows), len(cols)))
        self.seen: dict[tuple[int, int], str] = {}

    def add(self, sec: Section, row_key: str) -> None:
        row = sec.name(row_key)
        if row not in self.rows:
            raise ConfigError(
                f"{sec.where}: unknown {self.label} row '{row}'; known states: {', '.join(self.rows)}"
            )
        i = self.rows[row]
        for col, value in sec.numbers_except((row_key, "source")).items():
            if col not in self.cols:
                raise ConfigError(
                    f"{sec.where}: unknown {self.col_kind} {col!r} in {self.label} row '{row}'; "
                    f"known: {', '.join(self.cols)}"
                )
            j = self.cols[col]
            if (i, j) in self.seen:
                raise ConfigError(
                    f"{sec.where}: entry {self.label}[{row}, {col}] also given in {self.seen[i, j]}"
                )
            self.seen[i, j] = sec.where
            self.M[i, j] = value


@np.errstate(over="ignore", invalid="ignore")  # an entry composed to inf or nan is refused by StateSpace, named
def load_model_file(path: str | Path, *, has_controls: bool = True, has_noise: bool = False) -> ModelFile:
    """Read and compose a linear-model file; every inconsistency is a ConfigError naming the entry.
    A vehicle has controls and exogenous inputs but no white noise; a disturbance filter has noise only."""
    root, _ = read_toml(path)
    meta = root.section("model")
    meta.accept("trim")  # documentation: the flight condition
    states = _signals(root, "states")
    exogenous = _signals(root, "exogenous")
    inputs = _signals(root, "inputs") + exogenous
    noises = _signals(root, "noises")
    matrices = {m: root.sections(m) for m in ("A", "B", "E")}
    surf_secs, effect_secs = root.sections("surfaces"), root.sections("surface_effects")
    output_secs = root.sections("outputs")
    point = root.section("operating_point", default_empty=True)
    ref = root.section("reference", default_empty=True)
    root.refuse_unknown(children=False)  # the file's tables, before their contents are used
    if not states:
        raise ConfigError(f"{root.where}: no [[states]]")
    if not has_controls and inputs:
        raise ConfigError(f"{root.where}: a disturbance filter has no [[inputs]] or [[exogenous]]")
    if not has_noise and noises:
        raise ConfigError(f"{root.where}: a vehicle has no white-noise [[noises]] (a disturbance drives it "
                          "through [[exogenous]] inputs)")
    sx = {s.name: i for i, s in enumerate(states)}
    su = {s.name: i for i, s in enumerate(inputs)}
    sw = {s.name: i for i, s in enumerate(noises)}
    for label, group, names in (("state", states, sx), ("input", inputs, su), ("noise", noises, sw)):
        if len(names) != len(group):
            raise ConfigError(f"{root.where}: duplicate {label} names")

    A = _Rows("A", sx, sx, "state")
    B = _Rows("B", sx, su, "input")
    E = _Rows("E", sx, sw, "noise")
    for rows, m in ((A, "A"), (B, "B"), (E, "E")):
        for sec in matrices[m]:
            rows.add(sec, "row")

    # control surfaces: s = K x + Ds u, with effect columns S on x'
    ss = {sec.name("name"): i for i, sec in enumerate(surf_secs)}
    if len(ss) != len(surf_secs):
        raise ConfigError(f"{root.where}: duplicate surface names")
    K = np.zeros((len(ss), len(sx)))
    Ds = np.zeros((len(ss), len(su)))
    for i, sec in enumerate(surf_secs):
        sec.string("unit")
        sec.accept("source")
        for j, v in _coefficients(sec, "states", sx, "state").items():
            K[i, j] = v
        for j, v in _coefficients(sec, "inputs", su, "input").items():
            Ds[i, j] = v
    S = _Rows("surface effect", sx, ss, "surface")
    for sec in effect_secs:
        # a surface_effects table is one surface column: entry key = state row
        surface = sec.name("surface")
        if surface not in ss:
            raise ConfigError(
                f"{sec.where}: unknown surface '{surface}'; known: {', '.join(ss) or 'none'}"
            )
        for row, value in sec.numbers_except(("surface", "source")).items():
            if row not in sx:
                raise ConfigError(
                    f"{sec.where}: unknown state row {row!r} for surface '{surface}'; known: {', '.join(sx)}"
                )
            key = (sx[row], ss[surface])
            if key in S.seen:
                raise ConfigError(f"{sec.where}: effect of '{surface}' on {row!r} given twice")
            S.seen[key] = sec.where
            S.M[key] = value
    A_full = A.M + S.M @ K
    B_full = B.M + S.M @ Ds

    outputs, C_rows, D_rows = [], [], []
    for sec in output_secs:
        sec.accept("source")
        c = np.zeros(len(sx))
        d = np.zeros(len(su))
        for j, v in _coefficients(sec, "states", sx, "state").items():
            c[j] += v
        for j, v in _coefficients(sec, "surfaces", ss, "surface").items():
            c += v * K[j]
            d += v * Ds[j]
        for j, v in _coefficients(sec, "rates", sx, "state").items():
            if np.any(E.M[j] != 0):
                raise ConfigError(
                    f"{sec.where}: output '{sec.string('name')}' uses the rate of state "
                    f"'{states[j].name}', which is driven by white noise (infinite variance)"
                )
            c += v * A_full[j]
            d += v * B_full[j]
        outputs.append(Signal(sec.name("name"), sec.string("unit"), sec.string("description", "")))
        C_rows.append(c)
        D_rows.append(d)
    C = np.array(C_rows).reshape(len(outputs), len(sx))
    D = np.array(D_rows).reshape(len(outputs), len(su))
    try:
        model = StateSpace(A_full, B_full, C, D, E.M, states, inputs, tuple(outputs), noises)
    except ConfigError as exc:
        raise ConfigError(f"{root.where}: {exc}") from None
    trim = point.section("outputs", default_empty=True)
    operating_point = _coefficients_by_name(trim, [o.name for o in outputs], "output")

    eig = None
    pairs = ref.get("eigenvalues")
    if pairs is not None:
        if not (isinstance(pairs, list) and all(isinstance(p, list) and len(p) == 2 for p in pairs)):
            raise ConfigError(f"{ref.where}: 'eigenvalues' must be a list of [real, imag] pairs")
        eig = np.array([complex(*(check_number(v, f"{ref.where}: eigenvalue {i + 1}") for v in p))
                        for i, p in enumerate(pairs)], dtype=complex)
    ref_B = [
        ReferenceRow(sec.string("row"), sec.string("source", ""), {},
                     {k: v for k, v in sec.numbers_except(("row", "source")).items()})
        for sec in ref.sections("B")
    ]
    ref_out = []
    for sec in ref.sections("outputs"):
        st = sec.section("states", default_empty=True).numbers_except(())
        ip = sec.section("inputs", default_empty=True).numbers_except(())
        ref_out.append(ReferenceRow(sec.string("name"), sec.string("source", ""), st, ip))
    result = ModelFile(
        name=meta.string("name"),
        source=meta.string("source", ""),
        path=Path(path),
        model=model,
        n_exogenous=len(exogenous),
        operating_point=operating_point,
        reference_eigenvalues=eig,
        reference_eigenvalues_source=ref.string("eigenvalues_source", ""),
        reference_B=ref_B,
        reference_outputs=ref_out,
    )
    root.refuse_unknown()
    return result


def match_eigenvalues(computed: np.ndarray, printed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pair computed with printed eigenvalues by minimum total distance (Hungarian assignment)."""
    from scipy.optimize import linear_sum_assignment

    if len(computed) != len(printed):
        raise ConfigError(f"{len(computed)} eigenvalues computed but {len(printed)} printed")
    rows, cols = linear_sum_assignment(np.abs(computed[:, None] - printed[None, :]))
    order = np.argsort(-np.abs(printed[cols]))
    return computed[rows][order], printed[cols][order]
