"""The :class:`Robot`: a validated robot description with its kinematics.

Every array function takes one sample, shape ``(4,)``, or a batch, ``(N, 4)``, and returns
the same leading shape. Units are SI: pose ``(x, y, z, phi)`` in m and rad, joints in rad.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _checks, _core
from . import dynamics as _dynamics
from ._checks import as_batch, chunked
from .errors import ParameterError
from .params import check_flat, dump_toml, flat_to_nested, load_toml, nested_to_flat, resolve_key

__all__ = [
    "ALL_MODES",
    "VERDICTS",
    "VERDICTS_WITH_LIMB",
    "ArmPair",
    "Jacobians",
    "LimbMode",
    "ModeDescription",
    "Platform",
    "Robot",
    "Usability",
]

FloatArray = NDArray[np.float64]

#: The 16 working modes, ``"----"`` .. ``"++++"`` (one sign per limb).
ALL_MODES: tuple[str, ...] = tuple(_core.all_modes())
_ARM_PAIRS: tuple[tuple[int, int], ...] = tuple(_core.arm_pairs())


def _out(a: np.ndarray, single: bool) -> Any:
    return a[0] if single else a


@dataclass(frozen=True)
class Jacobians:
    """Jacobians of one configuration or a batch (leading ``N`` dimension for a batch).

    Attributes:
        theta: joint angles [rad], ``(4,)``.
        jx: forward Jacobian ``J_x`` (Eq. 6a), ``(4, 4)``.
        jtheta: diagonal of the inverse Jacobian ``J_theta`` (Eq. 6b), ``(4,)``.
        j: ``J = J_x^-1 J_theta`` (Eq. 8): ``pose_dot = J theta_dot``.
        j_slider: ``H_s J`` (Eq. 11, ``J_up`` for the screw), ``(3, 4)``: velocity of the
            slider's centre [m/s per rad/s].
        j_carrier: ``H_c J`` (Eq. 11, ``J_low`` for the screw), ``(3, 4)``: velocity of the
            carrier's centre ``p``.
    """

    theta: FloatArray
    jx: FloatArray
    jtheta: FloatArray
    j: FloatArray
    j_slider: FloatArray
    j_carrier: FloatArray


#: Verdict codes of :meth:`Robot.usable` with their meaning: the core's table
#: (``schoenflies::config::VERDICT_KINDS``).
VERDICTS: dict[int, str] = {code: name for code, (name, _) in enumerate(_core.verdicts())}
#: Codes whose ``limb`` names a limb, joint or arm to blame.
VERDICTS_WITH_LIMB: tuple[int, ...] = tuple(
    code for code, (_, blame) in enumerate(_core.verdicts()) if blame
)


@dataclass(frozen=True)
class Usability:
    """The core's usability verdict per pose (see :meth:`Robot.usable`); arrays ``(N,)``.

    Attributes:
        usable: the pose passes every criterion.
        reason: verdict code (:data:`VERDICTS`), 0 if usable.
        limb: 1-based limb (unreachable, serial), joint (limit, jump) or first arm of the
            pair (clearance); 0 if none.
        other: 1-based second arm of the pair (clearance), 0 if none.
        value: the measure (singularities, condition), angle [rad] (phi, joint), distance
            [m] (arms) or jump [rad] behind the verdict; NaN if none.
        criteria: what the poses were judged against, for the words of :meth:`describe`:
            ``parallel``, ``serial``, ``condition``, ``max_jump`` (the thresholds applied),
            ``theta_min``/``theta_max`` (4,) [rad], ``phi_min``/``phi_max`` [rad],
            ``arm_clearance`` [m]; missing ones are left out of the words.
    """

    usable: NDArray[np.bool_]
    reason: NDArray[np.int64]
    limb: NDArray[np.int64]
    value: FloatArray
    criteria: Mapping[str, Any] = field(default_factory=dict)
    other: NDArray[np.int64] | None = None

    def first_failure(self) -> int | None:
        """Index of the first pose that is not usable, ``None`` if all are."""
        bad = ~np.atleast_1d(np.asarray(self.usable, dtype=bool))
        return int(np.argmax(bad)) if bad.any() else None

    def describe(self, k: int) -> str:
        """The verdict of sample ``k`` in words: the criterion, its limb or joint, the value
        (units) against the threshold or limit that was applied."""
        at = np.atleast_1d
        code, limb = int(at(self.reason)[k]), int(at(self.limb)[k])
        v = float(at(self.value)[k])
        c = self.criteria

        def against(op: str, key: str, label: str, scale: float = 1.0, unit: str = "") -> str:
            """`` < threshold 0.01`` for the criterion ``key`` applied, empty if unknown."""
            return f" {op} {label} {float(c[key]) * scale:.3g}{unit}" if key in c else ""

        def deg_range(lo: float, hi: float) -> str:
            return f"[{math.degrees(lo):.2f}, {math.degrees(hi):.2f}] deg"

        if code == 2:
            return f"unreachable, the loop of limb {limb} cannot close"
        if code == 3:
            return (
                f"near a parallel (type II) singularity, |det_jx_normalized| = {v:.3g}"
                + against("<", "parallel", "threshold")
            )
        if code == 4:
            return (
                f"near a serial (type I) singularity of limb {limb}, min_jtheta_normalized = "
                f"{v:.3g}" + against("<", "serial", "threshold")
            )
        if code == 5:
            cond = against(">", "condition", "threshold")
            return f"ill-conditioned, j_condition = {v:.3g}{cond}"
        if code == 6:
            text = f"phi outside the platform's travel, phi = {math.degrees(v):.2f} deg"
            if "phi_min" in c and "phi_max" in c:
                text += f", platform.phi_min/max {deg_range(c['phi_min'], c['phi_max'])}"
            return text
        if code == 7:
            text = f"joint {limb} outside its limits, theta_{limb} = {math.degrees(v):.2f} deg"
            if "theta_min" in c and "theta_max" in c:
                lo = float(np.asarray(c["theta_min"])[limb - 1])
                hi = float(np.asarray(c["theta_max"])[limb - 1])
                text += f", limits {deg_range(lo, hi)}"
            return text
        if code == 8:
            other = int(at(self.other)[k]) if self.other is not None else 0
            arms = f"arms {limb} and {other}" if other else f"arm {limb} and another"
            return f"arms too close, {arms} {v * 1e3:.1f} mm apart" + against(
                "<", "arm_clearance", "limits.arm_clearance", 1e3, " mm"
            )
        if code == 9:
            return (
                f"joint-angle jump of joint {limb} by {math.degrees(v):.3g} deg from the "
                "previous sample" + against(">", "max_jump", "max_jump", 180.0 / math.pi, " deg")
            )
        return VERDICTS.get(code, f"verdict {code}")


@dataclass(frozen=True)
class Platform:
    """The platform transmission as the core holds it (``[platform]`` and ``limb.platform``;
    see ``docs/kinematics.md``): the slider travels by ``offset + lead phi`` along ``axis``
    relative to the carrier, whose centre is ``p``. The positions follow from the core:
    :meth:`Robot.slider_travel`, :meth:`Robot.slider_centre`, :meth:`Robot.platform_joints`."""

    kind: str
    gearing: str  # "screw pair" (vertical axis) or "rack and pinion" (the core's)
    architecture: str  # "Heli4-type" or "I4L-type"
    axis: FloatArray  # unit, base frame
    lead: float  # h / 2 pi [m/rad]
    offset: float  # [m]
    phi_limits: tuple[float, float]  # [rad]
    slider: tuple[bool, ...]  # per limb: on the slider
    attach: FloatArray  # (4, 3) platform-joint offsets r (cos g_i, sin g_i, 0) [m]


@dataclass(frozen=True)
class LimbMode:
    """Where one limb's elbow lies in a working mode."""

    limb: int  # 1-based
    sign: str  # "+" or "-"
    elbow: FloatArray  # B_i [m]
    outboard: bool  # the elbow points away from the base centre

    @property
    def side(self) -> str:
        return "counter-clockwise" if self.sign == "+" else "clockwise"


