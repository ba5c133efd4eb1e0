"""The trajectory figure (the paper's Figure 5) and its plot helpers."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from .._style import AXIS_COLOURS
from ..errors import ParameterError

if TYPE_CHECKING:
    from .container import CartesianTrajectory

_LEGEND_OUTSIDE = {"loc": "upper left", "bbox_to_anchor": (1.1, 1.0), "fontsize": "small"}


def _merge_legends(a: Any, b: Any) -> None:
    h1, l1 = a.get_legend_handles_labels()
    h2, l2 = b.get_legend_handles_labels()
    a.legend(h1 + h2, l1 + l2, **_LEGEND_OUTSIDE)


def _principal_direction(xy: np.ndarray) -> np.ndarray:
    span = xy - xy.mean(axis=0)
    if not np.any(span):
        return np.array([1.0, 0.0])
    _, _, vt = np.linalg.svd(span, full_matrices=False)
    d = vt[0]
    return d if d[np.argmax(np.abs(d))] > 0 else -d


def plot_trajectory(traj: CartesianTrajectory, ax: Any = None) -> Any:
    """The figure of :meth:`CartesianTrajectory.plot`."""
    import matplotlib.pyplot as plt

    c_u, c_z, c_phi = AXIS_COLOURS["x"], AXIS_COLOURS["z"], AXIS_COLOURS["phi"]
    if ax is None:
        fig = plt.figure(figsize=(10.0, 9.0), layout="constrained")
        grid = fig.add_gridspec(4, 1, height_ratios=(1.1, 1.0, 1.0, 1.0))
        axes = [fig.add_subplot(grid[i]) for i in range(4)]
        axes[2].sharex(axes[1])
        axes[3].sharex(axes[1])
    else:
        axes = list(ax)
        if len(axes) != 4:
            raise ParameterError(f"ax needs 4 axes, got {len(axes)}", key="ax")
        fig = axes[0].figure
    ax_path, ax_pos, ax_vel, ax_acc = axes
    t = traj.t
    p = traj.pose[:, :3]
    # Horizontal coordinate along the principal direction of the motion in the x-y plane.
    d = _principal_direction(p[:, :2])
    u = (p[:, :2] - p[0, :2]) @ d
    u_mid = 0.5 * (u.min() + u.max())
    along = "x" if abs(d[0]) > 0.999 else f"{math.degrees(math.atan2(d[1], d[0])):.0f} deg"
    ax_path.plot((u - u_mid) * 1e3, p[:, 2] * 1e3, color="0.2", lw=2.0, label="path of p")
    ax_path.plot((u[0] - u_mid) * 1e3, p[0, 2] * 1e3, "o", color="tab:red", label="start")
    if len(traj.junctions):
        pj, _, _ = traj.sample(traj.junctions)
        uj = (pj[:, :2] - p[0, :2]) @ d
        ax_path.plot((uj - u_mid) * 1e3, pj[:, 2] * 1e3, "|", color="k", ms=8, label="junctions")
    z_lo, z_hi = p[:, 2].min() * 1e3, p[:, 2].max() * 1e3
    pad = max(0.15 * (z_hi - z_lo), 2.0)
    ax_path.set_ylim(z_lo - pad, z_hi + pad)
    ax_path.set_xlabel(f"horizontal position along {along}, from the middle [mm]")
    ax_path.set_ylabel("z [mm]")
    ax_path.set_title("Path in the vertical plane (axes not to scale)")
    ax_path.legend(loc="lower center", fontsize="small", ncols=3)

    turning = bool(np.ptp(traj.pose[:, 3]) > 0.0)

    def row(
        ax: Any, curves: list[tuple[Any, dict[str, Any]]], ylabel: str, phi: Any, phi_label: str
    ) -> None:
        """One motion-law row: its curves, and phi's [deg] on a right axis if the platform
        turns."""
        for y, style in curves:
            ax.plot(t, y, **style)
        ax.set_ylabel(ylabel)
        if not turning:
            ax.legend(**_LEGEND_OUTSIDE)
            return
        twin = ax.twinx()
        twin.plot(t, np.degrees(phi), color=c_phi, ls="--", label="phi (right axis)")
        twin.set_ylabel(phi_label, color=c_phi)
        _merge_legends(ax, twin)

    norm = {"color": "k", "lw": 1.0, "alpha": 0.6}
    row(
        ax_pos,
        [
            ((u - u[0]) * 1e3, {"color": c_u, "label": "horizontal, along " + along}),
            ((p[:, 2] - p[0, 2]) * 1e3, {"color": c_z, "label": "z, from start"}),
            (
                traj.path_length() * 1e3,
                {"color": "0.5", "lw": 1.0, "ls": ":", "label": "path length"},
            ),
        ],
        "position [mm]",
        traj.pose[:, 3],
        "phi [deg]",
    )
    ax_pos.set_title("Motion law")
    for ax, x, ylabel, norm_label, phi_label in (
        (ax_vel, traj.pose_dot, "velocity [m/s]", "speed |p_dot|", "phi_dot [deg/s]"),
        (ax_acc, traj.pose_ddot, "acceleration [m/s^2]", "|p_ddot|", "phi_ddot [deg/s^2]"),
    ):
        curves = [
            (x[:, :2] @ d, {"color": c_u, "label": "horizontal"}),
            (x[:, 2], {"color": c_z, "label": "z"}),
            (np.linalg.norm(x[:, :3], axis=1), {**norm, "label": norm_label}),
        ]
        row(ax, curves, ylabel, x[:, 3], phi_label)
    ax_acc.set_xlabel("t [s]")
    for a in axes:
        a.grid(True, alpha=0.3)
    for a in (ax_pos, ax_vel, ax_acc):
        a.set_xlim(t[0], t[-1])
    for a in (ax_pos, ax_vel):
        a.tick_params(labelbottom=False)
    return fig
