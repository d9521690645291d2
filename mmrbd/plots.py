"""Figures of a run, as the papers plot them: paths in the plane, outputs against references,
tracking errors, configuration, inputs, and disturbance estimates where there are any
(:func:`plot_result`); and figures laid out panel by panel as a paper prints them
(:class:`Panel`, :func:`panel_figure`, used by ``examples/paper_figures.py``).

Uses matplotlib's object-oriented API with the Agg canvas (headless; no pyplot state).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .errors import ConfigurationError
from .result import SimulationResult

__all__ = ["Panel", "panel_figure", "plot_result", "unit_of"]

_LENGTHS = {"x", "y", "X", "Y", "x_ee", "y_ee", "z_ee"}
_FORCES = {"F_X", "F_Y", "drive_force"}


def unit_of(name: str, kind: str = "q") -> str:
    """SI unit of a named quantity (``kind``: "q" coordinate, "tau" input)."""
    if kind == "tau":
        return "N" if name in _FORCES else "N m"
    if name in _LENGTHS or name.endswith(("_x", "_y")):
        return "m"
    if "prismatic" in name or name.startswith("torso_lift"):
        return "m"
    return "rad"


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=110)
    return path


@dataclass(frozen=True)
class Panel:
    """One panel of a paper's figure: ``curves`` are ``(x, y, style, label)`` (x, y (N,)
    arrays, a matplotlib format string such as ``"r--"``, a legend label or None), drawn in
    order; ``equal`` gives both axes one scale (a path in the plane); ``xlim`` fixes the span."""

    curves: Sequence[tuple[Any, Any, str, str | None]]
    xlabel: str = "t [s]"
    ylabel: str = ""
    title: str = ""
    equal: bool = False
    xlim: tuple[float, float] | None = None
    legend: dict[str, Any] = field(default_factory=dict)


def panel_figure(panels: Sequence[Panel], path: str | os.PathLike[str], title: str = "",
                 columns: int = 1, size: tuple[float, float] | None = None) -> Path:
    """Draw ``panels`` row by row on a grid of ``columns`` and save a PNG at ``path``."""
    if not panels:
        raise ConfigurationError("panel_figure needs at least one Panel")
    if not (isinstance(columns, int) and columns >= 1):
        raise ConfigurationError(f"columns must be an integer ≥ 1, got {columns!r}")
    rows = -(-len(panels) // columns)
    fig = Figure(figsize=size or (5.2 * columns, 3.0 * rows + 0.6), constrained_layout=True)
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    for ax, p in zip(axes, panels):
        for x, y, style, label in p.curves:
            ax.plot(np.asarray(x), np.asarray(y), style, lw=1.1, label=label)
        ax.set_xlabel(p.xlabel)
        ax.set_ylabel(p.ylabel)
        if p.title:
            ax.set_title(p.title, fontsize=10)
        if p.equal:
            ax.set_aspect("equal", adjustable="datalim")
        if p.xlim is not None:
            ax.set_xlim(*p.xlim)
        if any(c[3] for c in p.curves):
            ax.legend(fontsize=8, **p.legend)
        ax.grid(alpha=0.3)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    return _save(fig, out)


def _grid(n: int, title: str, width: float = 9.0) -> tuple[Figure, list]:
    fig = Figure(figsize=(width, 1.9 * n + 0.8), constrained_layout=True)
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    fig.suptitle(title)
    return fig, list(axes)


def _channels(t: np.ndarray, series: list[tuple[np.ndarray, str, float]],
              labels: Sequence[str], title: str, path: Path) -> Path:
    """One panel per channel against t: each ``(data (N, k), line style, line width)`` drawn in
    order, panel i labelled ``labels[i]``; saved to ``path``."""
    fig, axes = _grid(len(labels), title)
    for i, (ax, label) in enumerate(zip(axes, labels)):
        for data, style, lw in series:
            ax.plot(t, data[:, i], style, lw=lw)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    return _save(fig, path)


def plot_result(result: SimulationResult, out_dir: str | os.PathLike[str],
                title: str | None = None) -> list[Path]:
    """Write the figures of ``result`` as PNG files into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = title or str(result.meta.get("scenario", result.meta.get("robot", "run")))
    t = result.t
    paths: list[Path] = []
    ynames = list(result.y_names)

    if result.y.size:
        # path in the plane
        if ("x" in ynames and "y" in ynames) or ("X" in ynames and "Y" in ynames):
            ix, iy = ((ynames.index("x"), ynames.index("y")) if "x" in ynames
                      else (ynames.index("X"), ynames.index("Y")))
            fig = Figure(figsize=(6.5, 6.0), constrained_layout=True)
            ax = fig.add_subplot()
            ax.plot(result.y_ref[:, ix], result.y_ref[:, iy], "r--", lw=1.5, label="reference")
            ax.plot(result.y[:, ix], result.y[:, iy], "b", lw=1.2, label="robot")
            ax.plot(result.y[0, ix], result.y[0, iy], "bo", ms=5, label="start")
            ax.set_xlabel(f"{ynames[ix]} [m]")
            ax.set_ylabel(f"{ynames[iy]} [m]")
            ax.set_aspect("equal", adjustable="datalim")
            ax.grid(alpha=0.3)
            ax.legend()
            ax.set_title(f"{name}: path of the base in the plane")
            paths.append(_save(fig, out / "path.png"))
        # outputs against references
        paths.append(_channels(t, [(result.y_ref, "r--", 1.2), (result.y, "b", 1.0)],
                               [f"{n} [{unit_of(n)}]" for n in ynames],
                               f"{name}: tracked outputs (blue) and references (red)",
                               out / "outputs.png"))
        # tracking errors, linear and logarithmic
        fig = Figure(figsize=(11, 1.9 * len(ynames) + 0.8), constrained_layout=True)
        axes2 = fig.subplots(len(ynames), 2, sharex=True, squeeze=False)
        fig.suptitle(f"{name}: tracking errors y − y*")
        e = result.error
        for i, n in enumerate(ynames):
            axes2[i, 0].plot(t, e[:, i], "k", lw=1.0)
            axes2[i, 0].set_ylabel(f"e_{n} [{unit_of(n)}]")
            axes2[i, 1].semilogy(t, np.abs(e[:, i]) + 1e-16, "k", lw=1.0)
            axes2[i, 1].set_ylabel(f"|e_{n}| [{unit_of(n)}]")
            for ax in axes2[i]:
                ax.grid(alpha=0.3)
        axes2[-1, 0].set_xlabel("t [s]")
        axes2[-1, 1].set_xlabel("t [s]")
        paths.append(_save(fig, out / "errors.png"))

    # configuration and inputs, one panel per coordinate
    for data, names, kind, title, color, fname in (
        (result.q, result.velocity_names, "q", "configuration q", "b", "states.png"),
        (result.tau, result.input_names, "tau", "inputs", "g", "inputs.png"),
    ):
        if names:
            paths.append(_channels(t, [(data, color, 1.0)],
                                   [f"{n} [{unit_of(n, kind)}]" for n in names],
                                   f"{name}: {title}", out / fname))

    # velocity errors q̇ − q̇* (Dong–Xu Figs. 2-3 plot q − q* and q̇ − q̇*), when logged
    if "qdot" in result.logs and "qdot_ref" in result.logs and result.velocity_names:
        ed = np.asarray(result.logs["qdot"]) - np.asarray(result.logs["qdot_ref"])
        paths.append(_channels(t, [(ed, "k", 1.0)],
                               [f"ė_{n} [{unit_of(n)}/s]" for n in result.velocity_names],
                               f"{name}: velocity errors q̇ − q̇*", out / "velocity_errors.png"))
    # a Lyapunov function, when the controller logs one
    if "V" in result.logs:
        V = np.asarray(result.logs["V"], dtype=float)
        fig = Figure(figsize=(9, 3.6), constrained_layout=True)
        ax = fig.add_subplot()
        ax.semilogy(t, np.maximum(V, 1e-300), "k", lw=1.0)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("V")
        ax.grid(alpha=0.3, which="both")
        ax.set_title(f"{name}: Lyapunov function V(t)")
        paths.append(_save(fig, out / "lyapunov.png"))

    # end-effector path against its reference (top view and height)
    if "ee" in result.logs and "ee_ref" in result.logs:
        ee, er = np.asarray(result.logs["ee"]), np.asarray(result.logs["ee_ref"])
        fig = Figure(figsize=(11, 4.6), constrained_layout=True)
        a1, a2 = fig.subplots(1, 2)
        a1.plot(er[:, 0], er[:, 1], "r--", lw=1.2, label="reference")
        a1.plot(ee[:, 0], ee[:, 1], "b", lw=1.0, label="end effector")
        a1.set_xlabel("x [m]")
        a1.set_ylabel("y [m]")
        a1.set_aspect("equal", adjustable="datalim")
        a1.legend()
        a2.plot(t, er[:, 2], "r--", lw=1.2)
        a2.plot(t, ee[:, 2], "b", lw=1.0)
        a2.set_xlabel("t [s]")
        a2.set_ylabel("end-effector height z [m]")
        for ax in (a1, a2):
            ax.grid(alpha=0.3)
        fig.suptitle(f"{name}: end-effector path (blue) and its reference (red)")
        paths.append(_save(fig, out / "end_effector.png"))

    # the vehicle's real inputs recovered by (55), with their feasibility
    if "vehicle_F" in result.logs:
        fig, axes = _grid(4, f"{name}: vehicle inputs recovered from F_X, F_Y, T_Z by (55)")
        lg = result.logs
        axes[0].plot(t, lg["vehicle_F"], "g", lw=1.0)
        axes[0].set_ylabel("F [N]")
        axes[1].plot(t, lg["vehicle_steer"], "g", lw=1.0)
        axes[1].set_ylabel("steering θ [rad]")
        axes[2].plot(t, lg["vehicle_brake"], "g", lw=1.0)
        axes[2].axhline(0.0, color="k", lw=0.8)
        axes[2].set_ylabel("brake F_b [N]")
        axes[3].plot(t, lg["vehicle_feasible"], "k", lw=1.0, label="feasible (F_b ≥ 0)")
        axes[3].plot(t, lg["vehicle_singular"], "r", lw=1.0, label="singular (sin ψ ≈ 0)")
        axes[3].set_ylabel("flag")
        axes[3].legend(loc="upper right")
        for ax in axes:
            ax.grid(alpha=0.3)
        axes[-1].set_xlabel("t [s]")
        paths.append(_save(fig, out / "vehicle_inputs.png"))

    # disturbances and their estimates
    if "d" in result.logs and "d_hat" in result.logs:
        d, dh = np.asarray(result.logs["d"]), np.asarray(result.logs["d_hat"])
        paths.append(_channels(t, [(d, "b", 1.0), (dh, "g--", 1.0)],
                               [f"d{i + 1}" for i in range(d.shape[1])],
                               f"{name}: disturbances d (blue) and estimates d̂ (green)",
                               out / "disturbances.png"))
    elif "phi_hat" in result.logs:
        ph = np.asarray(result.logs["phi_hat"])
        labels = [f"φ̂_{n}" for n in ynames] if len(ynames) == ph.shape[1] else \
            [f"φ̂{i}" for i in range(ph.shape[1])]
        paths.append(_channels(t, [(ph, "g", 1.0)], labels,
                               f"{name}: lumped-disturbance estimates of the observers",
                               out / "disturbance_estimates.png"))
    return paths