@dataclass(frozen=True)
class ArmPair:
    """Two proximal arms: their distance and whether they cross or collide."""

    limbs: tuple[int, int]  # 1-based
    distance: float  # [m]
    coplanar: bool  # the arms move in one plane
    crossing: bool  # coplanar arms whose segments intersect
    collision: bool  # distance below limits.arm_clearance


@dataclass(frozen=True)
class ModeDescription:
    """Geometric description of a working mode at one pose (see :meth:`Robot.describe_mode`)."""

    mode: str
    pose: FloatArray
    theta: FloatArray
    limbs: tuple[LimbMode, ...]
    pairs: tuple[ArmPair, ...]

    @property
    def crossing(self) -> bool:
        return any(p.crossing for p in self.pairs)

    @property
    def collision(self) -> bool:
        return any(p.collision for p in self.pairs)

    def __str__(self) -> str:
        lines = [f"working mode {self.mode}"]
        for lm in self.limbs:
            e = lm.elbow * 1e3
            lines.append(
                f"  limb {lm.limb}: {lm.sign} ({lm.side} of A->C about u), elbow at "
                f"({e[0]:.1f}, {e[1]:.1f}, {e[2]:.1f}) mm, "
                f"{'outboard' if lm.outboard else 'inboard'}"
            )
        for p in self.pairs:
            flag = "CROSSING" if p.crossing else ("COLLISION" if p.collision else "clear")
            lines.append(
                f"  arms {p.limbs[0]}-{p.limbs[1]}: {p.distance * 1e3:.1f} mm "
                f"{'(same plane) ' if p.coplanar else ''}{flag}"
            )
        return "\n".join(lines)


