"""The regressor ``tau = Y pi`` and the base parameters (``docs/identification.md``).

The core (``schoenflies._core.regressor``) gives ``Y`` for the 24 physical parameters of the
rigid model with friction (:data:`PHYSICAL_NAMES`). Identification works on a
*parameterisation* of them:

- ``limbs="shared"`` (default): the robot file's structure, one arm and one distal link for
  all four limbs (friction stays per joint): 15 parameters (:data:`SHARED_NAMES`), so the
  identified robot is again a robot file;
- ``limbs="separate"``: the 24 physical parameters, limb by limb.

Parameters named in ``known`` are held at the prior robot's values (their torque is taken off
the measurement). The carrier sub-platform and the end effector + payload move together, so
only the sum of their masses is identifiable: ``known=("carrier_mass",)`` by default takes the
sub-platform from the robot file and identifies the end effector + payload.

:func:`base_parameters` finds the identifiable combinations numerically: the regressor at
random states of the usable workspace, columns scaled to unit norm, QR with column pivoting;
the pivoted columns whose ``|R_kk|`` falls below ``1e-7 |R_00|`` are dependent, and
``beta = pi_b + K pi_d`` with ``K`` from ``Y_d = Y_b K``. :meth:`BaseParameters.describe`
prints the mapping.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _checks, _core
from ..errors import ParameterError, SchoenfliesError

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = [
    "DISTAL_MODELS",
    "PHYSICAL_NAMES",
    "PHYSICAL_UNITS",
    "SHARED_NAMES",
    "BaseParameters",
    "Parameterisation",
    "base_parameters",
    "parameterisation",
    "physical_parameters",
    "regressor",
]

FloatArray = NDArray[np.float64]

#: Names and SI units of the core's physical parameters (order of ``pi``).
PHYSICAL_NAMES: tuple[str, ...] = tuple(_core.REGRESSOR_NAMES)
PHYSICAL_UNITS: tuple[str, ...] = tuple(_core.REGRESSOR_UNITS)
#: How a distal parallelogram's mass is spread: slender rods (the plant) or the paper's halves.
DISTAL_MODELS = ("slender_rod", "end_masses")

#: What each parameter is (for tables and docs).
DESCRIPTIONS: dict[str, str] = {
    "arm_inertia": "arm + rotor inertia about the actuated axis",
    "arm_moment": "arm first moment about A_i (arm_mass * arm_com)",
    "distal_mass": "distal parallelogram mass (both rods)",
    "slider_mass": "slider sub-platform mass (the screw's upper)",
    "carrier_mass": "carrier sub-platform mass (the screw's lower)",
    "ee_payload_mass": "end effector + payload mass",
    "ee_payload_inertia": "end effector + payload inertia about z",
    "viscous": "viscous friction",
    "coulomb": "Coulomb friction",
}

_PER_LIMB = ("arm_inertia", "arm_moment", "distal_mass")
_PLATFORM = ("slider_mass", "carrier_mass", "ee_payload_mass", "ee_payload_inertia")
_FRICTION = ("viscous", "coulomb")

#: The shared parameterisation (the robot file's): one arm and distal link for all limbs.
SHARED_NAMES: tuple[str, ...] = (
    *_PER_LIMB,
    *_PLATFORM,
    *(f"{k}_{i}" for k in _FRICTION for i in range(1, 5)),
)


def description(name: str) -> str:
    """What parameter ``name`` is, with its limb or joint."""
    stem, _, idx = name.rpartition("_")
    if idx.isdigit() and stem in DESCRIPTIONS:
        where = "joint" if stem in _FRICTION else "limb"
        return f"{DESCRIPTIONS[stem]}, {where} {idx}"
    if name in _PER_LIMB:
        return f"{DESCRIPTIONS[name]}, every limb"
    return DESCRIPTIONS.get(name, name)


@dataclass(frozen=True)
class Parameterisation:
    """Parameters ``p`` of an identification, ``pi = T p`` (``T``: (24, n)).

    Attributes:
        names, units: of ``p`` (n,).
        matrix: ``T`` (24, n).
        limbs: ``"shared"`` or ``"separate"``.
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    matrix: FloatArray
    limbs: str

    def index(self, name: str) -> int:
        """Position of ``name``; ``ParameterError`` listing the names if unknown."""
        try:
            return self.names.index(name)
        except ValueError:
            raise ParameterError(
                f"unknown parameter {name!r}; the {self.limbs} parameters are "
                + ", ".join(self.names),
                key="parameter",
                value=name,
            ) from None

    def of(self, pi: ArrayLike) -> FloatArray:
        """``p`` of physical parameters ``pi`` (24,) (for ``"shared"``: limb means)."""
        pi = np.asarray(pi, dtype=float)
        t = self.matrix
        return (t.T @ pi) / np.sum(t, axis=0)


