"""``[pilots.ocm]`` of a task file -> `OcmParameters` (seed 000 Table 4.1 and Sec. 4 variants)."""

from __future__ import annotations

from ...config import Section
from ...errors import ConfigError
from ...signals import refuse_repeats
from ..context import PilotContext
from .solver import Display, OcmParameters, db_to_ratio


def read_parameters(sec: Section, context: PilotContext, variant: str | None = None) -> OcmParameters:
    """The baseline entries of ``[pilots.ocm]`` (``in_baseline = false`` ones left out); cost weights
    are 1 / limit^2. `variant` names a ``[pilots.ocm.variants.NAME]`` table whose entries change the
    baseline (extra cue displays, thresholds)."""
    attention = sec.section("attention")
    displays, weights = [], {}
    groups = {}
    for d in sec.sections("displays"):
        if not d.data.get("in_baseline", True):
            continue
        name = d.string("name")
        group = d.string("attention_group")
        groups.setdefault(group, []).append(name)
        displays.append(Display(name, "visual", attention.number(group, positive=True), d.number("threshold", 0.0, nonnegative=True)))
        if d.has("limit"):
            weights[name] = 1.0 / d.number("limit", positive=True) ** 2
    total = sum(attention.number(g) for g in groups)
    if abs(total - 1.0) > 1e-9:
        raise ConfigError(f"{attention.where}: visual attention fractions sum to {total:g}, not 1")
    controls, r, tn = [], [], []
    for c in sec.sections("controls"):
        if not c.data.get("in_baseline", True):
            continue
        controls.append(c.string("name"))
        r.append(1.0 / c.number("limit", positive=True) ** 2)
        tn.append(c.number("motor_time_constant_s", positive=True))
    if tuple(controls) != context.controls:
        raise ConfigError(f"{sec.where}: OCM controls {controls} differ from the task's {list(context.controls)}")
    params = OcmParameters(
        displays=tuple(displays),
        output_weights=weights,
        controls=tuple(controls),
        control_weights=tuple(r),
        motor_time_constants_s=tuple(tn),
        delay_s=sec.number("delay_s", positive=True),
        observation_noise_ratio=db_to_ratio(sec.number("observation_noise_ratio_db")),
        motor_noise_ratio=db_to_ratio(sec.number("motor_noise_ratio_db")),
    )
    if variant is not None:
        variants = sec.section("variants", default_empty=True)
        if not variants.has(variant):
            raise ConfigError(f"unknown OCM variant {variant!r}; known: {', '.join(variants.data) or 'none'}")
        params = apply_variant(params, variants.section(variant))
    try:
        refuse_repeats([d.name for d in params.displays], "OCM display")
    except ConfigError as exc:
        raise ConfigError(f"{sec.where}: {exc}") from None
    return params


def apply_variant(params: OcmParameters, var: Section) -> OcmParameters:
    """Extra cue displays (``[[cues]]``: name, modality, threshold; attention 1 each: no sharing
    outside the visual modality) and visual thresholds (``thresholds = {display = value}``)."""
    displays = list(params.displays)
    if var.has("thresholds"):
        th = var.section("thresholds").numbers_except(())
        names = {d.name for d in displays}
        bad = [n for n in th if n not in names]
        if bad:
            raise ConfigError(f"{var.where}: thresholds for unknown displays {bad}")
        displays = [Display(d.name, d.modality, d.attention, th.get(d.name, d.threshold)) for d in displays]
    for cue in var.sections("cues"):
        modality = cue.string("modality")
        if modality == "visual":
            raise ConfigError(f"{cue.where}: extra cues must come from another modality than 'visual'")
        displays.append(Display(cue.string("name"), modality, 1.0, cue.number("threshold", 0.0, nonnegative=True)))
    return params.replace(displays=tuple(displays))
