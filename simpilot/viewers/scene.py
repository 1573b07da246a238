"""A run drawn in one Rerun recording: which signals go in which panel, where each is in the entity tree,
the static drawings (the HUD's reticle, the aircraft) and blocks of ticks sent as columns.

Entities (R the run's replica number, on the timeline ``sim_time``):

* ``replica_R/errors``, ``replica_R/controls``, ``replica_R/disturbance``: Scalars, one value per signal of
  the panel in each row (a row per tick costs a row id and a time: one row for a panel's signals keeps a
  recording of a big batch half the size), named by a static SeriesLines;
* ``replica_R/hud/target`` and ``replica_R/hud/reticle``: the person's head-up display as the task's
  ``[hud]`` table places it (`cockpit.hud_spec`), in mil in the boresight frame (x right, elevation drawn up):
  the target symbol (Points2D) at the line of sight, and the reticle (its static circle, ticks and pipper)
  moved by a translation over time to the disturbance's elevation; where the task draws them, the predictor
  symbol (``hud/predictor``, Points2D) and the horizon (``hud/horizon``, a LineStrips2D through the point
  `pitch` below the boresight, tilted by `bank`, trims added, as the person's HUD draws it);
* ``pursuit/replica_R/FRAME`` (the log's pose frames): Transform3D over time (ft, x north, y west, z up)
  of a static aircraft drawn in its body axes (x forward, y left, z up); ``pursuit/trails/replica_R/FRAME``
  its position at every tick (Points3D), which the 3-D view shows over the last seconds as a trail;
* ``run/stick``, ``run/timing`` (the log's series: a person's raw stick and its device, the real-time
  lateness and overruns of every tick): Scalars, one value per field; ``run/scores`` (a replay's): the run's
  RMS scores over the scoring window beside its pilot's prediction (TextDocument, markdown).
"""

from __future__ import annotations

import os
import sys
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..cockpit.hud_spec import MIL_PER_DEG, HudSpec
from ..errors import SimpilotError

APPLICATION_ID = "simpilot"
TIMELINE = "sim_time"
PURSUIT_PATH = "pursuit"
TRAILS_PATH = f"{PURSUIT_PATH}/trails"
SCORES_PATH = "run/scores"
#: how long a viewer may take to take the first data before it is reported unreachable
VIEWER_TIMEOUT_S = 10.0


def recording_name(task: str, pilot: str, seed: int | str, variant: str | None = None, operator: str = "model") -> str:
    """``f14_tracking / ocm / seed 3 / model`` (``f14_tracking (motion) / ...`` for a variant): `task` the task
    file's stem, `operator` who flew it (model, person, or virtual: a model pilot through the virtual stick)."""
    return f"{task}{f' ({variant})' if variant else ''} / {pilot} / seed {seed} / {operator}"


@dataclass(frozen=True)
class Panels:
    """The time-series panels of each replica's row (signal names), and the pose frames of the 3-D view."""

    errors: tuple[str, ...]
    controls: tuple[str, ...]
    disturbance: tuple[str, ...]
    frames: tuple[str, ...] = ()  # "replica_R/FRAME"
    hud: HudSpec | None = None    # the task's head-up display, drawn when its signals are there
    series: tuple[str, ...] = ()  # the log's series topics (`mcap_log.Series`): one panel each
    scores: tuple[str, ...] = ()  # the scored signals a replay's text panel sets beside the prediction

    @classmethod
    def of(cls, scores: Sequence[str], controls: Sequence[str], disturbance: Sequence[str],
           available: Sequence[str] | None = None, frames: Sequence[str] = (), hud: HudSpec | None = None) -> Panels:
        """The errors are the scored signals that are not controls; every list keeps only what is
        `available` (default: everything named), and the gunsight HUD is drawn only when its signals are (a hover
        task's display is not drawn: its position errors and attitudes are in the panels)."""
        have = set(scores) | set(controls) | set(disturbance) if available is None else set(available)
        hud = hud if isinstance(hud, HudSpec) else None
        kept_controls = tuple(n for n in controls if n in have)
        errors = tuple(n for n in scores if n in have and n not in kept_controls)
        drawn = hud if hud is not None and (available is None or set(hud.signals) <= have) else None
        return cls(errors, kept_controls, tuple(n for n in disturbance if n in have and n not in errors + kept_controls),
                   tuple(frames), drawn)

    @property
    def groups(self) -> tuple[tuple[str, tuple[str, ...]], ...]:
        """(panel, signals) of the non-empty time-series panels."""
        return tuple((g, names) for g, names in (("errors", self.errors), ("controls", self.controls),
                                                  ("disturbance", self.disturbance)) if names)

    @property
    def signals(self) -> tuple[str, ...]:
        """Every signal drawn: the panels', then the HUD's (`HudSpec.signals`)."""
        hud = self.hud.signals if self.hud is not None else ()
        return tuple(dict.fromkeys(self.errors + self.controls + self.disturbance + hud))