def parameterisation(limbs: str = "shared") -> Parameterisation:
    """The ``"shared"`` or ``"separate"`` parameterisation (see the module docs)."""
    n = len(PHYSICAL_NAMES)
    if limbs == "separate":
        return Parameterisation(PHYSICAL_NAMES, PHYSICAL_UNITS, np.eye(n), "separate")
    if limbs != "shared":
        raise ParameterError(
            f"limbs = {limbs!r}: expected 'shared' or 'separate'", key="limbs", value=limbs
        )
    cols: list[FloatArray] = []
    units: list[str] = []
    for name in SHARED_NAMES:
        c = np.zeros(n)
        if name in _PER_LIMB:
            for i in range(1, 5):
                c[PHYSICAL_NAMES.index(f"{name}_{i}")] = 1.0
        else:
            c[PHYSICAL_NAMES.index(name)] = 1.0
        cols.append(c)
        units.append(PHYSICAL_UNITS[int(np.argmax(c))])
    return Parameterisation(SHARED_NAMES, tuple(units), np.column_stack(cols), "shared")


def physical_parameters(robot: Robot) -> FloatArray:
    """The robot file's physical parameters ``pi`` (24,) in the order of :data:`PHYSICAL_NAMES`
    (``Y pi`` is its rigid inverse dynamics with friction)."""
    return np.asarray(_core.regressor_parameters(robot._model))


def regressor(
    robot: Robot,
    theta: ArrayLike,
    theta_dot: ArrayLike,
    theta_ddot: ArrayLike,
    *,
    distal: str = "slender_rod",
) -> tuple[FloatArray, FloatArray]:
    """``Y`` (N, 4, 24) of joint states (N, 4) [rad, rad/s, rad/s^2] and their poses (N, 4)
    by forward geometry (warm-started sample to sample; one native call)."""
    if distal not in DISTAL_MODELS:
        raise ParameterError(
            f"distal = {distal!r}: expected one of {DISTAL_MODELS}", key="distal", value=distal
        )
    arrays = [
        _checks.as_batch(a, name)[0]
        for a, name in ((theta, "theta"), (theta_dot, "theta_dot"), (theta_ddot, "theta_ddot"))
    ]
    n = arrays[0].shape[0]
    if n > MAX_REGRESSOR_SAMPLES:
        raise ParameterError(
            f"theta has {n} samples: the regressor takes {N_BYTES_PER_SAMPLE} bytes a sample, "
            f"more than {MAX_REGRESSOR_SAMPLES} samples (~{MAX_REGRESSOR_SAMPLES * 768e-9:.1f} "
            "GB) is refused; decimate the log",
            key="theta",
            value=n,
        )
    # Chunks, each warm-started at the last pose of the one before: the same result as one
    # call, and Ctrl-C is seen between two chunks.
    ys, poses, guess = [], [], robot.home
    for i in range(0, n, _CHUNK):
        try:
            y, pose = _core.regressor(
                robot._model, *(a[i : i + _CHUNK] for a in arrays), distal=distal, pose_guess=guess
            )
        except SchoenfliesError as e:
            raise _checks.shifted(e, i) from None
        ys.append(np.asarray(y))
        poses.append(np.asarray(pose))
        guess = poses[-1][-1]
    return np.concatenate(ys), np.concatenate(poses)


