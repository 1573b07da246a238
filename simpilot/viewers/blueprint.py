"""The layout of a run in the Rerun viewer, the same for a replay and a live run: one row per shown
replica (its errors, controls and disturbance as time series, and its HUD), beside the 3-D pursuit when
the run has poses: a camera that follows the first shown replica's pursuer, and each aircraft's trail over
the last `TRAIL_S`. The time panel selects the scoring window."""

from __future__ import annotations

from typing import Sequence

import rerun.blueprint as rrb
from rerun.encodings import AbsoluteTimeRange

from .scene import PURSUIT_PATH, SCORES_PATH, TIMELINE, Panels, frame_path, run_series_path, series_path

#: the HUD view's half-width in reticle radii: the reticle moved by the disturbance, and the target about it
HUD_VIEW_RADII = 2.5
#: the rows a view shows unless replicas are chosen, and the most a live view streams
SHOWN_ROWS = 4
#: how much of each aircraft's path the 3-D view shows behind it, s
TRAIL_S = 20.0


def _row(panels: Panels, replica: int) -> rrb.Horizontal:
    views: list = [rrb.TimeSeriesView(origin=f"/{series_path(replica, panel)}", name=f"replica {replica}: {panel}")
                   for panel, _ in panels.groups]
    if panels.hud is not None:
        half = HUD_VIEW_RADII * panels.hud.reticle_radius_mil
        views.append(rrb.Spatial2DView(
            origin=f"/replica_{replica}/hud", name=f"replica {replica}: HUD (mil)",
            visual_bounds=rrb.VisualBounds2D(x_range=[-half, half], y_range=[-half, half])))
    return rrb.Horizontal(*views)


def blueprint(panels: Panels, replicas: Sequence[int], window_s: tuple[float, float] | None = None) -> rrb.Blueprint:
    """Rows for `replicas` (the run's numbers), and the 3-D pursuit of `panels.frames` when there are any; the
    scoring window `window_s` (from the run-in to the end, s) selected in the time panel."""
    bottom = [rrb.TimeSeriesView(origin=f"/{run_series_path(t)}", name=f"the run's {run_series_path(t).split('/')[-1]}")
              for t in panels.series]
    if panels.scores:
        bottom.append(rrb.TextDocumentView(origin=f"/{SCORES_PATH}", name="scores beside the prediction"))
    rows = rrb.Vertical(*(_row(panels, r) for r in replicas), *([rrb.Horizontal(*bottom)] if bottom else []))
    scored = window_s is not None and window_s[1] > window_s[0]  # a run shorter than its run-in has no window
    time_panel = rrb.TimePanel(timeline=TIMELINE, time_selection=AbsoluteTimeRange(
        min=int(round(window_s[0] * 1e9)), max=int(round(window_s[1] * 1e9))) if scored else None)
    if not panels.frames:
        return rrb.Blueprint(rows, time_panel)
    chased = next((f for f in panels.frames if f.startswith(f"replica_{replicas[0]}/") and not f.endswith("/target")),
                  panels.frames[0])
    trail = rrb.VisibleTimeRange(TIMELINE, start=rrb.TimeRangeBoundary.cursor_relative(seconds=-TRAIL_S),
                                 end=rrb.TimeRangeBoundary.cursor_relative())
    pursuit = rrb.Spatial3DView(origin=f"/{PURSUIT_PATH}", name=f"pursuit (ft): following {chased}",
                                eye_controls=rrb.EyeControls3D(tracking_entity=f"/{frame_path(chased)}"),
                                time_ranges=trail)
    return rrb.Blueprint(rrb.Horizontal(rows, pursuit, column_shares=[3, 2]), time_panel)
