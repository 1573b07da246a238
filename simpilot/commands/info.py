"""`simpilot info FILE`: summarise a task, a linear-model or a JSBSim file, eigenvalues beside the printed ones."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..config import read_toml
from ..disturbances.sines import SinesDesign, crest_factor
from ..errors import SimpilotError
from ..linear.model_file import ModelFile, load_model_file, match_eigenvalues
from ..pilots import PILOTS
from ..data import resolve
from ..linear.modes import name_modes
from ..task import Task, load_task
from ..vehicles.jsbsim import JsbsimVehicle, load_jsbsim_vehicle
from ..vehicles.jsbsim.linearise import compare_fglinearization

#: the F-14 model's trim airspeed (Table B.1: U = 686 ft/s), to scale its modes
F14_AIRSPEED_FT_S = 686.0
#: the loop tick an aircraft file alone is shown at
JSBSIM_INFO_DT_S = 0.01


def print_model(mf: ModelFile) -> None:
    m = mf.model
    print(f"{mf.name}\n  source: {mf.source}\n  file: {mf.path}")
    n_u = len(m.inputs) - mf.n_exogenous
    print(f"  {len(m.states)} states, {n_u} inputs, {mf.n_exogenous} exogenous inputs, {len(m.noises)} noise inputs, "
          f"{len(m.outputs)} outputs")
    for label, group in (("states", m.states), ("inputs", m.inputs[:n_u]), ("exogenous", m.inputs[n_u:]),
                         ("noises", m.noises), ("outputs", m.outputs)):
        if group:
            print(f"  {label}: " + ", ".join(f"{s.name} [{s.unit}]" for s in group))
    eig = m.eigenvalues()
    if mf.reference_eigenvalues is None:
        print("  eigenvalues:")
        for e in sorted(eig, key=lambda z: -abs(z)):
            print(f"    {e.real:12.5g} {e.imag:+12.5g}j")
        return
    comp, printed = match_eigenvalues(eig, mf.reference_eigenvalues)
    print(f"  eigenvalues, rebuilt vs printed ({mf.reference_eigenvalues_source}):")
    print(f"    {'rebuilt':>26}  {'printed':>26}  error")
    for c, p in zip(comp, printed):
        err = f"rel {abs(c - p) / abs(p):.1e}" if abs(p) > 0.01 else f"abs {abs(c - p):.1e}"
        print(f"    {c.real:12.5g} {c.imag:+12.5g}j  {p.real:12.5g} {p.imag:+12.5g}j  {err}")


def _mode_rows(modes: list[tuple[complex, str]]) -> dict[str, list[complex]]:
    """Eigenvalues by mode name (upper half-plane only for complex pairs), in order of first appearance."""
    rows: dict[str, list[complex]] = {}
    for s, name in modes:
        if s.imag >= 0:
            rows.setdefault(name, []).append(s)
    return rows


def print_jsbsim(vehicle: JsbsimVehicle) -> None:
    """The trimmed condition, the design model's modes beside the F-14 model's (Fig C.3), and JSBSim's own
    FGLinearization beside these finite differences where it works (straight and level)."""
    spec, t = vehicle.spec, vehicle.trim
    c = spec.condition
    print(f"{spec.name}\n  source: {spec.source}\n  file: {spec.path}")
    print(f"  JSBSim aircraft {spec.aircraft}, FDM at {1 / vehicle.fdm_dt_s:g} Hz ({spec.substeps} step(s) per tick)")
    print(f"  condition: {c.altitude_ft:g} ft, {c.calibrated_airspeed_kt:g} KCAS ({t.true_airspeed_ft_s:.1f} ft/s true), "
          f"{c.load_factor:g} g {'left' if c.direction < 0 else 'right'} turn, bank {np.degrees(c.bank_rad):.2f} deg, "
          f"turn rate {t.turn_rate_rad_s:.4f} rad/s")
    print(f"  trim: {t.method}\n    residual {t.residual:.1e}, nz {t.nz_g:.3f} g, alpha {t.alpha_deg:.2f} deg, "
          f"beta {t.beta_deg:.3f} deg; commands " + ", ".join(f"{k.split('/')[-1]} {v:.4f}" for k, v in t.commands.items()))
    p = vehicle.target.parameters()
    print("  target: " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in p.items()
                                   if not isinstance(v, dict)))
    print(f"  reticle at mu {np.degrees(vehicle.reticle_rad[0]):.3f} deg, lambda {np.degrees(vehicle.reticle_rad[1]):.3f} deg "
          "(where the target sits at trim)")
    model = vehicle.design_model().system
    print(f"  design model (linearised about the trimmed turn): {len(model.states)} states "
          f"({', '.join(model.state_names)}), inputs {', '.join(model.input_names)}")
    ours = _mode_rows(name_modes(model, t.true_airspeed_ft_s))
    f14_file = load_model_file(resolve(Path("aircraft/f14_tracking.toml")))
    f14 = name_modes(f14_file.model, F14_AIRSPEED_FT_S)
    rebuilt, printed = match_eigenvalues(np.array([s for s, _ in f14]), f14_file.reference_eigenvalues)
    printed_of = {complex(r): complex(q) for r, q in zip(rebuilt, printed)}
    theirs = _mode_rows([(printed_of[s], name) for s, name in f14])
    print("  modes (names from the eigenvectors, a heuristic: simpilot/linear/modes.py), upper half-plane:")
    print(f"    {'mode':<34} {spec.aircraft + ' (JSBSim, linearised)':>30}   {'F-14 (Fig C.3, printed)':>30}")
    for name in [*ours, *(n for n in theirs if n not in ours)]:
        a, b = ours.get(name, []), theirs.get(name, [])
        for i in range(max(len(a), len(b))):
            left = f"{a[i].real:10.4g} {a[i].imag:+10.4g}j" if i < len(a) else ""
            right = f"{b[i].real:10.4g} {b[i].imag:+10.4g}j" if i < len(b) else ""
            print(f"    {name if i == 0 else '':<34} {left:>30}   {right:>30}")
    fgl, fd = compare_fglinearization(vehicle)
    matched, reference = match_eigenvalues(fd, fgl)
    print("  straight and level at the same altitude and airspeed: JSBSim FGLinearization vs simpilot's finite "
          "differences of the same FDM (speed law off):")
    for x, y in zip(matched, reference):
        print(f"    {y.real:12.5g} {y.imag:+12.5g}j  {x.real:12.5g} {x.imag:+12.5g}j  |diff| {abs(x - y):.1e}")


def print_sines(s: SinesDesign) -> None:
    print(f"  sum of {len(s.harmonics)} sines, T_m {s.period_s:g} s, total variance {s.variance:.4g} "
          f"(crest factor {crest_factor(s, np.random.default_rng(0).uniform(0, 2 * np.pi, len(s.harmonics))):.2f} "
          "for seed-0 phases):")
    print(f"    {'k':>4} {'omega rad/s':>12} {'amplitude':>10} {'band rad/s':>20}")
    for i, (k, w, a) in enumerate(zip(s.harmonics, s.omega_rad_s, s.amplitude)):
        band = f"{s.band_edges_rad_s[i]:.3f}-{s.band_edges_rad_s[i + 1]:.3f}"
        print(f"    {k:>4} {w:>12.4f} {a:>10.4f} {band:>20}")


def print_task(task: Task) -> None:
    print(f"{task.name}\n  file: {task.path}")
    print(f"  dt {task.dt_s:g} s, run-in {task.run_in_s:g} s, scoring window {task.measurement_s:g} s")
    d = task.disturbance
    f = task.shaping_filter
    print(f"  disturbance: {d.kind}; filter {d.filter_path.name} (states {', '.join(f.model.state_names)}), "
          f"output {d.output}, noise intensity {d.intensity:g}, variance {f.variance():.4g}")
    if f.n_noises == 1:
        print_sines(task.sines)
    else:
        components = task.sine_components
        print(f"  {f.n_noises} independent noise inputs; flown as sines (kind sum_of_sines): "
              f"{', '.join(c.output for c in components) or 'none (their outputs are still)'}, the rest as filtered noise")
        for c in components:
            print(f"  {c.output}:")
            print_sines(c.design)
    for derived in task.derived:
        how = ("sqrt(sum of squares of " + ", ".join(n for n, _ in derived.terms) + ")" if derived.root_sum_square
               else " + ".join(f"{c:g} {n}" for n, c in derived.terms))
        print(f"  signal {derived.signal.name} [{derived.signal.unit}] = {how}")
    print(f"  displays: {', '.join(task.displays)}")
    print(f"  controls: {', '.join(task.controls)}")
    print(f"  scores (RMS over the window): {', '.join(task.scores)}")
    print(f"  pilots: {', '.join(PILOTS)}")
    if task.variants:
        print("  variants (--variant NAME):")
        for name, description in task.variants:
            print(f"    {name:<30} {description}")
    vehicle = task.make_vehicle()
    if isinstance(vehicle, JsbsimVehicle):
        print_jsbsim(vehicle)
    else:
        print_model(load_model_file(task.vehicle_path))
    print_model(task.filter_file)


def main(args: argparse.Namespace) -> int:
    path = resolve(args.file)
    root, _ = read_toml(path)
    if root.has("task"):
        print_task(load_task(path))
    elif root.has("model"):
        print_model(load_model_file(path, has_noise=True))
    elif root.has("jsbsim"):
        print_jsbsim(load_jsbsim_vehicle(path, JSBSIM_INFO_DT_S))
    else:
        raise SimpilotError(f"{path}: neither a task ([task]), a linear-model ([model]) nor a JSBSim ([jsbsim]) file")
    return 0
