"""What `simpilot predict --pilot structural` says of the designed axes and the loop checks."""

from __future__ import annotations

from ...plant import DesignPlant
from .block import StructuralAxesPilot


def report(pilot: StructuralAxesPilot, plant: DesignPlant, variant: str | None) -> list[str]:
    pred = pilot.prediction
    lines = ["  Hess structural pilot, parameters by the automatic rule:"]
    for i, d in enumerate(pilot.designs):
        p = d.params
        lines += [
            f"    {d.plant}: Table row {d.row!r} (k = {p.k}), sign {d.sign:+d}, T1 {p.T1_s:g} s, K2 {p.K2:g}, P1 {p.P1:g}",
            f"      K_e {p.K_e:.4g} (stable {d.K_e_range[0]:.4g}..{d.K_e_range[1]:.4g}), K_edot {p.K_edot:.4g} "
            f"(stable {d.K_edot_range[0]:.4g}..{d.K_edot_range[1]:.4g}"
            + (f"; both ranges hold with the target displaced {', '.join(d.displaced)} on the other axis" if d.displaced else "")
            + f"), equivalent gain K_p {d.equivalent_gain:.4g}",
            f"      averaged loop: crossover {d.crossover_rad_s:.3g} rad/s, phase margin {d.phase_margin_deg:.1f} deg, "
            f"plant slope there {d.slope:.2f}",
            f"      remnant: B_ii {pred.B[i, i]:.3g}, scaled by "
            + (f"the running error variance (closure {pred.error_variance[i]:.4g})" if pred.running[i]
               else f"the remnant-free error variance {pred.A[i]:.4g} (no closure)")]
    rates = ", ".join(f"{pos}: {r:.3g}" for pos, r in pilot.growth_rates.items())
    lines.append(f"  frozen-switch loop growth rates (1/s, modes faster than the rule's slowest): {rates}")
    return lines
