"""Optimal excitation: a periodic trajectory that makes the base parameters well determined
(``docs/identification.md``).

Each pose coordinate ``chi_j`` (x, y, z, phi) is a finite Fourier series of period ``T``
(Swevers, Ganseman et al. 1997):

``chi_j(t) = c_j + sum_l a_jl / (w l) sin(w l t) - b_jl / (w l) cos(w l t)``, ``w = 2 pi / T``,

with ``c_j`` chosen so that ``chi(0)`` is the centre, and the last harmonic's coefficients
fixed so that the robot is at rest at ``t = 0`` (and so at every period boundary):
``sum_l a_jl = 0``, ``sum_l l b_jl = 0``. The coefficients minimise the condition number of
the base regressor stacked over the period, its columns scaled by the prior base parameters
(so the condition number bounds the *relative* error amplification), under

- the box ``|chi_j(t) - centre_j| <= half_width_j``, checked beforehand to lie in the usable
  workspace with margin (every grid pose of the box reachable, both singularity measures
  above ``singularity_margin`` times their thresholds, within joint limits, no two arms
  closer than ``limits.arm_clearance``);
- joint limits less ``joint_margin``;
- ``|tau_i(t)| <= (1 - torque_margin) limits.torque_max`` for the prior robot's rigid
  inverse dynamics with friction,

by SLSQP (``scipy.optimize.minimize``) from a seeded random start. The result is a
:class:`CartesianTrajectory` like any other (simulate it, check it, export it with
``to_csv``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _checks
from ..errors import ParameterError, TrajectoryError
from .parameters import (
    PHYSICAL_NAMES,
    base_parameters,
    parameterisation,
    physical_parameters,
    regressor,
)

if TYPE_CHECKING:
    from ..robot import Robot
    from ..trajectory import CartesianTrajectory

__all__ = ["excitation_trajectory", "fourier_series"]

FloatArray = NDArray[np.float64]

#: Most harmonics of the series: SLSQP works on 8 (L - 1) coefficients with dense
#: matrices of their square (L = 100: 792 coefficients, 5 MB, seconds an iteration).
MAX_HARMONICS = 100

#: Default half-widths of the excitation box about the centre (x, y, z [m], phi [rad]).
DEFAULT_HALF_WIDTHS = (0.10, 0.05, 0.08, math.radians(150.0))


def fourier_series(
    coefficients: ArrayLike, period: float, t: ArrayLike, centre: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Pose, rate and acceleration (N, 4) of the rest-to-rest Fourier series (module docs).

    ``coefficients``: (4, 2, L - 1), the free ``a_jl`` and ``b_jl`` of harmonics
    ``1..L-1`` [m/s or rad/s]; harmonic ``L`` is set by the rest conditions.
    """
    c = np.asarray(coefficients, dtype=float)
    nl = c.shape[2] + 1
    harm = np.arange(1, nl + 1, dtype=float)
    a = np.concatenate([c[:, 0], -c[:, 0].sum(axis=1, keepdims=True)], axis=1)
    b = np.concatenate([c[:, 1], -(c[:, 1] * harm[:-1]).sum(axis=1, keepdims=True) / nl], axis=1)
    w = 2.0 * math.pi / period
    tt = np.asarray(t, dtype=float).reshape(-1, 1) * (w * harm)  # (N, L)
    s, co = np.sin(tt), np.cos(tt)
    wl = w * harm
    offset = np.asarray(centre, dtype=float) + (b / wl).sum(axis=1)
    pose = offset + s @ (a / wl).T - co @ (b / wl).T
    vel = co @ a.T + s @ b.T
    acc = -s @ (a * wl).T + co @ (b * wl).T
    return pose, vel, acc


