"""Structural-model data: the Table 1 file of seed 003 (`read_cases`) and a task's ``[pilots.structural]``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...config import Section, check_number, read_toml
from ...errors import ConfigError
from ..context import PilotContext, no_variant, read_axes
from .model import ControlledElement, HessCase, StructuralParameters, auto_gain, polynomial
from .rule import DesignRule, SightRotation


def read_cases(path: str | Path) -> tuple[list[HessCase], dict]:
    """Table 1 cases and the experiment settings of a structural-model data file (a key it does not know is an
    error)."""
    root, _ = read_toml(path)
    fixed, case_secs, experiment = root.section("model"), root.sections("cases"), root.section("experiment")
    root.accept("hq")  # the other pilot models `simpilot hq` flies beside each case (`handling.elements`)
    root.refuse_unknown(children=False)
    fixed.accept("source")  # documentation
    common = dict(
        K1=fixed.number("K1", positive=True), tau_0_s=fixed.number("tau_0_s", nonnegative=True),
        tau_1_s=fixed.number("tau_1_s", nonnegative=True), omega_n_rad_s=fixed.number("omega_n_rad_s", positive=True),
        zeta_n=fixed.number("zeta_n", positive=True), rho=fixed.number("rho", nonnegative=True),
        display_gain=fixed.number("display_gain", positive=True),
    )
    fixed.refuse_unknown()
    settings = _experiment(experiment)
    cases = []
    for c in case_secs:
        num, den = c.get("num"), c.get("den")
        if not (isinstance(num, list) and isinstance(den, list) and num and den):
            raise ConfigError(f"{c.where}: 'num' and 'den' must be non-empty coefficient lists")
        num = [check_number(v, f"{c.where}: num") for v in num]
        den = [check_number(v, f"{c.where}: den") for v in den]
        if len(np.trim_zeros(num, "f")) > len(np.trim_zeros(den, "f")):
            raise ConfigError(f"{c.where}: controlled element is improper (num degree > den degree)")
        p1 = c.number("P1", nonnegative=True)
        if p1 > 1:
            raise ConfigError(f"{c.where}: P1 = {p1} is a probability and must be <= 1")
        params = StructuralParameters(
            k=c.integer("k", minimum=0), K_e=c.number("K_e"), K_edot=c.number("K_edot"), K2=c.number("K2"),
            P1=p1, T1_s=c.number("T1_s", positive=True), **common,
        )
        auto = c.get("gain", 1.0) == "auto"
        element = ControlledElement(c.name("name"), 1.0 if auto else c.number("gain", 1.0, positive=True),
                                    polynomial(num), polynomial(den))
        c.refuse_unknown()
        if auto:
            element = auto_gain(element, params)
        cases.append(HessCase(element.name, element, params))
    if not cases:
        raise ConfigError(f"{root.where}: no [[cases]]")
    return cases, settings


def _experiment(sec: Section) -> dict:
    """``[experiment]``: how each Table 1 case is flown (`simpilot.comparisons.hess.experiment`)."""
    poles = sec.get("filter_poles_rad_s")
    if not (isinstance(poles, list) and len(poles) == 2):
        raise ConfigError(f"{sec.where}: 'filter_poles_rad_s' must be [a, b] rad/s")
    settings = dict(
        dt_s=sec.number("dt_s", positive=True), period_s=sec.number("period_s", positive=True),
        run_in_s=sec.number("run_in_s", nonnegative=True), n_sines=sec.integer("n_sines", minimum=1),
        filter_poles_rad_s=[check_number(v, f"{sec.where}: filter_poles_rad_s", positive=True) for v in poles],
        band_power_fraction=sec.number("band_power_fraction", positive=True),
        runs_per_case=sec.integer("runs_per_case", minimum=1), dwell_1_s=_dwell(sec),
        dwell_0_min_s=sec.number("dwell_0_min_s", positive=True),
        remnant_variance_time_constant_s=sec.number("remnant_variance_time_constant_s", positive=True),
    )
    sec.refuse_unknown()
    return settings


def _dwell(sec: Section) -> tuple[float, float]:
    """``dwell_1_s = [min, max]``: the switch's position-1 dwell range (default the seed's 0.5-5 s)."""
    dwell = sec.get("dwell_1_s", [0.5, 5.0])
    if not (isinstance(dwell, list) and len(dwell) == 2):
        raise ConfigError(f"{sec.where}: 'dwell_1_s' must be [min, max] seconds")
    lo, hi = (check_number(v, f"{sec.where}: dwell_1_s") for v in dwell)
    return lo, hi


def _sight(sec: Section, context: PilotContext) -> SightRotation:
    """``[sight]``: the displays whose axes the sight's roll couples, the roll signal, and the other axis's
    target displacement the gains must tolerate (`rule.SightRotation`, rule step 5)."""
    sec.accept("source")
    names = {key: sec.string(key) for key in ("azimuth", "elevation")}
    for key, name in names.items():
        if name not in context.displays:
            raise ConfigError(f"{sec.where}: {key} {name!r} is not a display of the task; it has: "
                              f"{', '.join(context.displays)}")
    sight = SightRotation(names["azimuth"], names["elevation"], sec.string("roll"),
                          sec.number("displacement_deg", positive=True))
    sec.refuse_unknown()
    return sight


@dataclass(frozen=True)
class StructuralSettings:
    """What a task says of its structural pilot: the design rule and Table rows, the axes, the switch."""

    rule: DesignRule
    rows: dict[int, HessCase]
    axes: tuple[tuple[str, str], ...]  # (display, control)
    dwell_1_s: tuple[float, float]
    dwell_0_min_s: float
    remnant_variance_time_constant_s: float


def read_rows(sec: Section) -> dict[int, HessCase]:
    """The Table rows named in `rows`, keyed by their order k, from the structural-model data file."""
    cases, _ = read_cases(sec.path("table"))
    by_name = {c.name: c for c in cases}
    rows: dict[int, HessCase] = {}
    for name in sec.strings("rows"):
        if name not in by_name:
            raise ConfigError(f"{sec.where}: row {name!r} is not in {sec.string('table')}; known: {', '.join(by_name)}")
        row = by_name[name]
        if row.params.k in rows:
            raise ConfigError(f"{sec.where}: rows {rows[row.params.k].name!r} and {name!r} have the same order k")
        rows[row.params.k] = row
    if not rows:
        raise ConfigError(f"{sec.where}: 'rows' is empty")
    return rows


def read_settings(sec: Section, context: PilotContext, variant: str | None = None) -> StructuralSettings:
    no_variant("structural", variant)
    sec.accept("source")  # documentation
    axes = tuple((display, control) for _, display, control in read_axes(sec, context, "structural"))
    rule = DesignRule(
        rate_gain_fraction=sec.number("rate_gain_fraction", DesignRule.rate_gain_fraction, positive=True),
        slowest_mode_rad_s=sec.number("slowest_mode_rad_s", DesignRule.slowest_mode_rad_s, nonnegative=True),
        min_crossover_rad_s=sec.number("min_crossover_rad_s", DesignRule.min_crossover_rad_s, nonnegative=True),
        min_gain_margin_db=sec.number("min_gain_margin_db", DesignRule.min_gain_margin_db, nonnegative=True),
        min_phase_margin_deg=sec.number("min_phase_margin_deg", DesignRule.min_phase_margin_deg, nonnegative=True),
        sight=_sight(sec.section("sight"), context) if sec.has("sight") else None,
    )
    return StructuralSettings(
        rule=rule, rows=read_rows(sec), axes=axes, dwell_1_s=_dwell(sec),
        dwell_0_min_s=sec.number("dwell_0_min_s", 0.5, positive=True),
        remnant_variance_time_constant_s=sec.number("remnant_variance_time_constant_s", 10.0, positive=True),
    )
