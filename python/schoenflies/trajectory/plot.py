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
    u_dot = traj.pose_dot[:, :2] @ d
    u_ddot = traj.pose_ddot[:, :2] @ d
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

    ax_pos.plot(t, (u - u[0]) * 1e3, color=c_u, label="horizontal, along " + along)
    ax_pos.plot(t, (p[:, 2] - p[0, 2]) * 1e3, color=c_z, label="z, from start")
    ax_pos.plot(t, traj.path_length() * 1e3, color="0.5", lw=1.0, ls=":", label="path length")
    ax_pos.set_ylabel("position [mm]")
    ax_pos.set_title("Motion law")
    turning = bool(np.ptp(traj.pose[:, 3]) > 0.0)
    if turning:
        ax_phi = ax_pos.twinx()
        ax_phi.plot(t, np.degrees(traj.pose[:, 3]), color=c_phi, ls="--", label="phi (right axis)")
        ax_phi.set_ylabel("phi [deg]", color=c_phi)
        _merge_legends(ax_pos, ax_phi)
    else:
        ax_pos.legend(**_LEGEND_OUTSIDE)

    ax_vel.plot(t, u_dot, color=c_u, label="horizontal")
    ax_vel.plot(t, traj.pose_dot[:, 2], color=c_z, label="z")
    speed = np.linalg.norm(traj.pose_dot[:, :3], axis=1)
    ax_vel.plot(t, speed, color="k", lw=1.0, alpha=0.6, label="speed |p_dot|")
    ax_vel.set_ylabel("velocity [m/s]")
    if turning:
        ax_rate = ax_vel.twinx()
        ax_rate.plot(
            t, np.degrees(traj.pose_dot[:, 3]), color=c_phi, ls="--", label="phi (right axis)"
        )
        ax_rate.set_ylabel("phi_dot [deg/s]", color=c_phi)
        _merge_legends(ax_vel, ax_rate)
    else:
        ax_vel.legend(**_LEGEND_OUTSIDE)

    ax_acc.plot(t, u_ddot, color=c_u, label="horizontal")
    ax_acc.plot(t, traj.pose_ddot[:, 2], color=c_z, label="z")
    acc = np.linalg.norm(traj.pose_ddot[:, :3], axis=1)
    ax_acc.plot(t, acc, color="k", lw=1.0, alpha=0.6, label="|p_ddot|")
    ax_acc.set_ylabel("acceleration [m/s^2]")
    ax_acc.set_xlabel("t [s]")
    if turning:
        ax_aa = ax_acc.twinx()
        ax_aa.plot(
            t, np.degrees(traj.pose_ddot[:, 3]), color=c_phi, ls="--", label="phi (right axis)"
        )
        ax_aa.set_ylabel("phi_ddot [deg/s^2]", color=c_phi)
        _merge_legends(ax_acc, ax_aa)
    else:
        ax_acc.legend(**_LEGEND_OUTSIDE)
    for a in axes:
        a.grid(True, alpha=0.3)
    for a in (ax_pos, ax_vel, ax_acc):
        a.set_xlim(t[0], t[-1])
    for a in (ax_pos, ax_vel):
        a.tick_params(labelbottom=False)
    return fig