def _check_box(robot: Robot, centre: FloatArray, hw: FloatArray, factor: float) -> None:
    g = np.linspace(-1.0, 1.0, 5)
    gp = np.linspace(-1.0, 1.0, 3)
    grid = np.array(np.meshgrid(g, g, g, gp, indexing="ij")).reshape(4, -1).T
    poses = centre + grid * hw
    thr = robot.singularity_thresholds
    lo, hi = robot.joint_limits
    clearance = float(robot.params["limits.arm_clearance"])
    for x in poses:
        where = (
            f"pose ({x[0] * 1e3:.1f} mm, {x[1] * 1e3:.1f} mm, {x[2] * 1e3:.1f} mm, "
            f"{math.degrees(x[3]):.1f} deg) of the excitation box"
        )
        try:
            th = robot.inverse_kinematics(x)
        except ValueError as exc:
            raise TrajectoryError(
                f"{where} is not reachable ({exc}); shrink half_widths or move centre",
                key="half_widths",
                value=x.copy(),
            ) from exc
        m = robot.singularity_measures(x)
        if not (
            abs(float(m["det_jx_normalized"])) > factor * thr["parallel"]
            and float(m["min_jtheta_normalized"]) > factor * thr["serial"]
        ):
            raise TrajectoryError(
                f"{where} is within {factor:g} x the singularity thresholds; shrink "
                "half_widths or move centre",
                key="half_widths",
                value=x.copy(),
            )
        if np.any(th < lo) or np.any(th > hi):
            raise TrajectoryError(
                f"{where} is outside the joint limits; shrink half_widths",
                key="half_widths",
                value=x.copy(),
            )
        gap = float(np.min(robot.arm_distances(th)))
        if gap < clearance:
            raise TrajectoryError(
                f"{where} brings two arms {gap * 1e3:.1f} mm apart, closer than "
                f"limits.arm_clearance = {clearance * 1e3:.1f} mm; shrink half_widths",
                key="half_widths",
                value=x.copy(),
            )