#: Bytes of ``Y`` per sample (4 x 24 float64) and the most samples one regressor call takes.
N_BYTES_PER_SAMPLE = 768
MAX_REGRESSOR_SAMPLES = 2_000_000
_CHUNK = 1 << 15


@dataclass(frozen=True)
class BaseParameters:
    """The identifiable combinations ``beta = pi_b + K pi_d`` of free parameters.

    Attributes:
        names: every parameter of the parameterisation (n,).
        free: indices of the parameters being identified (not ``known``).
        base: indices (into ``names``) of the base parameters ``pi_b`` (r,).
        dependent: indices of the dependent ones ``pi_d``.
        k: ``K`` (r, len(dependent)).
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    free: tuple[int, ...]
    base: tuple[int, ...]
    dependent: tuple[int, ...]
    k: FloatArray

    @property
    def base_names(self) -> list[str]:
        """A readable name per base parameter: ``"m_e"`` or ``"m_e + 1 m_l"``."""
        out = []
        for j, b in enumerate(self.base):
            terms = [self.names[b]]
            for c, d in enumerate(self.dependent):
                kk = self.k[j, c]
                if kk != 0.0:
                    terms.append(f"{kk:+.6g} {self.names[d]}")
            out.append(" ".join(terms))
        return out

    def values(self, p: ArrayLike) -> FloatArray:
        """``beta`` of parameter values ``p`` (n,)."""
        p = np.asarray(p, dtype=float)
        beta = p[list(self.base)].copy()
        if self.dependent:
            beta += self.k @ p[list(self.dependent)]
        return beta

    def describe(self) -> str:
        """The mapping base parameter <- physical parameters, one line each."""
        lines = [f"{len(self.base)} base parameters of {len(self.free)} free ones:"]
        for j, (b, name) in enumerate(zip(self.base, self.base_names, strict=True)):
            lines.append(f"  beta_{j + 1:<2} = {name}  [{self.units[b]}]")
        if self.dependent:
            lines.append(
                "not identifiable alone (enter only through the combinations above): "
                + ", ".join(self.names[d] for d in self.dependent)
            )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.describe()


#: Relative pivot below which a scaled regressor column counts as dependent.
RANK_TOLERANCE = 1e-7
#: Relative difference of squared column norms below which two pivot candidates tie.
PIVOT_TIE = 1e-9


def pivoted_qr(a: ArrayLike, tie: float = PIVOT_TIE) -> tuple[FloatArray, NDArray[np.intp]]:
    """``|R_kk|`` and the column order of a QR factorisation of ``a`` with column pivoting
    (Householder, the largest remaining column norm first).

    Candidates whose remaining squared norm is within ``tie`` (relative) of the largest tie,
    and the tie goes to the earliest column of ``a``. Equal columns (``carrier_mass`` and
    ``ee_payload_mass`` move as one body) thus pivot in their order, whatever the last bits of
    the rounding say; LAPACK's pivoting (``scipy.linalg.qr``) picks between them by those bits.
    """
    r = np.array(a, dtype=float)
    m, n = r.shape
    piv = np.arange(n)
    d = np.zeros(min(m, n))
    for k in range(min(m, n)):
        rest = r[k:, k:]
        norms = np.einsum("ij,ij->j", rest, rest)  # recomputed, not downdated: exact ties stay
        top = float(norms.max())
        if not top > 0.0:
            break
        cand = np.flatnonzero(norms >= (1.0 - tie) * top)
        j = k + int(cand[np.argmin(piv[k + cand])])
        r[:, [k, j]] = r[:, [j, k]]
        piv[[k, j]] = piv[[j, k]]
        x = r[k:, k]
        alpha = -math.copysign(math.sqrt(float(x @ x)), float(x[0]))
        v = x.copy()
        v[0] -= alpha
        vv = float(v @ v)
        if vv > 0.0:
            r[k:, k:] -= np.outer(v, (2.0 / vv) * (v @ r[k:, k:]))
        d[k] = abs(alpha)
    return d, piv


def random_states(
    robot: Robot, n: int, rng: np.random.Generator, *, half_widths: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``n`` random joint states (theta, theta_dot, theta_ddot) at poses drawn around
    ``robot.home`` (default box +-(80, 40, 60) mm, +-60 deg), kept where the core's
    :meth:`Robot.usable` passes with 10 times the singularity thresholds."""
    hw = np.array([0.08, 0.04, 0.06, np.radians(60.0)] if half_widths is None else half_widths)
    thr = robot.singularity_thresholds
    poses: list[FloatArray] = []
    tries = 0
    while sum(len(p) for p in poses) < n and tries < 20:
        tries += 1
        cand = robot.home + rng.uniform(-1.0, 1.0, (2 * n, 4)) * hw
        # The core's one usability check, with 10 times the singularity thresholds as margin
        # (random samples: no jump limit between them).
        ok = robot.usable(
            cand, parallel=10 * thr["parallel"], serial=10 * thr["serial"], max_jump=np.inf
        ).usable
        if ok.any():
            poses.append(np.atleast_2d(robot.inverse_kinematics(cand[ok])))
    theta = np.concatenate(poses)[:n] if poses else np.zeros((0, 4))
    if len(theta) < n:
        raise ParameterError(
            f"found only {len(theta)} usable poses around home for the base-parameter analysis",
            key="half_widths",
        )
    theta_dot = rng.uniform(-3.0, 3.0, (n, 4))
    theta_ddot = rng.uniform(-50.0, 50.0, (n, 4))
    return theta, theta_dot, theta_ddot


