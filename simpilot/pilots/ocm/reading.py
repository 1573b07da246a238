"""``[pilots.ocm]`` of a task file -> `OcmParameters` (seed 000 Table 4.1 and Sec. 4 variants)."""

from __future__ import annotations

from ...config import Section, did_you_mean, label
from ...errors import ConfigError
from ...signals import refuse_repeats
from ..context import PilotContext
from .solver import Display, OcmParameters, db_to_ratio


def read_parameters(sec: Section, context: PilotContext, variant: str | None = None) -> OcmParameters:
    """The baseline entries of ``[pilots.ocm]`` (``in_baseline = false`` ones checked, then left out); cost
    weights are 1 / limit^2. `variant` names a ``[pilots.ocm.variants.NAME]`` table whose entries change the
    baseline (extra cue displays, thresholds); every variant is checked."""
    sec.accept("source", "attention_table_4_1")  # documentation: provenance, Table 4.1's first attention split
    attention, display_secs, control_secs = sec.section("attention"), sec.sections("displays"), sec.sections("controls")
    sec_variants = sec.section("variants", default_empty=True)
    delay_s = sec.number("delay_s", positive=True)
    observation_db, motor_db = sec.number("observation_noise_ratio_db"), sec.number("motor_noise_ratio_db")
    sec.refuse_unknown(children=False)
    displays, weights = [], {}
    groups = {}
    for d in display_secs:
        name, group = d.name("name"), d.name("attention_group")
        threshold = d.number("threshold", 0.0, nonnegative=True)
        limit = d.number("limit", positive=True) if d.has("limit") else None
        attention.accept(group)  # a group of displays left out of the baseline may be given too
        in_baseline = d.boolean("in_baseline", True)
        d.refuse_unknown()
        if not in_baseline:
            continue
        groups.setdefault(group, []).append(name)
        displays.append(Display(name, "visual", attention.number(group, positive=True), threshold))
        if limit is not None:
            weights[name] = 1.0 / limit ** 2
    total = sum(attention.number(g) for g in groups)
    if abs(total - 1.0) > 1e-9:
        raise ConfigError(f"{attention.where}: visual attention fractions sum to {total:g}, not 1")
    controls, r, tn = [], [], []
    for c in control_secs:
        name, limit = c.name("name"), c.number("limit", positive=True)
        time_constant = c.number("motor_time_constant_s", positive=True)
        in_baseline = c.boolean("in_baseline", True)
        c.refuse_unknown()
        if in_baseline:
            controls.append(name)
            r.append(1.0 / limit ** 2)
            tn.append(time_constant)
    if tuple(controls) != context.controls:
        raise ConfigError(f"{sec.where}: OCM controls {controls} differ from the task's {list(context.controls)}")
    params = OcmParameters(
        displays=tuple(displays),
        output_weights=weights,
        controls=tuple(controls),
        control_weights=tuple(r),
        motor_time_constants_s=tuple(tn),
        delay_s=delay_s,
        observation_noise_ratio=db_to_ratio(observation_db),
        motor_noise_ratio=db_to_ratio(motor_db),
    )
    variants = {name: apply_variant(params, sec_variants.section(name)) for name in sec_variants.data}
    if variant is not None:
        if variant not in variants:
            raise ConfigError(f"unknown OCM variant {variant!r}; known: {', '.join(map(label, variants)) or 'none'}"
                              f"{did_you_mean(variant, variants)}")
        params = variants[variant]
    try:
        refuse_repeats([d.name for d in params.displays], "OCM display")
    except ConfigError as exc:
        raise ConfigError(f"{sec.where}: {exc}") from None
    return params


def apply_variant(params: OcmParameters, var: Section) -> OcmParameters:
    """Extra cue displays (``[[cues]]``: name, modality, threshold; attention 1 each: no sharing
    outside the visual modality) and visual thresholds (``thresholds = {display = value}``)."""
    displays = list(params.displays)
    cues, thresholds = var.sections("cues"), var.section("thresholds", default_empty=True)
    var.refuse_unknown(children=False)
    th = thresholds.numbers_except(())
    bad = [n for n in th if n not in {d.name for d in displays}]
    if bad:
        raise ConfigError(f"{var.where}: thresholds for unknown displays {bad}")
    displays = [Display(d.name, d.modality, d.attention, th.get(d.name, d.threshold)) for d in displays]
    for cue in cues:
        modality = cue.string("modality")
        if modality == "visual":
            raise ConfigError(f"{cue.where}: extra cues must come from another modality than 'visual'")
        displays.append(Display(cue.name("name"), modality, 1.0, cue.number("threshold", 0.0, nonnegative=True)))
        cue.refuse_unknown()
    return params.replace(displays=tuple(displays))