def excitation_trajectory(
    robot: Robot,
    duration: float = 1.0,
    *,
    period: float | None = None,
    harmonics: int = 6,
    centre: ArrayLike | None = None,
    half_widths: Sequence[float] = DEFAULT_HALF_WIDTHS,
    torque_margin: float = 0.2,
    joint_margin: float = math.radians(5.0),
    singularity_margin: float = 10.0,
    rate: float = 1000.0,
    samples: int = 120,
    limbs: str = "shared",
    known: Sequence[str] = ("carrier_mass",),
    seed: int = 0,
    maxiter: int = 80,
    progress: Callable[[int, int], None] | None = None,
) -> CartesianTrajectory:
    """An optimal exciting trajectory for ``robot`` (module docs).

    Args:
        robot: the prior robot (its geometry, limits and parameters).
        duration: length of the trajectory [s], a whole number of periods (rest-to-rest;
            it is periodic, so ``simulate(..., cycles=)`` can repeat it too).
        period: period ``T`` [s] of the Fourier series (default ``min(duration, 1 s)``).
        harmonics: number of harmonics ``L`` (>= 2).
        centre: pose about which it moves (default ``robot.home``) [m, m, m, rad].
        half_widths: the box (x, y, z [m], phi [rad]).
        torque_margin: fraction of ``limits.torque_max`` kept free (0..1).
        joint_margin: distance kept from the joint limits [rad].
        singularity_margin: factor on the singularity thresholds the box must clear.
        rate: sample rate of the returned trajectory [Hz].
        samples: samples per period used by the optimiser.
        limbs, known: the parameterisation whose base parameters are excited.
        seed: seed of the random start.
        maxiter: SLSQP iterations.
        progress: called as ``progress(k, maxiter)`` after each SLSQP iteration (for progress
            bars; the options are all checked before the first call).

    Returns:
        A :class:`CartesianTrajectory` with ``meta["condition_number"]`` (the scaled base
        regressor's), ``meta["coefficients"]`` and the settings.

    Raises:
        TrajectoryError: the box leaves the usable workspace (naming the pose).
        ParameterError: a bad option.
    """
    from scipy.optimize import minimize

    from ..robot import Robot
    from ..trajectory import CartesianTrajectory

    if not isinstance(robot, Robot):
        raise ParameterError(
            f"robot = {_checks.show(robot)} must be a schoenflies.Robot", key="robot"
        )
    duration = _checks.real("duration", duration, positive=True, unit="s")
    period = min(duration, 1.0) if period is None else period
    period = _checks.real("period", period, positive=True, unit="s")
    periods = duration / period
    if abs(periods - round(periods)) > 1e-9 * max(1.0, periods) or round(periods) < 1:
        raise ParameterError(
            f"duration = {duration:g} s is not a whole number of periods of {period:g} s",
            key="duration",
            value=duration,
        )
    nl = _checks.integer("harmonics", harmonics, 2, MAX_HARMONICS)
    rate = _checks.real("rate", rate, positive=True, unit="Hz")
    samples = _checks.integer("samples", samples, 20)
    maxiter = _checks.integer("maxiter", maxiter, 1)
    seed = _checks.seed("seed", seed)
    if progress is not None and not callable(progress):
        raise ParameterError(
            f"progress = {_checks.show(progress)} must be a function (k, maxiter) or None",
            key="progress",
        )
    if samples <= 2 * nl:
        raise ParameterError(
            f"samples = {samples} per period cannot resolve harmonic {nl} (it needs more than "
            f"2 x harmonics = {2 * nl}): more samples or fewer harmonics",
            key="samples",
            value=samples,
        )
    if not rate * period > 2 * nl:
        raise ParameterError(
            f"rate = {rate:g} Hz gives {rate * period:.3g} samples per period of {period:g} s, "
            f"too few for harmonic {nl} (more than {2 * nl}): a higher rate or a longer period",
            key="rate",
            value=rate,
        )
    # Bytes before anything is allocated: the optimiser's arrays per sample (regressor,
    # sines and cosines of every harmonic, states) and those of the returned trajectory.
    per_sample = 8.0 * (4 * 2 * len(PHYSICAL_NAMES) + 6 * nl + 64)
    _checks.allocation(f"{samples} samples per period", samples * per_sample, "samples", samples)
    n_final = duration * rate + 1.0
    _checks.allocation(
        f"{n_final:.3g} samples at rate = {rate:g} Hz", n_final * per_sample, "duration", duration
    )
    torque_margin = _checks.real("torque_margin", torque_margin, nonneg=True)
    if torque_margin >= 1.0:
        raise ParameterError(f"torque_margin = {torque_margin} must be < 1", key="torque_margin")
    joint_margin = _checks.real("joint_margin", joint_margin, nonneg=True, unit="rad")
    singularity_margin = _checks.real("singularity_margin", singularity_margin, positive=True)
    hw = _checks.vector("half_widths", half_widths, 4, unit="[m, m, m, rad]")
    if np.any(hw <= 0.0):
        raise ParameterError(f"half_widths = {hw.tolist()} must be > 0", key="half_widths")
    c0 = robot.home if centre is None else _checks.vector("centre", centre, 4)
    _check_box(robot, c0, hw, singularity_margin)

    par = parameterisation(limbs)
    bp = base_parameters(robot, limbs=limbs, known=known)
    beta0 = bp.values(par.of(physical_parameters(robot)))
    col_scale = np.maximum(np.abs(beta0), 1e-3 * np.max(np.abs(beta0)))
    lo, hi = robot.joint_limits
    tau_max = (1.0 - torque_margin) * robot.torque_limits
    t_opt = np.linspace(0.0, period, samples, endpoint=False)
    w = 2.0 * math.pi / period
    shape = (4, 2, nl - 1)
    cache: dict[bytes, tuple[float, FloatArray]] = {}

    n = round(duration * rate)
    t_final = np.arange(n + 1) / rate

    def constraints(pose: FloatArray, th: FloatArray, tau: FloatArray) -> FloatArray:
        box = 1.0 - np.max(np.abs(pose - c0) / hw, axis=0)  # (4,)
        torque = 1.0 - np.max(np.abs(tau), axis=0) / tau_max
        joints = np.concatenate(
            [np.min(th - lo - joint_margin, axis=0), np.min(hi - joint_margin - th, axis=0)]
        )
        return np.concatenate([box, torque, joints])

    def evaluate(x: FloatArray) -> tuple[float, FloatArray]:
        key = x.tobytes()
        if key in cache:
            return cache[key]
        pose, vel, acc = fourier_series(x.reshape(shape), period, t_opt, c0)
        try:
            th, thd, thdd = robot.joint_reference(pose, vel, acc)
            tau = robot.inverse_dynamics(th, thd, thdd, model="rigid", friction="plant", pose=pose)
            y, _ = regressor(robot, th, thd, thdd)
        except ValueError:
            box = 1.0 - np.max(np.abs(pose - c0) / hw, axis=0)
            out = (1e6, np.concatenate([box, -np.ones(12)]))
            cache[key] = out
            return out
        a = (y @ par.matrix)[:, :, list(bp.base)].reshape(-1, len(bp.base)) * col_scale
        sv = np.linalg.svd(a, compute_uv=False)
        cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else 1e12
        out = (math.log10(cond), constraints(pose, th, tau))
        cache[key] = out
        return out

    def margin(x: FloatArray) -> float:
        """The worst constraint at the samples of the returned trajectory (the optimiser sees
        only ``samples`` per period: between them the motion may leave the box)."""
        pose, vel, acc = fourier_series(x.reshape(shape), period, t_final, c0)
        try:
            th, thd, thdd = robot.joint_reference(pose, vel, acc)
            tau = robot.inverse_dynamics(th, thd, thdd, model="rigid", friction="plant", pose=pose)
        except ValueError:
            return -math.inf
        return float(np.min(constraints(pose, th, tau)))

    def feasible(x: FloatArray) -> bool:
        return margin(x) >= 0.0

    rng = np.random.default_rng(seed)
    # Start: random coefficients scaled to about a third of the box.
    x0 = rng.standard_normal(shape)
    harm = np.arange(1, nl, dtype=float)
    x0 *= (hw[:, None, None] * w * harm[None, None, :]) / (3.0 * nl)
    x0 = x0.reshape(-1)
    done = [0]

    def iterated(_x: np.ndarray) -> None:
        done[0] += 1
        if progress is not None:
            progress(min(done[0], maxiter), maxiter)

    sol = minimize(
        lambda x: evaluate(x)[0],
        x0,
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": lambda x: evaluate(x)[1]}],
        options={"maxiter": maxiter, "ftol": 1e-4},
        callback=iterated,
    )
    x = sol.x
    if not feasible(x):
        # SLSQP's last iterate may sit just outside an active constraint, or leave the box
        # between its samples: scale the motion about the centre (positions linearly, torques
        # about quadratically) until feasible at every returned sample.
        lo_s, hi_s = 0.0, 1.0
        for _ in range(30):
            mid = 0.5 * (lo_s + hi_s)
            lo_s, hi_s = (mid, hi_s) if feasible(mid * sol.x) else (lo_s, mid)
        x = lo_s * sol.x
        if lo_s == 0.0 or evaluate(x)[0] > evaluate(x0)[0]:
            x = x0
    log_cond, _ = evaluate(x)
    worst = margin(x)
    if not worst >= 0.0:
        raise TrajectoryError(
            "the excitation optimiser found no trajectory within the box, joint and torque "
            f"limits (worst constraint {worst:.3g}); use fewer harmonics, a longer period or a "
            "smaller torque_margin",
            key="excitation",
        )
    t = t_final
    pose, vel, acc = fourier_series(x.reshape(shape), period, t, c0)
    traj = CartesianTrajectory(
        t,
        pose,
        vel,
        acc,
        period=period,
        meta={
            "kind": "excitation",
            "harmonics": nl,
            "period_s": period,
            "periods": round(periods),
            "condition_number": 10.0**log_cond,
            "coefficients": x.reshape(shape).tolist(),
            "half_widths": hw.tolist(),
            "centre": np.asarray(c0).tolist(),
            "optimiser": {
                "success": bool(sol.success),
                "iterations": int(sol.nit),
                "message": str(sol.message),
            },
        },
    )
    traj.check(
        robot,
        parallel=singularity_margin * robot.singularity_thresholds["parallel"],
        serial=singularity_margin * robot.singularity_thresholds["serial"],
    )
    return traj
