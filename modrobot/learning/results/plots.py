"""Plots of training runs and evaluations (matplotlib, written as PNG atomically)."""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..._files import write_atomic
from .evaluate import EvalResult

COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf")


def _figure(*args: Any, **kwargs: Any) -> tuple[Any, Any]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(*args, **kwargs)


def _save(fig: Any, path: Path) -> None:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    write_atomic(Path(path), buf.getvalue())


def _float(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def plot_learning_curves(
    runs: Mapping[str, Sequence[Mapping[str, Any]]], path: Path, title: str = "Learning curves"
) -> None:
    """Evaluated worst-task and mean final distance [mm, log scale] against env steps.

    Args:
        runs: Metrics rows (``metrics.csv``) by run label.
        path: PNG to write.
    """
    fig, ax = _figure(figsize=(7.5, 4.2))
    for i, (label, rows) in enumerate(runs.items()):
        steps = np.array([_float(r["env_steps"]) for r in rows])
        worst = np.array([_float(r["eval_worst_mm"]) for r in rows])
        mean = np.array([_float(r["eval_mean_mm"]) for r in rows])
        ok = np.isfinite(worst)
        color = COLORS[i % len(COLORS)]
        ax.plot(steps[ok], worst[ok], color=color, lw=1.8, label=f"{label}: worst task")
        ax.plot(steps[ok], mean[ok], color=color, lw=1.0, ls="--", label=f"{label}: mean")
    _finish_distance_plot(fig, ax, path, title, "final distance to target [mm]")


def plot_trajectories(
    result: EvalResult,
    path: Path,
    logo: Mapping[str, tuple[float, float]],
    box: tuple[tuple[float, float], tuple[float, float]] | None = None,
    episodes: int = 4,
) -> None:
    """End-effector paths seen from above, one panel per configuration, logo points marked."""
    configs: dict[str, list[str]] = {}
    for task in result.episodes:
        configs.setdefault(task.split("_")[0], []).append(task)
    fig, axes = _figure(1, len(configs), figsize=(5.2 * len(configs), 4.8), squeeze=False)
    for ax, (config, tasks) in zip(axes[0], configs.items(), strict=True):
        if box is not None:
            (x0, x1), (y0, y1) = box
            ax.add_patch(_rectangle((x0, y0), x1 - x0, y1 - y0))
        for name, (x, y) in logo.items():
            ax.plot(x, y, marker="+", color="black", ms=9)
            ax.annotate(name, (x, y), textcoords="offset points", xytext=(5, 4), fontsize=8)
        for j, task in enumerate(tasks):
            color = COLORS[j % len(COLORS)]
            for k, ep in enumerate(result.episodes[task][:episodes]):
                ax.plot(
                    ep.ee[:, 0],
                    ep.ee[:, 1],
                    color=color,
                    lw=0.9,
                    alpha=0.8,
                    label=task if k == 0 else None,
                )
                ax.plot(ep.ee[-1, 0], ep.ee[-1, 1], "o", color=color, ms=3)
            target = result.episodes[task][0].target
            ax.plot(target[0], target[1], marker="x", color=color, ms=10, mew=2)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"{config}: end-effector paths (top view)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    _save(fig, path)


def _rectangle(xy: tuple[float, float], w: float, h: float) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle(xy, w, h, fill=False, ls="--", lw=0.8, color="grey")


def plot_subpolicies(result: EvalResult, path: Path, episodes: int = 6) -> None:
    """The sub-policy in use over each episode's steps: one panel per task, one row per
    episode, one colour per sub-policy (the key below the panels)."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    tasks = list(result.episodes)
    k = max(int(ep.subpolicies.max()) for eps in result.episodes.values() for ep in eps) + 1
    palette = plt.get_cmap("tab10" if k <= 10 else "tab20")
    colors = [palette(i % palette.N) for i in range(k)]
    cmap = ListedColormap(colors)
    norm = BoundaryNorm(np.arange(-0.5, k), k)
    fig, axes = _figure(
        len(tasks),
        1,
        figsize=(8, 0.9 * len(tasks) + 1.3),
        squeeze=False,
        sharex=True,
        layout="constrained",
    )
    for ax, task in zip(axes[:, 0], tasks, strict=True):
        rows = np.stack([ep.subpolicies for ep in result.episodes[task][:episodes]])
        ax.imshow(rows, aspect="auto", interpolation="nearest", cmap=cmap, norm=norm)
        ax.set_yticks([])
        ax.set_ylabel(task, rotation=0, ha="right", va="center", fontsize=8)
        ax.tick_params(labelbottom=False)
    axes[-1, 0].tick_params(labelbottom=True)
    axes[-1, 0].set_xlabel("control step")
    axes[0, 0].set_title("sub-policy chosen by the master, per episode (one row each)")
    fig.legend(
        handles=[Patch(color=colors[i], label=f"sub-policy {i}") for i in range(k)],
        loc="outside lower center",
        ncols=min(k, 6),
        fontsize=8,
        frameon=False,
    )
    _save(fig, path)


def plot_seed_curves(
    groups: Mapping[str, Sequence[Sequence[Mapping[str, Any]]]],
    path: Path,
    title: str = "Learning curves",
    reference: tuple[float, float] | None = None,
    reference_label: str = "reference",
) -> None:
    """Worst-task final distance [mm, log scale] against env steps: for each group (an
    algorithm), the median over its runs (seeds) and the band between best and worst.

    Args:
        groups: Metrics rows of each run, by group label.
        path: PNG to write.
        reference: A band of published results to draw, (low, high) [mm].
    """
    fig, ax = _figure(figsize=(7.5, 4.2))
    if reference is not None:
        ax.axhspan(*reference, color="grey", alpha=0.15, lw=0)
        ax.text(
            0.99,
            reference[1],
            reference_label,
            transform=ax.get_yaxis_transform(),
            ha="right",
            va="bottom",
            fontsize=8,
            color="dimgrey",
        )
    for i, (label, runs) in enumerate(groups.items()):
        curves = []
        for rows in runs:
            pts = [(_float(r["env_steps"]), _float(r["eval_worst_mm"])) for r in rows]
            curves.append(np.array([p for p in pts if np.isfinite(p[1])]))
        grid = np.linspace(max(c[0, 0] for c in curves), min(c[-1, 0] for c in curves), 200)
        logs = np.stack([np.interp(grid, c[:, 0], np.log(c[:, 1])) for c in curves])
        color = COLORS[i % len(COLORS)]
        ax.plot(
            grid,
            np.exp(np.median(logs, 0)),
            color=color,
            lw=1.8,
            label=f"{label} (median of {len(runs)})",
        )
        ax.fill_between(
            grid, np.exp(logs.min(0)), np.exp(logs.max(0)), color=color, alpha=0.2, lw=0
        )
    _finish_distance_plot(fig, ax, path, title, "worst task's final distance [mm]")


def _finish_distance_plot(fig: Any, ax: Any, path: Path, title: str, ylabel: str) -> None:
    """Log-scale distance axis with the 1 mm and 5 mm levels, against env steps; saved."""
    ax.set_yscale("log")
    for level in (1.0, 5.0):
        ax.axhline(level, color="grey", lw=0.8, ls=":")
    ax.xaxis.set_major_formatter(lambda v, _pos: f"{v:,.0f}")
    ax.set_xlabel("environment steps")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, path)
