"""The layout of a run in the Rerun viewer, the same for a replay and a live run: one row per shown
replica (its errors, controls and disturbance as time series, and its HUD), beside the 3-D pursuit when
the run has poses."""

from __future__ import annotations

from typing import Sequence

import rerun.blueprint as rrb

from .scene import PURSUIT_PATH, Panels, series_path

#: the HUD view's half-width in reticle radii: the reticle moved by the disturbance, and the target about it
HUD_VIEW_RADII = 2.5
#: the rows a view shows unless replicas are chosen, and the most a live view streams
SHOWN_ROWS = 4


def _row(panels: Panels, replica: int) -> rrb.Horizontal:
    views: list = [rrb.TimeSeriesView(origin=f"/{series_path(replica, panel)}", name=f"replica {replica}: {panel}")
                   for panel, _ in panels.groups]
    if panels.hud is not None:
        half = HUD_VIEW_RADII * panels.hud.reticle_radius_mil
        views.append(rrb.Spatial2DView(
            origin=f"/replica_{replica}/hud", name=f"replica {replica}: HUD (mil)",
            visual_bounds=rrb.VisualBounds2D(x_range=[-half, half], y_range=[-half, half])))
    return rrb.Horizontal(*views)


def blueprint(panels: Panels, replicas: Sequence[int]) -> rrb.Blueprint:
    """Rows for `replicas` (the run's numbers), and the 3-D pursuit of `panels.frames` when there are any."""
    rows = rrb.Vertical(*(_row(panels, r) for r in replicas))
    if not panels.frames:
        return rrb.Blueprint(rows)
    pursuit = rrb.Spatial3DView(origin=f"/{PURSUIT_PATH}", name="pursuit (ft)")
    return rrb.Blueprint(rrb.Horizontal(rows, pursuit, column_shares=[3, 2]))