def series_path(replica: int, panel: str) -> str:
    return f"replica_{replica}/{panel}"


def target_path(replica: int) -> str:
    return f"replica_{replica}/hud/target"


def reticle_path(replica: int) -> str:
    return f"replica_{replica}/hud/reticle"


def hud_path(replica: int, symbol: str) -> str:
    return f"replica_{replica}/hud/{symbol}"


def run_series_path(topic: str) -> str:
    """``/simpilot/stick`` -> ``run/stick``."""
    return f"run/{topic.rsplit('/', 1)[-1]}"


def frame_path(frame: str) -> str:
    return f"{PURSUIT_PATH}/{frame}"


def trail_path(frame: str) -> str:
    return f"{TRAILS_PATH}/{frame}"


def time_column(time_s: np.ndarray) -> rr.TimeColumn:
    """Sim times, rounded to the ns as the log's own timestamps."""
    return rr.TimeColumn(TIMELINE, duration=np.round(np.asarray(time_s) * 1e9).astype(np.int64).astype("timedelta64[ns]"))


def new_recording(name: str) -> rr.RecordingStream:
    """A recording of its own (not the process's global one), named `name`, for application "simpilot"."""
    recording = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4())
    recording.send_recording_name(name)
    return recording


def spawn_viewer(recording: rr.RecordingStream, blueprint: rrb.Blueprint) -> None:
    """Start a native Rerun viewer and stream `recording` to it (the venv's ``rerun`` if there is one); on
    Linux without a display, one error at once (the viewer would fail after seconds of its own messages)."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise SimpilotError("no display for the Rerun viewer (neither DISPLAY nor WAYLAND_DISPLAY is set)")
    beside = Path(sys.executable).with_name("rerun")
    try:
        rr.spawn(recording=recording, default_blueprint=blueprint,
                 executable_path=str(beside) if beside.is_file() else None)
    except RuntimeError as exc:  # no viewer executable
        raise SimpilotError(f"the Rerun viewer could not be started ({str(exc).splitlines()[0]})") from None
    reach(recording, "the spawned Rerun viewer (no display?)")


def reach(recording: rr.RecordingStream, viewer: str, timeout_s: float = VIEWER_TIMEOUT_S) -> None:
    """Wait until what was sent reached `viewer` (a viewer or a file); a SimpilotError naming it when it
    cannot be reached."""
    try:
        recording.flush(timeout_sec=timeout_s)
    except RuntimeError as exc:
        raise SimpilotError(f"nothing reached {viewer}: {exc}") from None


def _reticle_strips(hud: HudSpec) -> list[np.ndarray]:
    """The reticle in mil about its centre: its circle and, on both axes, a tick every `tick_mil`."""
    angle = np.linspace(0, 2 * np.pi, 121)
    strips = [hud.reticle_radius_mil * np.stack([np.cos(angle), np.sin(angle)], axis=1)]
    half = 0.15 * hud.tick_mil
    for at in np.arange(hud.tick_mil, hud.reticle_radius_mil, hud.tick_mil):
        for sign in (-1, 1):
            strips.append(np.array([[sign * at, -half], [sign * at, half]]))
            strips.append(np.array([[-half, sign * at], [half, sign * at]]))
    return strips


#: an aircraft in body axes (ft): fuselage and wing boxes, and an arrow out of the nose
_BODY_CENTERS, _BODY_HALF_SIZES = [[0.0, 0.0, 0.0], [-3.0, 0.0, 0.0]], [[20.0, 2.5, 2.5], [6.0, 13.5, 0.5]]
_PURSUER_COLOR, _TARGET_COLOR = (80, 160, 255), (255, 90, 70)
_PREDICTOR_COLOR, _HORIZON_COLOR = (255, 90, 220), (90, 170, 255)
_SERIES_COLORS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75))


def _horizons(hud: HudSpec, signals: Mapping[str, np.ndarray], row: int, n: int) -> np.ndarray:
    """(n, 2, 2): each tick's horizon, mil, y down: through the point `pitch` below the boresight along the
    bank-tilted vertical, as `cockpit.hud.Hud` draws it, out to the view's edges."""
    bank = np.radians((signals[hud.bank][row] if hud.bank else np.zeros(n)) + hud.bank_trim_deg)
    pitch = ((signals[hud.pitch][row] if hud.pitch else np.zeros(n)) + hud.pitch_trim_deg) * MIL_PER_DEG
    along = np.stack([np.cos(bank), -np.sin(bank)], axis=1)
    foot = np.stack([np.sin(bank), np.cos(bank)], axis=1) * pitch[:, None]
    reach_mil = 4 * hud.reticle_radius_mil
    return np.stack([foot - reach_mil * along, foot + reach_mil * along], axis=1)


