"""Pictures of a sampled workspace: a top view and a side view, targets marked (matplotlib).

matplotlib is imported here only, through its object-oriented API (no pyplot, no global
state), and only when a plot is drawn.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._files import write_atomic

if TYPE_CHECKING:
    from .workspace import TargetCheck, Workspace

REACHABLE = "#1a9850"
UNREACHABLE = "#d73027"
POINTS = "#4575b4"


def workspace_png(
    ws: Workspace, targets: Sequence[TargetCheck] = (), title: str | None = None
) -> bytes:
    """The workspace plot as PNG bytes.

    Left: top view (x, y). Right: side view, the distance from the vertical line through
    the first joint against the height z. Reachable targets are green dots, unreachable
    ones red crosses joined to the closest point found (a hollow circle).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 5.2), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    top, side = fig.subplots(1, 2)
    pts = ws.points
    x0, y0 = float(ws.origin[0]), float(ws.origin[1])

    def radial(p: np.ndarray) -> np.ndarray:
        return np.asarray(np.hypot(p[..., 0] - x0, p[..., 1] - y0))

    size = 1.5 if len(pts) > 5000 else 4.0
    style = {"s": size, "c": POINTS, "alpha": 0.25, "linewidths": 0, "rasterized": True}
    top.scatter(pts[:, 0], pts[:, 1], **style)
    side.scatter(radial(pts), pts[:, 2], **style)
    top.plot([0.0], [0.0], marker="+", color="black", markersize=12, label="base frame")
    top.plot([x0], [y0], marker="o", color="black", markersize=4, fillstyle="none")
    side.axvline(0.0, color="black", linewidth=0.8, linestyle=":")
    side.axhline(0.0, color="black", linewidth=0.8)
    for check in targets:
        t, c = check.target, check.closest
        if check.reachable:
            top.plot(t[0], t[1], "o", color=REACHABLE, markersize=7, markeredgecolor="white")
            side.plot(radial(t), t[2], "o", color=REACHABLE, markersize=7, markeredgecolor="white")
            continue
        top.plot([t[0], c[0]], [t[1], c[1]], color=UNREACHABLE, linewidth=0.8)
        side.plot([radial(t), radial(c)], [t[2], c[2]], color=UNREACHABLE, linewidth=0.8)
        top.plot(t[0], t[1], "x", color=UNREACHABLE, markersize=9, markeredgewidth=2)
        side.plot(radial(t), t[2], "x", color=UNREACHABLE, markersize=9, markeredgewidth=2)
        top.plot(c[0], c[1], "o", color=UNREACHABLE, markersize=6, fillstyle="none")
        side.plot(radial(c), c[2], "o", color=UNREACHABLE, markersize=6, fillstyle="none")
    if targets:
        from matplotlib.lines import Line2D

        handles = [
            Line2D([], [], marker="o", linestyle="", color=REACHABLE, label="reachable target"),
            Line2D([], [], marker="x", linestyle="", color=UNREACHABLE, label="unreachable"),
            Line2D(
                [],
                [],
                marker="o",
                linestyle="",
                color=UNREACHABLE,
                fillstyle="none",
                label="closest point",
            ),
        ]
        top.legend(handles=handles, loc="upper right", fontsize=8, framealpha=0.8)
    top.set_title("top view")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    side.set_title("side view")
    side.set_xlabel("distance from the first joint's vertical [m]")
    side.set_ylabel("z [m]")
    for ax in (top, side):
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, linewidth=0.4, alpha=0.5)
    size_text = {3: f"volume ≈ {ws.volume:.3f} m³", 2: f"area ≈ {ws.area:.3f} m²"}
    fig.suptitle(
        f"{title or ws.frame}: reach {ws.reach:.3f} m, "
        f"{size_text.get(ws.dimension, f'{ws.dimension}-dimensional')}, "
        f"{ws.samples} samples"
    )
    out = io.BytesIO()
    fig.savefig(out, format="png")
    return out.getvalue()


def save_workspace_plot(
    path: str | Path,
    ws: Workspace,
    targets: Sequence[TargetCheck] = (),
    title: str | None = None,
) -> Path:
    """Draw the workspace plot and write it to ``path`` atomically (PNG)."""
    path = Path(path)
    write_atomic(path, workspace_png(ws, targets, title))
    return path
