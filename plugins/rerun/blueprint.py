"""The default Rerun blueprint: the 3D field beside the learning curves and relevance plots."""

from __future__ import annotations

from typing import Any

from . import entities as paths


def default_blueprint() -> Any:
    """3D view of ``world`` on the left; fitness, relevance and active-set plots on the right."""
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="field", origin=paths.WORLD),
            rrb.Vertical(
                rrb.TimeSeriesView(name="fitness (centers, best so far)",
                                   contents=[f"{paths.CENTER}/**", f"{paths.BEST}/**"]),
                rrb.TimeSeriesView(name="fitness of every evaluation", origin=paths.FITNESS),
                rrb.TimeSeriesView(name="relevance (Fig. 6)", origin=paths.RELEVANCE),
                rrb.Tabs(
                    rrb.TimeSeriesView(name="active set |J|", origin=paths.ACTIVE),
                    rrb.TimeSeriesView(name="contiguity |P_v|", origin=paths.CLUSTER),
                    rrb.TextLogView(name="log", origin=paths.LOG),
                ),
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=paths.EVALUATION),
        collapse_panels=False,
    )
