"""Workspace maps: the reachable, non-singular region on x-y grids at several heights."""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from . import _checks
from .errors import ParameterError

if TYPE_CHECKING:
    from .robot import Robot

__all__ = ["MAX_POSES", "WorkspaceMap", "workspace"]

#: Most poses one workspace map evaluates (about 1 GB of measures and grids).
MAX_POSES = 5_000_000


@dataclass(frozen=True)
class WorkspaceMap:
    """Measures on a grid of poses ``(x, y, z, phi)``; arrays are ``(nz, ny, nx)``.

    ``reachable``: every loop closes in the working mode. ``usable``: :meth:`Robot.usable`
    (the core's one check) with both singularity thresholds scaled by ``threshold_factor``:
    reachable, ``phi`` within the platform's travel, within joint limits, no two arms closer
    than ``limits.arm_clearance``.
    """

    x: NDArray[np.float64]  # [m]
    y: NDArray[np.float64]  # [m]
    z: NDArray[np.float64]  # [m]
    phi: float  # [rad]
    mode: str
    reachable: NDArray[np.bool_]
    usable: NDArray[np.bool_]
    measures: dict[str, NDArray[np.float64]] = field(repr=False)
    #: ``singularity.characteristic_length`` [m], the ``L`` of ``j_condition``.
    characteristic_length: float = 0.0

    def area(self) -> NDArray[np.float64]:
        """Usable area of each z slice [m^2]."""
        dx = float(self.x[1] - self.x[0]) if self.x.size > 1 else 0.0
        dy = float(self.y[1] - self.y[0]) if self.y.size > 1 else 0.0
        return self.usable.sum(axis=(1, 2)) * dx * dy

    def plot(self, measure: str = "j_condition", axes: Any = None, path: Any = None) -> Any:
        """One panel per z slice: ``measure`` where usable (log colour for condition
        numbers), unreachable region blank, usable boundary outlined; ``path`` (poses
        ``(N, 4)`` [m], e.g. a trajectory's) is drawn in the x-y plane on the slice nearest to
        its mean height. Returns the figure."""
        import matplotlib.pyplot as plt
        from matplotlib.colors import LogNorm

        nz = self.z.size
        if axes is None:
            fig, axes = plt.subplots(
                1, nz, figsize=(3.4 * nz + 1.2, 3.6), squeeze=False, constrained_layout=True
            )
            axes = axes[0]
        else:
            fig = np.atleast_1d(axes)[0].figure
        if measure not in self.measures:
            raise ParameterError(
                f"measure = {measure!r}: expected one of {sorted(self.measures)}", key="measure"
            )
        vals = np.where(self.usable, self.measures[measure], np.nan)
        finite = vals[np.isfinite(vals)]
        norm = None
        if measure == "j_condition" and finite.size:
            norm = LogNorm(vmin=max(finite.min(), 1.0), vmax=finite.max())
        im = None
        for k, ax in enumerate(np.atleast_1d(axes)):
            im = ax.pcolormesh(
                self.x * 1e3,
                self.y * 1e3,
                vals[k],
                shading="nearest",
                cmap="viridis",
                norm=norm,
                rasterized=True,
            )
            ax.contour(
                self.x * 1e3,
                self.y * 1e3,
                self.usable[k].astype(float),
                levels=[0.5],
                colors="k",
                linewidths=0.8,
            )
            ax.set_title(f"z = {self.z[k] * 1e3:.0f} mm, phi = {np.degrees(self.phi):.0f} deg")
            ax.set_xlabel("x [mm]")
            ax.set_aspect("equal")
        np.atleast_1d(axes)[0].set_ylabel("y [mm]")
        if self.reachable.any():
            # Frame the reachable region (the grid spans the whole reach), 5 % margin.
            iy = np.flatnonzero(self.reachable.any(axis=(0, 2)))
            ix = np.flatnonzero(self.reachable.any(axis=(0, 1)))
            xl = 1e3 * np.array([self.x[ix[0]], self.x[ix[-1]]])
            yl = 1e3 * np.array([self.y[iy[0]], self.y[iy[-1]]])
            mx, my = 0.05 * np.ptp(xl) + 10.0, 0.05 * np.ptp(yl) + 10.0
            for ax in np.atleast_1d(axes):
                ax.set_xlim(xl[0] - mx, xl[1] + mx)
                ax.set_ylim(yl[0] - my, yl[1] + my)
        if path is not None:
            pts = np.asarray(path, dtype=np.float64).reshape(-1, 4)
            k = int(np.argmin(np.abs(self.z - pts[:, 2].mean())))
            ax = np.atleast_1d(axes)[k]
            ax.plot(pts[:, 0] * 1e3, pts[:, 1] * 1e3, color="C3", lw=2.5, label="test cycle")
            ax.legend(loc="lower center", fontsize="small", framealpha=0.9)
        if im is not None:
            label = {
                "j_condition": "cond(J') [-] (see the title)",
                "min_jtheta_normalized": "min |J_theta,ii| / (b l) [-]",
                "det_jx_normalized": "det J_x' [-]",
                "min_arm_distance": "closest arms [m]",
            }.get(measure, measure)
            fig.colorbar(im, ax=list(np.atleast_1d(axes)), label=label, shrink=0.85, pad=0.02)
            if measure == "j_condition":
                L = self.characteristic_length
                text = (
                    "Condition number of the Jacobian J' = diag(1, 1, 1, L) J (the rotation "
                    f"row scaled by L = {L * 1e3:.0f} mm, so all rows are in m): 1 is isotropic, "
                    "large is near a singularity; blank: unreachable, near a singularity, "
                    "beyond the joint limits or with arms closer than limits.arm_clearance"
                )
                # About 15 characters of 9 pt text per inch: wrap to the figure's width.
                width = max(40, int(15 * fig.get_figwidth()))
                fig.suptitle(textwrap.fill(text, width), fontsize=9)
        return fig