def base_parameters(
    robot: Robot,
    *,
    limbs: str = "shared",
    known: Sequence[str] = ("carrier_mass",),
    distal: str = "slender_rod",
    samples: int = 200,
    seed: int = 0,
) -> BaseParameters:
    """The base parameters of ``robot``'s model (structural: random states, see the module
    docs). ``known`` parameters are excluded from the analysis."""
    par = parameterisation(limbs)
    known_idx = {par.index(k) for k in known}
    free = tuple(i for i in range(len(par.names)) if i not in known_idx)
    rng = np.random.default_rng(seed)
    y, _ = regressor(robot, *random_states(robot, samples, rng), distal=distal)
    a = (y @ par.matrix).reshape(-1, len(par.names))[:, list(free)]
    return _base_from(a, par, free)


def _base_from(a: FloatArray, par: Parameterisation, free: tuple[int, ...]) -> BaseParameters:
    """Base parameters from a stacked regressor ``a`` (rows, len(free))."""
    norms = np.linalg.norm(a, axis=0)
    scale = np.where(norms > 0.0, norms, 1.0)
    s = a / scale
    # Pivoted QR of a square factor of s^T s (same pivots as of s, at m x m cost).
    lam, vec = np.linalg.eigh(s.T @ s)
    d, piv = pivoted_qr(np.sqrt(np.maximum(lam, 0.0))[:, None] * vec.T)
    rank = int(np.sum(d > RANK_TOLERANCE * d[0])) if d.size and d[0] > 0 else 0
    base_local = sorted(int(i) for i in piv[:rank])
    dep_local = sorted(int(i) for i in piv[rank:])
    k = np.zeros((rank, len(dep_local)))
    if dep_local:
        k, *_ = np.linalg.lstsq(a[:, base_local], a[:, dep_local], rcond=None)
        k[np.abs(k) < 1e-9 * max(1.0, float(np.max(np.abs(k))))] = 0.0
        # Exact small ratios (b/6, 1/2, ...) print cleanly at 12 digits.
        k = np.round(k, 12)
    return BaseParameters(
        names=par.names,
        units=par.units,
        free=free,
        base=tuple(free[i] for i in base_local),
        dependent=tuple(free[i] for i in dep_local),
        k=k,
    )
