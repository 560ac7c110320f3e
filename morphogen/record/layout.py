"""The default blueprint shipped in every recording (imported only when recording).

Left, the embryo: a 3D view (2D for 2D genomes) of ``/cells`` and ``/links``.
Right, on top, tabs of time series: counts (``/metrics/cells``, ``links``,
``divisions``), ``/metrics/energy`` and ``/metrics/stage_ms/*``; below, tabs
of the per-stage text log ``/log``, the ablation events ``/events`` and the
genome ``/genome``; cells an ablation removed (``/events/removed``) show in
the embryo view. The blueprint and selection panels start collapsed; the
time panel shows the ``step`` timeline.
"""

from __future__ import annotations

from typing import Any


def default_blueprint(dim: int) -> Any:
    """The default ``rerun.blueprint.Blueprint`` of a recording in ``dim`` dimensions."""
    import rerun.blueprint as rrb

    embryo_view = rrb.Spatial3DView if dim == 3 else rrb.Spatial2DView
    embryo = embryo_view(name="embryo", origin="/",
                         contents=["/cells", "/links", "/events/removed"])
    metrics = rrb.Tabs(
        rrb.TimeSeriesView(name="counts", origin="/metrics",
                           contents=["/metrics/cells", "/metrics/links",
                                     "/metrics/divisions"]),
        rrb.TimeSeriesView(name="energy", origin="/metrics", contents=["/metrics/energy"]),
        rrb.TimeSeriesView(name="stage ms", origin="/metrics/stage_ms"),
    )
    texts = rrb.Tabs(rrb.TextLogView(name="log", origin="/log"),
                     rrb.TextLogView(name="events", origin="/events"),
                     rrb.TextDocumentView(name="genome", origin="/genome"))
    return rrb.Blueprint(
        rrb.Horizontal(embryo, rrb.Vertical(metrics, texts), column_shares=[3, 2]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="expanded", timeline="step"),
        auto_views=False,
    )