def workspace(
    robot: Robot,
    z: Sequence[float] | None = None,
    phi: float = 0.0,
    x: tuple[float, float] | None = None,
    y: tuple[float, float] | None = None,
    resolution: float = 0.01,
    threshold_factor: float = 10.0,
    mode: str | None = None,
) -> WorkspaceMap:
    """Evaluate the workspace of ``robot`` on x-y grids at heights ``z`` [m] (default: home
    and +-100 mm), end-effector angle ``phi`` [rad], grid step ``resolution`` [m]. The x and
    y ranges [m] default to the robot's reach at ``phi``, ``+-(max |A_i| + b + l + r + |w|
    |a_xy|)`` (``w`` the slider's travel ``offset + lead phi`` along the platform axis ``a``),
    so the map is never clipped; ``threshold_factor`` (>= 1) scales the singularity
    thresholds for ``usable``."""
    resolution = _checks.real("resolution", resolution, positive=True, unit="m")
    phi = _checks.real("phi", phi, unit="rad")
    threshold_factor = _checks.real("threshold_factor", threshold_factor)
    if threshold_factor < 1.0:
        raise ParameterError(
            f"threshold_factor = {threshold_factor} must be >= 1 (it scales the thresholds)",
            key="threshold_factor",
        )
    p = robot.params
    # |p_xy| <= |A_i,xy| + b + l + r + (slider limbs) |w a_xy|: the elbow within b of the base,
    # the platform joint within l of the elbow and r of its sub-platform's centre, which is
    # the carrier's p or p + w a (w = offset + lead phi, the slider's travel at this phi).
    pf = robot.platform
    shift = abs(float(robot.slider_travel([0.0, 0.0, 0.0, phi]))) * float(
        np.linalg.norm(pf.axis[:2])
    )
    reach = float(
        np.max(np.linalg.norm(np.array(p["limb.base"])[:, :2], axis=1))
        + p["geometry.b"]
        + p["geometry.l"]
        + p["geometry.r"]
        + (shift if any(pf.slider) else 0.0)
    )
    ranges = {}
    for name, rng in (("x", x), ("y", y)):
        if rng is None:
            ranges[name] = (-reach, reach)
            continue
        v = _checks.vector(name, rng, 2, unit="m")
        if not v[1] > v[0]:
            raise ParameterError(f"{name} range ({v[0]}, {v[1]}) m must be increasing", key=name)
        ranges[name] = (float(v[0]), float(v[1]))
    x, y = ranges["x"], ranges["y"]
    if z is None:
        zc = float(robot.home[2])
        z = (zc + 0.1, zc, zc - 0.1)
    zs = _checks.array("z", z, finite=True).reshape(-1)
    if zs.size == 0:
        raise ParameterError("z = []: need at least one height [m]", key="z")
    # Count the grid before allocating it (a step of 1 nm would need GiB).
    nx, ny = (int(np.floor((r[1] - r[0]) / resolution + 0.5)) + 1 for r in (x, y))
    if nx * ny * zs.size > MAX_POSES:
        raise ParameterError(
            f"resolution = {resolution * 1e3:.4g} mm gives a grid of {nx} x {ny} x {zs.size} "
            f"= {nx * ny * zs.size:.3g} poses, more than {MAX_POSES:.0e}: raise the resolution "
            "or narrow x, y",
            key="resolution",
            value=resolution,
        )
    xs = x[0] + resolution * np.arange(nx)
    ys = y[0] + resolution * np.arange(ny)
    zz, yy, xx = np.meshgrid(zs, ys, xs, indexing="ij")
    poses = np.stack([xx.ravel(), yy.ravel(), zz.ravel(), np.full(xx.size, phi)], axis=1)
    m = robot.singularity_measures(poses, mode=mode)
    shape = zz.shape
    measures = {k: np.asarray(v, dtype=np.float64).reshape(shape) for k, v in m.items()}
    reachable = np.asarray(m["reachable"], dtype=bool).reshape(shape)
    th = robot.singularity_thresholds
    # The core's one usability check, with the singularity thresholds scaled.
    usable = robot.usable(
        poses,
        mode=mode,
        parallel=threshold_factor * th["parallel"],
        serial=threshold_factor * th["serial"],
    ).usable.reshape(shape)
    return WorkspaceMap(
        xs,
        ys,
        zs,
        float(phi),
        mode or robot.working_mode,
        reachable,
        usable,
        measures,
        float(p["singularity.characteristic_length"]),
    )