class Robot:
    """A four-limb Schoenflies-motion robot: parameters, validated, with its kinematics.

    Build with :meth:`prototype`, :meth:`from_toml` or :meth:`from_dict`; derive changed
    copies with :meth:`replace`. Immutable.
    """

    def __init__(self, params: Mapping[str, Any]):
        """``params``: the flat dict of dotted keys (see :mod:`schoenflies.params`); its
        structure is checked as a robot file's (unknown keys, missing keys, types)."""
        self._flat = check_flat(params)
        self._model = _core.Model(self._flat)

    # ----------------------------------------------------------------- construction
    @classmethod
    def prototype(cls) -> Robot:
        """The default robot: the seed paper's prototype with its screw-pair (Heli4-type)
        platform (the core's ``RobotParams::prototype``, also ``data/prototype.toml``)."""
        return cls.builtin("prototype")

    @classmethod
    def builtin(cls, name: str) -> Robot:
        """A built-in robot: ``"prototype"`` (screw platform) or ``"i4l"`` (the prototype's
        arms on an I4L-type, rack-and-pinion platform; ``data/i4l.toml``)."""
        return cls(_core.builtin_params(name))

    @staticmethod
    def builtin_names() -> tuple[str, ...]:
        """Names accepted by :meth:`builtin`."""
        return tuple(_core.builtin_robots())

    @staticmethod
    def data_file(name: str) -> Path:
        """Path of the robot file of a built-in robot (``data/<name>.toml``)."""
        from importlib import resources  # not at import time (it costs ~10 ms)

        ref = resources.files("schoenflies").joinpath(f"data/{name}.toml")
        with resources.as_file(ref) as path:
            return Path(path)

    @classmethod
    def from_toml(cls, path: str | Path) -> Robot:
        """Read a robot file (SI, documented keys; see ``docs/parameters.md``)."""
        if not isinstance(path, str | os.PathLike):
            raise ParameterError(
                f"path = {_checks.show(path)} must be a robot file name (str or Path)",
                key="path",
            )
        return cls(load_toml(path))

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> Robot:
        """From the nested structure of a TOML document (sections and ``limb`` list)."""
        return cls(nested_to_flat(doc, source="dict"))

    def to_dict(self) -> dict[str, Any]:
        """The nested TOML structure; ``Robot.from_dict(r.to_dict())`` equals ``r``."""
        return flat_to_nested(self._flat)

    def to_toml(self, path: str | Path | None = None) -> str:
        """Write (if ``path`` is given) and return the TOML text; reads back exactly."""
        text = dump_toml(self._flat)
        if path is not None:
            from ._files import write_text

            write_text(path, text)
        return text

    @property
    def params(self) -> dict[str, Any]:
        """A copy of the flat parameter dict."""
        return copy.deepcopy(self._flat)

    def replace(self, changes: Mapping[str, Any] | None = None, /, **kw: Any) -> Robot:
        """A changed copy. Keys are dotted (``{"geometry.b": 0.31}``) or unique leaf names
        (``payload=0.5``); per-limb keys take 4 values. The copy is validated anew."""
        flat = self.params
        for name, value in {**(changes or {}), **kw}.items():
            key = resolve_key(name)
            if key.startswith("limb.") and not (
                isinstance(value, list | tuple | np.ndarray) and len(value) == 4
            ):
                raise ParameterError(
                    f"{key} is per limb: give 4 values (limb 1 first), got {value!r}", key=key
                )
            flat[key] = value.tolist() if isinstance(value, np.ndarray) else value
        doc = flat_to_nested(flat)
        return Robot(nested_to_flat(doc, source="replace()"))

    def __reduce__(self) -> tuple[Any, tuple[dict[str, Any]]]:
        """Pickled as its parameters (the native model is rebuilt): robots travel to Dask
        workers and process pools."""
        return (Robot, (self._flat,))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Robot) and self._flat == other._flat

    def __hash__(self) -> int:
        return hash(dump_toml(self._flat))

    def __repr__(self) -> str:
        g = self._flat
        return (
            f"Robot(b={g['geometry.b']} m, l={g['geometry.l']} m, r={g['geometry.r']} m, "
            f"{g['platform.kind']} platform along {g['platform.axis']}, "
            f"h={g['platform.lead']} m/rev, mode={self.working_mode!r}, "
            f"payload={g['inertia.payload']} kg)"
        )

    # -------------------------------------------------------------------- properties
    @property
    def working_mode(self) -> str:
        """Working mode of the robot, e.g. ``"-+-+"``."""
        return str(self._model.working_mode)

    @property
    def home(self) -> FloatArray:
        """A reachable, well-conditioned pose on the axis below the base centre [m, m, m, rad]."""
        return np.asarray(self._model.home)

    @property
    def lead(self) -> float:
        """``h / 2 pi`` of the platform transmission [m/rad]."""
        return float(self._model.lead)

    @property
    def platform(self) -> Platform:
        """The platform transmission (the one place that defines the mobile platform)."""
        d = self._model.platform
        return Platform(
            kind=str(d["kind"]),
            gearing=str(d["gearing"]),
            architecture=str(d["architecture"]),
            axis=np.asarray(d["axis"]),
            lead=float(d["lead"]),
            offset=float(d["offset"]),
            phi_limits=(float(d["phi_min"]), float(d["phi_max"])),
            slider=tuple(bool(s) for s in d["slider"]),
            attach=np.asarray(d["attach"]),
        )

    @property
    def arm_frames(self) -> FloatArray:
        """Arm frames ``R_i = Rz(pan_i) Ry(tilt_i)``, shape ``(4, 3, 3)``."""
        return np.asarray(self._model.arm_frames)

    @property
    def arm_axes(self) -> FloatArray:
        """Actuated axes ``u_i = R_i e_z`` (unit, base frame), shape ``(4, 3)``."""
        return self.arm_frames[:, :, 2]

    def slider_travel(self, pose: ArrayLike) -> Any:
        """Slider travel relative to the carrier, ``offset + lead phi`` [m]: a float, or
        ``(N,)`` for ``(N, 4)`` poses."""
        p, single = as_batch(pose, "pose")
        return _out(self._model.slider_travel(p), single)

    def slider_travel_rate(self, pose_dot: ArrayLike) -> Any:
        """Rate of the slider travel, ``lead phi_dot`` [m/s]: a float, or ``(N,)``."""
        v, single = as_batch(pose_dot, "pose_dot")
        return _out(self._model.slider_travel_rate(v), single)

    def slider_centre(self, pose: ArrayLike) -> FloatArray:
        """Centre of the slider ``p + (offset + lead phi) axis`` [m], ``(3,)`` or ``(N, 3)``."""
        p, single = as_batch(pose, "pose")
        return _out(self._model.slider_centre(p), single)

    def platform_joints(self, pose: ArrayLike) -> FloatArray:
        """Platform joints ``C_i(pose)`` [m], ``(4, 3)`` or ``(N, 4, 3)`` (no inverse geometry:
        defined for any pose)."""
        p, single = as_batch(pose, "pose")
        return _out(self._model.platform_joints(p), single)

    def platform_joint_velocities(self, pose_dot: ArrayLike) -> FloatArray:
        """Platform-joint velocities ``Cdot_i`` [m/s] for a platform velocity ``pose_dot``
        [m/s, m/s, m/s, rad/s], ``(4, 3)`` or ``(N, 4, 3)``."""
        v, single = as_batch(pose_dot, "pose_dot")
        return _out(self._model.platform_joint_velocities(v), single)

    def elbows(self, theta: ArrayLike) -> FloatArray:
        """Elbows ``B_i = A_i + b e_i(theta_i)`` [m] of joint angles ``theta`` [rad], ``(4, 3)``
        or ``(N, 4, 3)`` (the core's Eq. 1b; defined for any angles, no geometry solved)."""
        th, single = as_batch(theta, "theta")
        return _out(self._model.elbows(th), single)

    @property
    def joint_limits(self) -> tuple[FloatArray, FloatArray]:
        """``(theta_min, theta_max)`` [rad]."""
        f = self._flat
        return np.array(f["limits.theta_min"]), np.array(f["limits.theta_max"])

    @property
    def torque_limits(self) -> FloatArray:
        """Actuator peak torque per joint [N m]."""
        return np.array(self._flat["limits.torque_max"])

    @property
    def singularity_thresholds(self) -> dict[str, float]:
        """Thresholds of the singularity checks: ``parallel`` (normalised ``det J_x``),
        ``serial`` (normalised ``J_theta,ii``); see ``docs/kinematics.md``."""
        f = self._flat
        return {
            "parallel": f["singularity.parallel_threshold"],
            "serial": f["singularity.serial_threshold"],
        }

    # -------------------------------------------------------------------- kinematics
    def _mode(self, mode: str | None) -> str | None:
        if mode is not None and mode not in ALL_MODES:
            raise ParameterError(
                f"mode = {mode!r}: a working mode is four characters '+' or '-', e.g. '-+-+'",
                key="mode",
                value=mode,
            )
        return mode

    def inverse_kinematics(self, pose: ArrayLike, mode: str | None = None) -> FloatArray:
        """Joint angles [rad] of ``pose`` [m, m, m, rad] (Eq. 3), in ``(-pi, pi]``.

        ``mode`` defaults to the robot's working mode. Raises
        :class:`~schoenflies.UnreachablePoseError` naming the limb (and the sample index).
        """
        p, single = as_batch(pose, "pose")
        return _out(chunked(self._model.inverse_kinematics, (p,), self._mode(mode)), single)

    def forward_kinematics(
        self, theta: ArrayLike, guess: ArrayLike | None = None, mode: str | None = None
    ) -> FloatArray:
        """Pose [m, m, m, rad] of joint angles ``theta`` [rad], by Newton on the loop
        constraints from ``guess`` (default: links hanging below the elbows).

        The result is in the robot's working mode; otherwise, or without convergence, or at a
        singularity, an error is raised: never a wrong pose.
        """
        t, single = as_batch(theta, "theta")
        g = None
        if guess is not None:
            g, _ = as_batch(guess, "guess")
            if g.shape != t.shape:
                raise ParameterError(f"guess has shape {g.shape}, theta has {t.shape}", key="guess")
        return _out(chunked(self._model.forward_kinematics, (t, g), self._mode(mode)), single)

    def jacobians(
        self,
        pose: ArrayLike | None = None,
        *,
        theta: ArrayLike | None = None,
        mode: str | None = None,
    ) -> Jacobians:
        """Jacobians at ``pose`` (or at joint angles ``theta``, through forward geometry).

        Raises :class:`~schoenflies.SingularityError` past ``singularity.*`` thresholds.
        """
        if (pose is None) == (theta is None):
            raise ParameterError("give exactly one of pose and theta", key="pose")
        if pose is None:
            pose = self.forward_kinematics(theta, mode=mode)  # type: ignore[arg-type]
        p, single = as_batch(pose, "pose")
        d = chunked(self._model.jacobians, (p,), self._mode(mode))
        return Jacobians(**{k: _out(np.asarray(v), single) for k, v in d.items()})

    def bias(self, pose: ArrayLike, theta_dot: ArrayLike, mode: str | None = None) -> FloatArray:
        """Acceleration bias ``beta`` [m^2/s^2]: ``J_x pose_ddot = J_theta theta_ddot + beta``."""
        p, single = as_batch(pose, "pose")
        td, _ = as_batch(theta_dot, "theta_dot")
        return _out(chunked(self._model.bias, (p, td), self._mode(mode)), single)

    def joint_reference(
        self,
        pose: ArrayLike,
        pose_dot: ArrayLike,
        pose_ddot: ArrayLike,
        mode: str | None = None,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Exact ``(theta, theta_dot, theta_ddot)`` [rad, rad/s, rad/s^2] of a Cartesian
        reference (Jacobians and bias, no finite differences)."""
        p, single = as_batch(pose, "pose")
        pd, _ = as_batch(pose_dot, "pose_dot")
        pdd, _ = as_batch(pose_ddot, "pose_ddot")
        a, b, c = chunked(self._model.joint_reference, (p, pd, pdd), self._mode(mode))
        return _out(a, single), _out(b, single), _out(c, single)

    def singularity_measures(
        self, pose: ArrayLike, mode: str | None = None
    ) -> dict[str, FloatArray]:
        """Measures at each pose, never raising (NaN where unreachable): ``reachable``,
        ``unreachable_limb`` (1-based; 0 if reachable, -1 for a non-finite pose), ``det_jx``,
        ``det_jx_normalized``,
        ``min_jtheta_normalized``, ``min_jtheta_limb``, ``jx_inverse_condition``,
        ``j_condition`` (of ``diag(1,1,1,L) J``), ``min_arm_distance`` [m]."""
        p, single = as_batch(pose, "pose")
        d = chunked(self._model.singularity_measures, (p,), self._mode(mode))
        return {k: _out(np.asarray(v), single) for k, v in d.items()}

    def usable(
        self,
        pose: ArrayLike,
        mode: str | None = None,
        *,
        parallel: float | None = None,
        serial: float | None = None,
        condition: float | None = None,
        max_jump: float | None = None,
    ) -> Usability:
        """The core's one usability check of each pose (the home search, the workspace map and
        the trajectory check use it): reachable, ``phi`` within the platform's travel,
        singularity measures above ``parallel`` / ``serial`` (default: the robot's
        thresholds), condition number of ``diag(1,1,1,L) J`` at most ``condition``, joints
        within their limits, arms at least ``limits.arm_clearance`` apart, and (for a batch)
        no joint angle changing by more than ``max_jump`` [rad] between consecutive samples.
        Never raises for a bad pose: the verdict says what fails."""
        p, single = as_batch(pose, "pose")
        opts = {}
        for key, value in (
            ("parallel", parallel),
            ("serial", serial),
            ("condition", condition),
            ("max_jump", max_jump),
        ):
            if value is not None:
                opts[key] = _checks.real(key, value, nonneg=True, allow_inf=True)
        d = self._model.usable(p, self._mode(mode), **opts)
        f = self._flat
        lo, hi = self.joint_limits
        criteria = {
            **self.singularity_thresholds,
            "condition": math.inf,
            "max_jump": math.inf,
            **opts,
            "theta_min": lo,
            "theta_max": hi,
            "phi_min": f["platform.phi_min"],
            "phi_max": f["platform.phi_max"],
            "arm_clearance": f["limits.arm_clearance"],
        }
        criteria = {k: v for k, v in criteria.items() if not (np.isscalar(v) and v == math.inf)}
        return Usability(
            **{k: _out(np.asarray(v), single) for k, v in d.items()}, criteria=criteria
        )

    def loop_geometry(
        self, pose: ArrayLike, mode: str | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(theta, elbows B_i, platform joints C_i)``, shapes ``(4,)``, ``(4, 3)``, ``(4, 3)``
        [rad, m, m]."""
        p, single = as_batch(pose, "pose")
        a, b, c = chunked(self._model.loop_geometry, (p,), self._mode(mode))
        return _out(a, single), _out(b, single), _out(c, single)

    def elbow_velocities(
        self, pose: ArrayLike, theta_dot: ArrayLike, mode: str | None = None
    ) -> FloatArray:
        """Elbow velocities ``Bdot_i = theta_dot_i u_i x (B_i - A_i)`` [m/s], shape ``(4, 3)``
        (or ``(N, 4, 3)``), at ``pose`` with joint rates ``theta_dot`` [rad/s] (the core's loop
        geometry)."""
        p, single = as_batch(pose, "pose")
        td, _ = as_batch(theta_dot, "theta_dot")
        return _out(self._model.elbow_velocities(p, td, self._mode(mode)), single)

    def arm_distances(self, theta: ArrayLike) -> FloatArray:
        """Shortest distance between the proximal-arm segments of the pairs
        ``(1,2), (1,3), (1,4), (2,3), (2,4), (3,4)`` [m]."""
        t, single = as_batch(theta, "theta")
        return _out(chunked(self._model.arm_distances, (t,)), single)

    def describe_mode(
        self, pose: ArrayLike | None = None, mode: str | None = None
    ) -> ModeDescription:
        """Where each elbow lies in ``mode`` at ``pose`` (default: home), and which arms cross
        or collide."""
        mode = self._mode(mode) or self.working_mode
        p = self.home if pose is None else _checks.vector("pose", pose, 4, unit="[m, m, m, rad]")
        theta, elbows, _ = self.loop_geometry(p, mode)
        bases = np.array(self._flat["limb.base"])
        limbs = []
        for i in range(4):
            outward = float(np.dot(elbows[i, :2] - bases[i, :2], bases[i, :2])) > 0.0
            limbs.append(LimbMode(i + 1, mode[i], elbows[i], outward))
        dist = self.arm_distances(theta)
        axes = self.arm_axes
        clearance = float(self._flat["limits.arm_clearance"])
        pairs = []
        for (a, b), d in zip(_ARM_PAIRS, dist, strict=True):
            ua, ub = axes[a - 1], axes[b - 1]
            coplanar = bool(
                abs(abs(np.dot(ua, ub)) - 1.0) < 1e-9
                and abs(np.dot(ua, bases[a - 1] - bases[b - 1])) < 1e-9
            )
            pairs.append(
                ArmPair((a, b), float(d), coplanar, coplanar and d < 1e-9, bool(d < clearance))
            )
        return ModeDescription(mode, p, theta, tuple(limbs), tuple(pairs))

    # ---------------------------------------------------------------------- dynamics
    # The functions of schoenflies.dynamics take the robot first, so they are its methods.
    dynamics_terms = _dynamics.dynamics_terms
    inverse_dynamics = _dynamics.inverse_dynamics
    forward_dynamics = _dynamics.forward_dynamics
    energy = _dynamics.energy
    torque_profile = _dynamics.torque_profile

    def workspace(self, **kw: Any) -> Any:
        """The reachable, non-singular region on a grid; see ``schoenflies.workspace``."""
        from .workspace import workspace

        return workspace(self, **kw)

    def to_mjcf(self, pose: ArrayLike | None = None, **kw: Any) -> str:
        """The robot as a MuJoCo MJCF model assembled at ``pose``; see
        :func:`schoenflies.mujoco.to_mjcf` (needs no ``mujoco`` package)."""
        from .mujoco import to_mjcf

        return to_mjcf(self, pose, **kw)
