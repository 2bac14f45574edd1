"""The paper's figure layout for one run, and comparison figures across runs.

:func:`plot_run` draws what Figures 1 and 2 of the paper show in one row — path in 3-D (the
planar path when m = 2), its x–y projection, tracking error per axis, joint velocity, joint
acceleration (commanded solid, the robot's actual θ̈ dotted) and joint torque — as
``overview.png``, and every panel again as its own PNG,
plus the tracking-error norm on a log scale and, when the run has non-zero λ2/λ3, those RNN
states per joint (as Figure 5(e, f)). Desired paths are red, actual paths black; joint bounds
from ``meta["limits"]`` are dashed lines; the 3-D path has equal axis spans.
:func:`plot_compare` overlays one quantity of several runs (e.g. scheme (10) against scheme
(22) under the same disturbance).

Figures are drawn on matplotlib's Agg canvas directly (``matplotlib.figure.Figure`` with
``FigureCanvasAgg``), so nothing needs a display and pyplot's global state is left alone. The
same functions serve runs simulated in-process and runs read back from a bag, as long as they
arrive as a :class:`~experiments.timeseries.TimeSeries`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np
import numpy.typing as npt
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator
from mpl_toolkits.mplot3d.axes3d import Axes3D

from experiments.timeseries import ExperimentError, TimeSeries

__all__ = [
    "COMPARE_QUANTITIES",
    "FigureError",
    "plot_compare",
    "plot_run",
]

FloatArray = npt.NDArray[np.float64]

COMPARE_QUANTITIES: tuple[str, ...] = (
    "error_norm",
    "error",
    "joint_velocity",
    "joint_acceleration",
    "joint_torque",
)
"""Quantities :func:`plot_compare` can overlay."""

_DPI = 120
_PANEL_SIZE = (5.2, 4.2)  # inches, one panel
_FONT = 11
_DESIRED = "tab:red"
_ACTUAL = "black"
_AXIS_NAMES = ("x", "y", "z")
_AXIS_COLOURS = ("tab:blue", "tab:orange", "tab:green")
_MIN_PATH_SPAN = 0.01  # m: the smallest axis span of the 3-D path panel


class FigureError(ExperimentError):
    """Invalid input to the figure functions."""


def _new_figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _style(ax: Axes, xlabel: str, ylabel: str, title: str) -> None:
    ax.set_xlabel(xlabel, fontsize=_FONT)
    ax.set_ylabel(ylabel, fontsize=_FONT)
    ax.set_title(title, fontsize=_FONT + 1)
    ax.tick_params(labelsize=_FONT - 1)
    ax.grid(True, alpha=0.3)


def _joint_colours(n: int) -> list[tuple[float, float, float, float]]:
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return [cmap(i % 10) for i in range(n)]


def _legend_below(ax: Axes, handles: Sequence[Artist], labels: Sequence[str], ncol: int) -> None:
    """Legend under the axes, so it never covers data."""
    ax.legend(
        handles,
        labels,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.16),
        ncol=max(1, ncol),
        fontsize=_FONT - 2,
        frameon=False,
    )


# --- panels -----------------------------------------------------------------------------------


def _panel_path_3d(ax: Axes, ts: TimeSeries) -> None:
    ax3 = cast(Axes3D, ax)  # created with projection="3d"
    ax3.plot(ts.r_d[:, 0], ts.r_d[:, 1], ts.r_d[:, 2], color=_DESIRED, lw=1.6, label="desired")
    ax3.plot(ts.r[:, 0], ts.r[:, 1], ts.r[:, 2], color=_ACTUAL, lw=1.0, ls="--", label="actual")
    ax3.set_xlabel("x [m]", fontsize=_FONT - 1, labelpad=6)
    ax3.set_ylabel("y [m]", fontsize=_FONT - 1, labelpad=6)
    ax3.set_zlabel("z [m]", fontsize=_FONT - 1, labelpad=6)
    ax3.set_title("path (3-D)", fontsize=_FONT + 1)
    ax3.tick_params(labelsize=_FONT - 3)
    _equal_spans(ax3, np.vstack([ts.r_d, ts.r]))
    ax3.set_box_aspect((1.0, 1.0, 1.0), zoom=0.92)
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    handles, labels = ax3.get_legend_handles_labels()
    _legend_below(ax3, handles, labels, ncol=2)


def _equal_spans(ax3: Axes3D, points: FloatArray) -> None:
    """Give x, y and z the same span [m] (the largest of the data's, at least
    ``_MIN_PATH_SPAN``) around the data's centre, so a flat path looks flat instead of having
    its µm-level wiggle autoscaled to the full box height."""
    finite = points[np.all(np.isfinite(points), axis=1)]
    if finite.size == 0:
        return
    lo, hi = finite.min(axis=0), finite.max(axis=0)
    half = 0.5 * max(float(np.max(hi - lo)), _MIN_PATH_SPAN)
    centre = 0.5 * (lo + hi)
    ax3.set_xlim(centre[0] - half, centre[0] + half)
    ax3.set_ylim(centre[1] - half, centre[1] + half)
    ax3.set_zlim(centre[2] - half, centre[2] + half)


def _panel_path_xy(ax: Axes, ts: TimeSeries) -> None:
    ax.plot(ts.r_d[:, 0], ts.r_d[:, 1], color=_DESIRED, lw=1.6, label="desired")
    ax.plot(ts.r[:, 0], ts.r[:, 1], color=_ACTUAL, lw=1.0, ls="--", label="actual")
    ax.plot(ts.r[:1, 0], ts.r[:1, 1], "o", color=_ACTUAL, ms=5, label="actual start")
    ax.set_aspect("equal", adjustable="datalim")
    _style(ax, "x [m]", "y [m]", "path (x–y)")
    _legend_below(ax, *ax.get_legend_handles_labels(), ncol=3)


def _panel_error(ax: Axes, ts: TimeSeries) -> None:
    e = ts.e
    for i in range(ts.task_dim):
        ax.plot(ts.t, e[:, i], color=_AXIS_COLOURS[i % 3], lw=1.2, label=f"$e_{_AXIS_NAMES[i]}$")
    _style(ax, "t [s]", "e [m]", "tracking error per axis")
    _legend_below(ax, *ax.get_legend_handles_labels(), ncol=ts.task_dim)


def _panel_error_norm(ax: Axes, ts: TimeSeries) -> None:
    norm = ts.error_norm
    positive = np.where(norm > 0.0, norm, np.nan)
    ax.semilogy(ts.t, positive, color=_ACTUAL, lw=1.2)
    _style(ax, "t [s]", r"$\|e\|$ [m]", "tracking error norm")


def _panel_joints(
    ax: Axes,
    ts: TimeSeries,
    values: FloatArray,
    limits: tuple[FloatArray, FloatArray] | None,
    ylabel: str,
    title: str,
    overlay: FloatArray | None = None,
    styles: tuple[str, str] = ("", ""),
) -> None:
    """Joint curves over time; ``overlay`` (same shape as ``values``) is drawn dotted in the same
    colours, and ``styles`` names the solid and the dotted curves in the legend."""
    colours = _joint_colours(ts.n_joints)
    names = ts.joint_names
    handles: list[Line2D] = []
    for j in range(ts.n_joints):
        (line,) = ax.plot(ts.t, values[:, j], color=colours[j], lw=1.2)
        handles.append(line)
    labels = list(names)
    if overlay is not None:
        for j in range(ts.n_joints):
            ax.plot(ts.t, overlay[:, j], color=colours[j], lw=1.0, ls=":")
        handles += [
            Line2D([], [], color="0.2", lw=1.2),
            Line2D([], [], color="0.2", lw=1.0, ls=":"),
        ]
        labels += list(styles)
    if limits is not None:
        _draw_bounds(ax, limits, colours)
        handles.append(Line2D([], [], color="0.35", ls="--", lw=1.0))
        labels.append("bounds")
    _style(ax, "t [s]", ylabel, title)
    _legend_below(ax, handles, labels, ncol=min(len(labels), 4))


def _draw_bounds(
    ax: Axes,
    limits: tuple[FloatArray, FloatArray],
    colours: Sequence[tuple[float, float, float, float]],
) -> None:
    """Dashed bound lines: one grey pair if all joints share them, else one pair per joint.

    Infinite bounds are skipped; finite ones enter the y-range, as in the paper's figures.
    """
    lower, upper = limits
    shared = np.all(lower == lower[0]) and np.all(upper == upper[0])
    if shared:
        for y in (lower[0], upper[0]):
            if np.isfinite(y):
                ax.axhline(y, color="0.35", ls="--", lw=1.0)
    else:
        for j, (lo, hi) in enumerate(zip(lower, upper, strict=True)):
            for y in (lo, hi):
                if np.isfinite(y):
                    ax.axhline(y, color=colours[j], ls="--", lw=0.9, alpha=0.8)


def _panel_lambda(ax: Axes, ts: TimeSeries, values: FloatArray, which: str, bound: str) -> None:
    title = rf"RNN state $\lambda_{which}$ ({bound} torque bound)"
    _panel_joints(ax, ts, values, None, rf"$\lambda_{which}$", title)


_JointPanel = Callable[[Axes, TimeSeries], None]


def _joint_panel(quantity: str) -> _JointPanel:
    spec = {
        "joint_velocity": ("qd", "velocity", r"$\dot\theta$ [rad/s]", "joint velocity"),
        "joint_acceleration": (
            "qdd",
            "acceleration",
            r"$\ddot\theta$ [rad/s$^2$]",
            "joint acceleration (commanded, actual)",
        ),
        "joint_torque": ("tau", "torque", r"$\tau$ [N$\cdot$m]", "joint torque (commanded)"),
    }[quantity]
    field_name, limit_name, ylabel, title = spec

    def draw(ax: Axes, ts: TimeSeries) -> None:
        if quantity == "joint_acceleration":  # the robot's actual θ̈ dotted beside the command
            _panel_joints(
                ax,
                ts,
                ts.qdd,
                ts.limits(limit_name),
                ylabel,
                title,
                overlay=ts.qdd_actual,
                styles=("commanded", "actual"),
            )
            return
        _panel_joints(ax, ts, getattr(ts, field_name), ts.limits(limit_name), ylabel, title)

    return draw


def _has_lambda(ts: TimeSeries) -> bool:
    both = np.concatenate([ts.lam2.ravel(), ts.lam3.ravel()])
    finite = both[np.isfinite(both)]
    return bool(finite.size) and bool(np.any(finite != 0.0))


def _validate(ts: TimeSeries) -> None:
    if not isinstance(ts, TimeSeries):
        msg = f"expected a TimeSeries, got {type(ts).__name__}"
        raise FigureError(msg)
    if len(ts) < 2:
        msg = f"a run needs at least 2 samples to plot, got {len(ts)}"
        raise FigureError(msg)
    if ts.task_dim not in (2, 3):
        msg = f"task dimension must be 2 or 3 to plot a path, got {ts.task_dim}"
        raise FigureError(msg)


def _default_title(ts: TimeSeries) -> str:
    parts = [str(ts.meta[k]) for k in ("robot", "scenario", "scheme") if ts.meta.get(k)]
    return " · ".join(parts)


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=_DPI)
    return path


# --- public API -------------------------------------------------------------------------------


def plot_run(ts: TimeSeries, out_dir: Path, *, title: str | None = None) -> list[Path]:
    """Draw the paper's panels for one run into ``out_dir`` (created if needed).

    Writes ``overview.png`` (one row: path 3-D [m = 3 only], path x–y, error per axis, joint
    velocity, joint acceleration, joint torque) and one PNG per panel: ``path_3d.png``
    (m = 3 only), ``path_xy.png``, ``error.png``, ``joint_velocity.png``,
    ``joint_acceleration.png``, ``joint_torque.png``, ``error_norm.png`` (‖e‖ on a log
    scale) and ``lambda.png`` (λ2, λ3 per joint; only when they are not all zero).

    Args:
        ts: The run.
        out_dir: Output directory.
        title: Figure title; ``meta`` robot · scenario · scheme when omitted.

    Returns:
        The paths written, ``overview.png`` first.

    Raises:
        FigureError: Not a TimeSeries, fewer than 2 samples, or m not in {2, 3}.
    """
    _validate(ts)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    heading = _default_title(ts) if title is None else title

    panels: list[tuple[str, _JointPanel, bool]] = []  # (file stem, draw, is 3-D)
    if ts.task_dim == 3:
        panels.append(("path_3d", _panel_path_3d, True))
    panels += [
        ("path_xy", _panel_path_xy, False),
        ("error", _panel_error, False),
        ("joint_velocity", _joint_panel("joint_velocity"), False),
        ("joint_acceleration", _joint_panel("joint_acceleration"), False),
        ("joint_torque", _joint_panel("joint_torque"), False),
    ]

    written: list[Path] = []
    width, height = _PANEL_SIZE
    fig = _new_figure(width * len(panels), height + 0.6)
    for i, (_, draw, is_3d) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), i + 1, projection="3d" if is_3d else None)
        draw(ax, ts)
    if heading:
        fig.suptitle(heading, fontsize=_FONT + 3)
    written.append(_save(fig, out / "overview.png"))

    singles = [*panels, ("error_norm", _panel_error_norm, False)]
    for stem, draw, is_3d in singles:
        fig = _new_figure(width + 0.8, height + 0.6)
        ax = fig.add_subplot(1, 1, 1, projection="3d" if is_3d else None)
        draw(ax, ts)
        if heading:
            fig.suptitle(heading, fontsize=_FONT + 1)
        written.append(_save(fig, out / f"{stem}.png"))

    if _has_lambda(ts):
        fig = _new_figure(2 * width, height + 0.6)
        _panel_lambda(fig.add_subplot(1, 2, 1), ts, ts.lam2, "2", "upper")
        _panel_lambda(fig.add_subplot(1, 2, 2), ts, ts.lam3, "3", "lower")
        if heading:
            fig.suptitle(heading, fontsize=_FONT + 2)
        written.append(_save(fig, out / "lambda.png"))
    return written


def plot_compare(
    runs: dict[str, TimeSeries],
    out_path: Path,
    *,
    quantity: str = "error_norm",
    title: str | None = None,
) -> Path:
    """Overlay one quantity of several runs in one PNG.

    Args:
        runs: Label → run, e.g. ``{"scheme (10)": a, "scheme (22)": b}``; drawn in order.
        out_path: PNG file to write (parent directory created if needed).
        quantity: One of :data:`COMPARE_QUANTITIES`: "error_norm" (‖e‖ [m], log scale),
            "error" (one panel per task axis [m]), "joint_velocity" [rad/s],
            "joint_acceleration" [rad/s²] or "joint_torque" [N·m] (one panel per joint).
        title: Figure title.

    Returns:
        ``out_path``.

    Raises:
        FigureError: No runs, unknown quantity, or runs of different sizes for per-axis or
            per-joint quantities.
    """
    if not runs:
        msg = "plot_compare: no runs given"
        raise FigureError(msg)
    if quantity not in COMPARE_QUANTITIES:
        msg = f"plot_compare: unknown quantity {quantity!r}; known: {', '.join(COMPARE_QUANTITIES)}"
        raise FigureError(msg)
    for ts in runs.values():
        _validate(ts)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    labels = list(runs)
    series = list(runs.values())
    # Colour and dash both change per run, so identical curves stay distinguishable.
    colours = [_ACTUAL, _DESIRED, "tab:blue", "tab:green", "tab:purple", "tab:orange"]
    dashes = ["-", "--", "-.", ":"]

    def style(k: int) -> dict[str, Any]:
        return {"color": colours[k % len(colours)], "ls": dashes[k % len(dashes)], "lw": 1.4}

    handles = [Line2D([], [], **style(k)) for k in range(len(series))]
    if quantity == "error_norm":
        fig = _new_figure(8.0, 4.8)
        ax = fig.add_subplot(1, 1, 1)
        for k, ts in enumerate(series):
            norm = ts.error_norm
            positive = np.where(norm > 0.0, norm, np.nan)
            ax.semilogy(ts.t, positive, **style(k))
        _style(ax, "t [s]", r"$\|e\|$ [m]", "tracking error norm")
        _legend_below(ax, handles, labels, ncol=min(len(labels), 4))
    else:
        if quantity == "error":
            sizes = {ts.task_dim for ts in series}
        else:
            sizes = {ts.n_joints for ts in series}
        if len(sizes) != 1:
            msg = f"plot_compare: runs differ in size for {quantity!r}: {sorted(sizes)}"
            raise FigureError(msg)
        size = sizes.pop()
        spec = {
            "error": ("e", "", "e [m]"),
            "joint_velocity": ("qd", "velocity", r"$\dot\theta$ [rad/s]"),
            "joint_acceleration": ("qdd", "acceleration", r"$\ddot\theta$ [rad/s$^2$]"),
            "joint_torque": ("tau", "torque", r"$\tau$ [N$\cdot$m]"),
        }
        field_name, limit_name, ylabel = spec[quantity]
        if quantity == "error":
            titles = [f"${_AXIS_NAMES[i]}$ axis" for i in range(size)]
            limits = None
        else:
            titles = series[0].joint_names
            limits = series[0].limits(limit_name)
        n_cols = min(size, 3)
        n_rows = -(-size // n_cols)
        fig = _new_figure(5.0 * n_cols, 3.4 * n_rows + 0.8)
        for i in range(size):
            ax = fig.add_subplot(n_rows, n_cols, i + 1)
            for k, ts in enumerate(series):
                values = getattr(ts, field_name)
                ax.plot(ts.t, values[:, i], **style(k))
            if limits is not None:
                for y in (limits[0][i], limits[1][i]):
                    if np.isfinite(y):
                        ax.axhline(y, color="0.35", ls="--", lw=0.9)
            _style(ax, "t [s]", ylabel, titles[i])
        all_handles = list(handles)
        all_labels = list(labels)
        if limits is not None:
            all_handles.append(Line2D([], [], color="0.35", ls="--", lw=0.9))
            all_labels.append("bounds")
        fig.legend(
            all_handles,
            all_labels,
            loc="outside lower center",
            ncol=min(len(all_labels), 5),
            fontsize=_FONT - 1,
            frameon=False,
        )
    if title:
        fig.suptitle(title, fontsize=_FONT + 2)
    return _save(fig, out)