class Scene:
    """Draws a run into `recording`: the statics once (`send_static`), then blocks of ticks (`send`)."""

    def __init__(self, recording: rr.RecordingStream, panels: Panels):
        self.recording, self.panels = recording, panels

    def send_static(self, replicas: Sequence[int]) -> None:
        """Each replica's series names and target symbol, the reticle (when the HUD is drawn), the aircraft."""
        rec = self.recording
        for r in replicas:
            for panel, names in self.panels.groups:
                colors = [_SERIES_COLORS[i % len(_SERIES_COLORS)] for i in range(len(names))]
                rec.log(series_path(r, panel), rr.SeriesLines(names=names, colors=colors), static=True)
        hud = self.panels.hud
        if hud is not None:
            strips = _reticle_strips(hud) if not hud.compensatory else [  # a compensatory display's fixed reference
                np.array([[-hud.reticle_radius_mil, 0.0], [hud.reticle_radius_mil, 0.0]])]
            for r in replicas:
                rec.log(reticle_path(r), rr.LineStrips2D(strips, radii=0.3, colors=(0, 220, 0)), static=True)
                rec.log(f"{reticle_path(r)}/pipper", rr.Points2D([[0.0, 0.0]], radii=1.0, colors=(0, 220, 0)),
                        static=True)
                rec.log(target_path(r), rr.Points2D.from_fields(radii=3.0, colors=_TARGET_COLOR), static=True)
                if hud.predictor_elevation:
                    rec.log(hud_path(r, "predictor"), rr.Points2D.from_fields(radii=2.5, colors=_PREDICTOR_COLOR),
                            static=True)
                if hud.attitude:
                    rec.log(hud_path(r, "horizon"), rr.LineStrips2D.from_fields(radii=0.4, colors=_HORIZON_COLOR),
                            static=True)
        if self.panels.frames:
            rec.log(PURSUIT_PATH, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
            for frame in self.panels.frames:
                color = _TARGET_COLOR if frame.endswith("/target") else _PURSUER_COLOR
                rec.log(frame_path(frame), rr.Boxes3D(centers=_BODY_CENTERS, half_sizes=_BODY_HALF_SIZES,
                                                      colors=color), static=True)
                rec.log(f"{frame_path(frame)}/nose", rr.Arrows3D(origins=[[20.0, 0.0, 0.0]], vectors=[[40.0, 0.0, 0.0]],
                                                                 colors=color), static=True)
                rec.log(trail_path(frame), rr.Points3D.from_fields(radii=2.0, colors=color), static=True)

    def send_text(self, path: str, markdown: str) -> None:
        self.recording.log(path, rr.TextDocument(markdown, media_type=rr.MediaType.MARKDOWN), static=True)

    def send_series(self, topic: str, columns: Mapping[str, np.ndarray]) -> None:
        """A series of the log (`LogStream.series`: time_s and its fields) as one panel's Scalars."""
        names = [n for n in columns if n != "time_s"]
        path = run_series_path(topic)
        self.recording.log(path, rr.SeriesLines(names=names, colors=[_SERIES_COLORS[i % len(_SERIES_COLORS)]
                                                                    for i in range(len(names))]), static=True)
        values = np.stack([columns[n] for n in names], axis=1)
        self.recording.send_columns(path, indexes=[time_column(columns["time_s"])], columns=rr.Scalars.columns(
            scalars=values.ravel()).partition(np.full(len(values), len(names))))

    def send(self, time_s: np.ndarray, replicas: Sequence[int], signals: Mapping[str, np.ndarray],
             poses: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]]) -> None:
        """Ticks at `time_s` (n,): signals[name] is (len(replicas), n) with rows in `replicas`' order
        (every panel signal); poses[frame] is (time_s, translation (m, 3), quaternion (m, 4) x, y, z, w)."""
        rec, times = self.recording, [time_column(time_s)]
        for row, r in enumerate(replicas):
            for panel, names in self.panels.groups:
                values = np.stack([signals[name][row] for name in names], axis=1)  # (n, signals)
                rec.send_columns(series_path(r, panel), indexes=times, columns=rr.Scalars.columns(
                    scalars=values.ravel()).partition(np.full(len(values), len(names))))
            if self.panels.hud is not None:  # y down in Rerun's 2-D views: elevation negated
                hud = self.panels.hud
                azimuth, elevation, reticle = (signals[n][row] * MIL_PER_DEG if n else np.zeros(len(time_s))
                                               for n in (hud.target_azimuth, hud.target_elevation, hud.reticle_elevation))
                rec.send_columns(target_path(r), indexes=times,
                                 columns=rr.Points2D.columns(positions=np.stack([azimuth, -elevation], axis=1)))
                rec.send_columns(reticle_path(r), indexes=times, columns=rr.Transform3D.columns(
                    translation=np.stack([np.zeros_like(reticle), -reticle, np.zeros_like(reticle)], axis=1)))
                if hud.predictor_elevation:
                    az = signals[hud.predictor_azimuth][row] if hud.predictor_azimuth else np.zeros(len(time_s))
                    rec.send_columns(hud_path(r, "predictor"), indexes=times, columns=rr.Points2D.columns(
                        positions=np.stack([az, -signals[hud.predictor_elevation][row]], axis=1) * MIL_PER_DEG))
                if hud.attitude:
                    rec.send_columns(hud_path(r, "horizon"), indexes=times, columns=rr.LineStrips2D.columns(
                        strips=_horizons(hud, signals, row, len(time_s))).partition(np.ones(len(time_s), dtype=int)))
        for frame, (t_s, translation, quaternion) in poses.items():
            rec.send_columns(frame_path(frame), indexes=[time_column(t_s)],
                             columns=rr.Transform3D.columns(translation=translation, quaternion=quaternion))
            rec.send_columns(trail_path(frame), indexes=[time_column(t_s)],
                             columns=rr.Points3D.columns(positions=translation))
