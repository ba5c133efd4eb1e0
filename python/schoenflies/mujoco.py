"""Independent validation in MuJoCo: MJCF export, assembly, and MuJoCo as a plant of the
native closed loop (``schoenflies.simulate(..., plant="mujoco")``).

The paper checked its model against a Simscape multibody testbed; this module plays that role
with MuJoCo (``pip install 'schoenflies[mujoco]'``). MuJoCo integrates the full multibody
mechanism in maximal-ish coordinates (a kinematic tree closed by equality constraints), so it
shares nothing with the core's projected model but the parameters: agreement is evidence.

The mechanism (``docs/mujoco.md`` gives the reasons and the solver settings):

- proximal arm ``i``: a body at ``A_i`` with frame ``R_i = Rz(pan_i) Ry(tilt_i)``, a hinge
  about its local ``z = u_i`` whose coordinate **is** ``theta_i`` (``ref`` = the assembly
  angle), mass ``arm_mass`` at ``arm_com`` along the arm, ``arm_inertia`` about the axis, and
  ``rotor_inertia`` as the hinge's ``armature``;
- distal parallelogram ``i``: two slender rods (``distal_mass / 2`` each, ``m l^2 / 12``
  transverse, a thin tube's ``m r_t^2`` axial) on ball joints at the ends of the elbow bar
  ``B_i +/- w u_i`` and closed by ``connect`` equalities at ``C_i +/- w u_i`` on the
  sub-platform; ``w`` = :data:`BAR_HALF_WIDTH`. The bars are parallel to ``u_i``, the only
  direction for which a translating platform keeps both rods parallel for every ``theta_i``;
- carrier sub-platform (the screw's lower one): three world-aligned slide joints
  (``x, y, z``): it translates only;
- slider sub-platform (the screw's upper one): a slide ``transmission`` along the platform
  axis on the carrier; end effector + payload: a hinge about ``z`` on the carrier (``phi``);
  the transmission (screw or rack and pinion, ``Robot.platform``) is a ``tendon`` equality
  (the relative slide minus ``h / 2 pi`` times the hinge, held constant:
  ``travel - offset = h phi / 2 pi``).

Orientation of the sub-platforms is constrained explicitly (slide joints only) rather than
left to the parallelograms: see ``docs/mujoco.md``.

``mujoco`` is imported lazily; :func:`to_mjcf` needs only numpy.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _checks, _core
from .errors import MissingDependencyError, ParameterError, SimulationDivergedError

if TYPE_CHECKING:
    from .robot import Robot

__all__ = [
    "BAR_HALF_WIDTH",
    "ROD_TUBE_RADIUS",
    "SOLVER",
    "MujocoPlant",
    "OpenLoopResult",
    "run_open_loop",
    "to_mjcf",
]

FloatArray = NDArray[np.float64]

#: Half-width ``w`` of the parallelogram bars at the elbow and at the platform [m]: the rods
#: run from ``B_i +/- w u_i`` to ``C_i +/- w u_i``. Any value gives the same dynamics (the
#: bars are parallel to ``u_i`` and the platform translates); 30 mm is the order of the
#: Ragnar prototype's ball-joint spacing.
BAR_HALF_WIDTH = 0.03

#: Radius of the carbon tube used for the rods' axial inertia ``m r^2`` [m]. The spin of a
#: ball-ball rod about its own axis is free; with an axisymmetric inertia and constraint forces
#: through the axis it keeps its initial (zero) rate, so it adds no energy.
ROD_TUBE_RADIUS = 0.005

#: Solver settings written into the MJCF (see ``docs/mujoco.md``). ``timestep`` is the default
#: physics step [s]; the plant loop may subdivide a control period further.
SOLVER: dict[str, Any] = {
    "timestep": 1.0e-4,
    "integrator": "RK4",
    "solver": "Newton",
    "iterations": 100,
    "tolerance": 1e-12,
    # Equalities: time constant 1 ms (>= 2 timesteps, MuJoCo's stability bound), critically
    # damped; impedance 0.9999 over the whole range: near-hard constraints.
    "solref": (1.0e-3, 1.0),
    "solimp": (0.9999, 0.9999, 0.001, 0.5, 2.0),
}

_SLIDER_COLOUR = "0.85 0.45 0.2 1"
_CARRIER_COLOUR = "0.25 0.55 0.85 1"


# ------------------------------------------------------------------------------- rotations
def _rz(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _quat_of(m: FloatArray) -> FloatArray:
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix (Shepperd's method)."""
    t = np.trace(m)
    if t > 0.0:
        s = 2.0 * math.sqrt(1.0 + t)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        k = int(np.argmax(np.diag(m)))
        i, j, n = k, (k + 1) % 3, (k + 2) % 3
        s = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[n, n])
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (m[n, j] - m[j, n]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + n] = (m[n, i] + m[i, n]) / s
    qa = np.array(q)
    return qa / np.linalg.norm(qa) * (1.0 if qa[0] >= 0.0 else -1.0)


def _rot_of(q: FloatArray) -> FloatArray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _align_x(d: FloatArray) -> FloatArray:
    """Rotation matrix taking ``e_x`` to the unit vector ``d`` by the shortest rotation."""
    d = d / np.linalg.norm(d)
    ex = np.array([1.0, 0.0, 0.0])
    v = np.cross(ex, d)
    c = float(d[0])
    if c < -1.0 + 1e-12:  # opposite: half turn about z
        return np.diag([-1.0, -1.0, 1.0])
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def _v(a: ArrayLike) -> str:
    return " ".join(repr(float(x)) for x in np.asarray(a, dtype=float).reshape(-1))


# ------------------------------------------------------------------------------------ MJCF
@dataclass(frozen=True)
class _Geometry:
    """Everything of the robot the MJCF and the assembly need, in SI."""

    base: FloatArray  # (4, 3) A_i
    frames: FloatArray  # (4, 3, 3) R_i, the core's
    slider: tuple[bool, ...]  # limb i on the slider
    b: float
    link: float  # l
    lead: float  # h / 2 pi [m/rad], the core's
    axis: FloatArray  # (3,) unit axis of the transmission, the core's

    @classmethod
    def of(cls, robot: Robot) -> _Geometry:
        f = robot.params
        pf = robot.platform
        return cls(
            base=np.asarray(f["limb.base"], dtype=float),
            frames=robot.arm_frames,
            slider=pf.slider,
            b=float(f["geometry.b"]),
            link=float(f["geometry.l"]),
            lead=pf.lead,
            axis=pf.axis,
        )


def to_mjcf(
    robot: Robot,
    pose: ArrayLike | None = None,
    *,
    friction: bool = True,
    timestep: float | None = None,
    bar_half_width: float = BAR_HALF_WIDTH,
) -> str:
    """The robot as an MJCF model (XML text), assembled at ``pose`` (default: ``robot.home``).

    Args:
        robot: the robot; masses, inertias and gravity come from its parameters.
        pose: ``(x, y, z, phi)`` [m, m, m, rad] of the reference configuration ``qpos0``;
            every equality constraint is satisfied there (from ``robot.loop_geometry``).
        friction: write the viscous joint friction ``friction.viscous`` as hinge ``damping``.
            The smoothed Coulomb part has no MJCF form: :class:`MujocoPlant` applies it.
        timestep: physics step [s] (default ``SOLVER["timestep"]``).
        bar_half_width: ``w`` [m], see :data:`BAR_HALF_WIDTH`.

    Joint names: ``theta1..theta4`` (arm hinges, ``qpos`` = ``theta_i``), ``rod{i}a``,
    ``rod{i}b`` (balls), ``x, y, z`` (carrier, ``qpos`` = ``p``), ``transmission``
    (slider on carrier along the platform axis, ``qpos`` = ``offset + h phi / 2 pi``),
    ``phi``. Sites ``joint1..joint4``: the platform joints ``C_i`` on their sub-platform
    (``slider`` or ``carrier``). Actuators ``motor1..4`` are
    torque motors on the hinges (``ctrl`` = ``tau`` [N m]).
    """
    geo = _Geometry.of(robot)
    f = robot.params
    pose0 = robot.home if pose is None else _checks.vector("pose", pose, 4, unit="[m, m, m, rad]")
    friction = _checks.boolean("friction", friction)
    theta0, elbows, joints = robot.loop_geometry(pose0)
    w = _checks.real("bar_half_width", bar_half_width, nonneg=True, unit="m")
    dt = _checks.real(
        "timestep", SOLVER["timestep"] if timestep is None else timestep, positive=True, unit="s"
    )

    g = float(f["inertia.gravity"])
    m_arm = float(f["inertia.arm_mass"])
    arm_com = float(f["inertia.arm_com"])
    i_arm_com = float(f["inertia.arm_inertia"]) - m_arm * arm_com**2  # about the CoM, || u_i
    rotor = float(f["inertia.rotor_inertia"])
    m_rod = float(f["inertia.distal_mass"]) / 2.0
    i_rod_t = m_rod * geo.link**2 / 12.0
    i_rod_a = max(m_rod * ROD_TUBE_RADIUS**2, 1e-12)
    viscous = np.asarray(f["friction.viscous"], dtype=float) if friction else np.zeros(4)
    m_up = float(f["inertia.slider_mass"])
    m_low = float(f["inertia.carrier_mass"])
    m_ee = float(f["inertia.ee_mass"]) + float(f["inertia.payload"])
    i_ee = float(f["inertia.ee_inertia"]) + float(f["inertia.payload_inertia"])
    travel0 = float(robot.slider_travel(pose0))
    solref = _v(SOLVER["solref"])
    solimp = _v(SOLVER["solimp"])
    tiny = 1e-9  # inertia of bodies whose rotation is locked (MuJoCo wants it positive)

    def inertial(pos: ArrayLike, mass: float, diag: ArrayLike) -> str:
        d = np.maximum(np.asarray(diag, dtype=float), tiny)
        return f'<inertial pos="{_v(pos)}" mass="{max(mass, tiny)!r}" diaginertia="{_v(d)}"/>'

    out: list[str] = []
    add = out.append
    add(f'<mujoco model="schoenflies {robot.working_mode}">')
    add('  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>')
    add(
        f'  <option timestep="{dt!r}" integrator="{SOLVER["integrator"]}" '
        f'solver="{SOLVER["solver"]}" iterations="{SOLVER["iterations"]}" '
        f'tolerance="{SOLVER["tolerance"]!r}" gravity="0 0 {-g!r}">'
    )
    add('    <flag contact="disable"/>')
    add("  </option>")
    add("  <visual>")
    add('    <global offwidth="960" offheight="720"/>')
    add('    <headlight ambient="0.35 0.35 0.35" diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1"/>')
    add("  </visual>")
    add("  <asset>")
    add(
        '    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.92 0.94 0.97" '
        'rgb2="0.7 0.75 0.82" width="256" height="256"/>'
    )
    add("  </asset>")
    add("  <default>")
    add('    <geom contype="0" conaffinity="0" group="1"/>')
    add("  </default>")
    add("  <worldbody>")
    add('    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>')
    add(
        '    <geom name="base" type="box" size="0.34 0.16 0.01" pos="0 0 0.03" '
        'rgba="0.5 0.5 0.5 0.4"/>'
    )
    for i in range(4):
        n = i + 1
        arm_frame = geo.frames[i] @ _rz(float(theta0[i]))
        add(f'    <body name="arm{n}" pos="{_v(geo.base[i])}" quat="{_v(_quat_of(arm_frame))}">')
        add(
            f'      <joint name="theta{n}" type="hinge" axis="0 0 1" ref="{float(theta0[i])!r}" '
            f'armature="{rotor!r}" damping="{float(viscous[i])!r}"/>'
        )
        add("      " + inertial([arm_com, 0, 0], m_arm, [tiny, i_arm_com, i_arm_com]))
        add(
            f'      <geom type="capsule" fromto="0 0 0 {geo.b!r} 0 0" size="0.012" '
            'rgba="0.15 0.15 0.15 1"/>'
        )
        add(
            f'      <geom type="capsule" fromto="{geo.b!r} 0 {-w!r} {geo.b!r} 0 {w!r}" '
            'size="0.008" rgba="0.15 0.15 0.15 1"/>'
        )
        # rod direction at assembly, in the arm frame
        n_world = (joints[i] - elbows[i]) / geo.link
        rod_rot = _align_x(arm_frame.T @ n_world)
        for side, sgn in (("a", 1.0), ("b", -1.0)):
            add(
                f'      <body name="rod{n}{side}" pos="{_v([geo.b, 0.0, sgn * w])}" '
                f'quat="{_v(_quat_of(rod_rot))}">'
            )
            add(f'        <joint name="rod{n}{side}" type="ball"/>')
            add("        " + inertial([geo.link / 2, 0, 0], m_rod, [i_rod_a, i_rod_t, i_rod_t]))
            add(
                f'        <geom type="capsule" fromto="0 0 0 {geo.link!r} 0 0" size="0.005" '
                'rgba="0.3 0.3 0.3 1"/>'
            )
            add("      </body>")
        add("    </body>")
    # carrier (translates), slider on the transmission's slide, end effector on a hinge
    add(f'    <body name="carrier" pos="{_v(pose0[:3])}">')
    for k, ax in enumerate(("x", "y", "z")):
        axis = _v(np.eye(3)[k])
        add(f'      <joint name="{ax}" type="slide" axis="{axis}" ref="{float(pose0[k])!r}"/>')
    add("      " + inertial([0, 0, 0], m_low, [tiny, tiny, tiny]))
    add(f'      <geom type="cylinder" size="0.11 0.006" rgba="{_CARRIER_COLOUR}"/>')
    # Sites joint{i}: the platform joints C_i on their sub-platform (bodies that never turn).
    slider0 = robot.slider_centre(pose0)
    for i in range(4):
        if not geo.slider[i]:
            add(f'      <site name="joint{i + 1}" pos="{_v(joints[i] - pose0[:3])}" size="0.004"/>')
    add(f'      <body name="slider" pos="{_v(travel0 * geo.axis)}">')
    add(
        f'        <joint name="transmission" type="slide" axis="{_v(geo.axis)}" ref="{travel0!r}"/>'
    )
    add("        " + inertial([0, 0, 0], m_up, [tiny, tiny, tiny]))
    add(f'        <geom type="cylinder" size="0.11 0.006" rgba="{_SLIDER_COLOUR}"/>')
    for i in range(4):
        if geo.slider[i]:
            add(f'        <site name="joint{i + 1}" pos="{_v(joints[i] - slider0)}" size="0.004"/>')
    add("      </body>")
    add(f'      <body name="ee" quat="{_v(_quat_of(_rz(float(pose0[3]))))}">')
    add(f'        <joint name="phi" type="hinge" axis="0 0 1" ref="{float(pose0[3])!r}"/>')
    add("        " + inertial([0, 0, 0], m_ee, [i_ee, i_ee, i_ee]))
    add('        <geom type="cylinder" size="0.012 0.04" pos="0 0 -0.04" rgba="0.7 0.7 0.7 1"/>')
    add(
        '        <geom type="box" size="0.025 0.025 0.025" pos="0 0 -0.105" rgba="0.9 0.75 0.2 1"/>'
    )
    add("      </body>")
    add("    </body>")
    add("  </worldbody>")
    add("  <equality>")
    for i in range(4):
        n = i + 1
        plat = "slider" if geo.slider[i] else "carrier"
        for side in ("a", "b"):
            add(
                f'    <connect name="loop{n}{side}" body1="rod{n}{side}" body2="{plat}" '
                f'anchor="{geo.link!r} 0 0" solref="{solref}" solimp="{solimp}"/>'
            )
    # The transmission as a fixed tendon travel - (h/2pi) phi held at its assembly length (a
    # tendon equality's impedance is scaled by the tendon's true inverse weight; a joint
    # equality's is not scaled by the coefficient and came out 2 % soft here).
    add(
        f'    <tendon name="transmission" tendon1="transmission" solref="{solref}" '
        f'solimp="{solimp}"/>'
    )
    add("  </equality>")
    add("  <tendon>")
    add('    <fixed name="transmission">')
    add('      <joint joint="transmission" coef="1"/>')
    add(f'      <joint joint="phi" coef="{-geo.lead!r}"/>')
    add("    </fixed>")
    add("  </tendon>")
    add("  <actuator>")
    for i in range(4):
        add(f'    <motor name="motor{i + 1}" joint="theta{i + 1}" gear="1"/>')
    add("  </actuator>")
    add("</mujoco>")
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------------------ the plant
def _import_mujoco() -> Any:
    try:
        import mujoco
    except ImportError as e:  # pragma: no cover - exercised without the extra only
        raise MissingDependencyError(
            "MuJoCo is not installed (it is an optional extra): pip install 'schoenflies[mujoco]'",
            key="mujoco",
        ) from e
    return mujoco


@dataclass
class MujocoPlant:
    """The robot in MuJoCo: model, data, assembly at a pose, and sampled-data stepping.

    Build with ``MujocoPlant(robot)``; :meth:`reset` assembles any reachable pose (positions
    and velocities satisfy every equality). ``theta``/``theta_dot`` read the arm hinges.

    It is a plant of the native closed loop (``schoenflies.simulate(..., plant="mujoco")`` or
    ``plant=MujocoPlant(...)``): :meth:`reset` and :meth:`step` return the state as a (4, 4)
    array of rows ``theta`` [rad], ``theta_dot`` [rad/s], ``pose`` [m, m, m, rad],
    ``pose_dot`` [m/s, rad/s], which the loop reads once per control period.

    Attributes:
        robot: the robot the model was built from.
        friction: apply the plant's joint friction (viscous as hinge damping in the MJCF,
            smoothed Coulomb ``coulomb tanh(theta_dot / velocity_scale)`` as
            ``qfrc_applied`` updated every physics step).
        timestep: physics step [s].
        lam: the paper's unmodelled term ``lam (sin theta - sin theta_dot)`` [N m] on the
            plant's joints (as ``plant_friction={"lambda": ...}`` of the built-in plants),
            applied with the Coulomb part.
        max_residual: largest loop-closure (``connect``) error since the last :meth:`reset`
            [m], sampled after every :meth:`step`.
        payload: a :class:`~schoenflies.PayloadSchedule` the end effector's payload follows
            (``None``: the robot's ``inertia.payload``, constant). Before every control period
            the ``ee`` body's mass and inertia are set to the end effector's plus the part's
            in force at the period's start (its inertia the robot's ``payload_inertia`` scaled
            by ``mass / payload``, as the core's plant; ``docs/payload.md``) and MuJoCo's
            constants that depend on ``body_mass`` are recomputed (``mj_setConst`` on a scratch
            ``MjData``: the state is not touched).
        t0: the time [s] of :meth:`reset` on the schedule's clock (the run's start).
    """

    robot: Robot
    friction: bool = True
    timestep: float = SOLVER["timestep"]
    pose0: FloatArray | None = None
    lam: float = 0.0
    payload: Any = None
    t0: float = 0.0
    model: Any = field(init=False, repr=False)
    data: Any = field(init=False, repr=False)

    def __post_init__(self) -> None:
        from .payload import PayloadSchedule

        self.lam = _checks.real("lam", self.lam, nonneg=True, unit="N m")
        self.t0 = _checks.real("t0", self.t0, unit="s")
        if self.payload is not None and not isinstance(self.payload, PayloadSchedule):
            raise ParameterError(
                f"payload = {_checks.show(self.payload)}: expected a schoenflies.PayloadSchedule "
                "or None (a fixed payload is the robot's inertia.payload)",
                key="payload",
            )
        mj = _import_mujoco()
        self._mj = mj
        self._geo = _Geometry.of(self.robot)
        xml = to_mjcf(self.robot, self.pose0, friction=self.friction, timestep=self.timestep)
        self.xml = xml
        self.model = mj.MjModel.from_xml_string(xml)
        self.data = mj.MjData(self.model)
        m = self.model

        def jq(name: str) -> int:
            return int(m.jnt_qposadr[m.joint(name).id])

        def jv(name: str) -> int:
            return int(m.jnt_dofadr[m.joint(name).id])

        self._q_theta = np.array([jq(f"theta{i + 1}") for i in range(4)])
        self._v_theta = np.array([jv(f"theta{i + 1}") for i in range(4)])
        self._q_rod = [[jq(f"rod{i + 1}{s}") for s in "ab"] for i in range(4)]
        self._v_rod = [[jv(f"rod{i + 1}{s}") for s in "ab"] for i in range(4)]
        self._q_pose = np.array([jq("x"), jq("y"), jq("z"), jq("phi")])
        self._v_pose = np.array([jv("x"), jv("y"), jv("z"), jv("phi")])
        self._q_travel, self._v_travel = jq("transmission"), jv("transmission")
        self._site_joint = np.array([m.site(f"joint{i + 1}").id for i in range(4)])
        # rod frames relative to their arm at qpos0 (ball quaternion = identity)
        self._rod_quat0 = [
            [_rot_of(m.body_quat[m.body(f"rod{i + 1}{s}").id]) for s in "ab"] for i in range(4)
        ]
        self._eq = None
        self.max_residual = 0.0
        self.time = 0.0
        f = self.robot._flat
        self._ee_body = m.body("ee").id
        self._ee_mass = float(f["inertia.ee_mass"])
        self._ee_inertia = float(f["inertia.ee_inertia"])
        m_p = float(f["inertia.payload"])
        self._inertia_per_kg = float(f["inertia.payload_inertia"]) * (1.0 / m_p) if m_p > 0 else 0.0
        self._payload_now = float("nan")
        self._scratch = mj.MjData(m) if self.payload is not None else None

    # ---- state ---------------------------------------------------------------------------
    @property
    def theta(self) -> FloatArray:
        """Arm angles [rad] (the hinge coordinates)."""
        return np.array(self.data.qpos[self._q_theta])

    @property
    def theta_dot(self) -> FloatArray:
        return np.array(self.data.qvel[self._v_theta])

    @property
    def pose(self) -> FloatArray:
        """``(x, y, z, phi)`` of MuJoCo's platform bodies [m, m, m, rad]."""
        return np.array(self.data.qpos[self._q_pose])

    @property
    def pose_dot(self) -> FloatArray:
        return np.array(self.data.qvel[self._v_pose])

    def state(self) -> FloatArray:
        """The state as rows ``theta``, ``theta_dot``, ``pose``, ``pose_dot`` (4, 4)."""
        d = self.data
        return np.stack(
            (
                d.qpos[self._q_theta],
                d.qvel[self._v_theta],
                d.qpos[self._q_pose],
                d.qvel[self._v_pose],
            )
        )

    def reset(self, pose: ArrayLike | None = None, pose_dot: ArrayLike | None = None) -> FloatArray:
        """Assemble the mechanism at ``pose`` moving with ``pose_dot`` (default: the model's
        reference pose, at rest): hinge angles and rates from the core's kinematics, rod
        orientations from ``B_i, C_i``, rod rates from ``Cdot_i - Bdot_i`` (no spin). Returns
        :meth:`state`."""
        mj, m, d, geo = self._mj, self.model, self.data, self._geo
        p = np.asarray(
            self.robot.home
            if pose is None and self.pose0 is None
            else (self.pose0 if pose is None else pose),
            dtype=float,
        ).reshape(4)
        pd = np.zeros(4) if pose_dot is None else np.asarray(pose_dot, dtype=float).reshape(4)
        theta, elbows, joints = self.robot.loop_geometry(p)
        _, theta_dot, _ = self.robot.joint_reference(p, pd, np.zeros(4))
        mj.mj_resetData(m, d)
        d.qpos[self._q_theta] = theta
        d.qvel[self._v_theta] = theta_dot
        d.qpos[self._q_pose] = p
        d.qvel[self._v_pose] = pd
        d.qpos[self._q_travel] = self.robot.slider_travel(p)
        d.qvel[self._v_travel] = self.robot.slider_travel_rate(pd)
        cdots = self.robot.platform_joint_velocities(pd)
        bdots = self.robot.elbow_velocities(p, theta_dot)
        for i in range(4):
            arm = geo.frames[i] @ _rz(float(theta[i]))
            u = geo.frames[i][:, 2]
            n = (joints[i] - elbows[i]) / geo.link
            omega = np.cross(n, cdots[i] - bdots[i]) / geo.link  # rod rate, no spin [rad/s]
            for k in range(2):
                r0 = self._rod_quat0[i][k]
                ball = _align_x(r0.T @ (arm.T @ n))  # rotation within the rod's ref frame
                qa = self._q_rod[i][k]
                d.qpos[qa : qa + 4] = _quat_of(ball)
                rod_world = arm @ r0 @ ball
                va = self._v_rod[i][k]
                d.qvel[va : va + 3] = rod_world.T @ (omega - theta_dot[i] * u)
        d.ctrl[:] = 0.0
        d.qfrc_applied[:] = 0.0
        self.time = 0.0
        mj.mj_forward(m, d)
        self._eq = d.efc_type == mj.mjtConstraint.mjCNSTR_EQUALITY
        self.max_residual = float(np.max(np.abs(d.efc_pos[self._eq][:24])))
        return self.state()

    # ---- stepping ------------------------------------------------------------------------
    def _joint_torque(self) -> FloatArray:
        """Joint torques MuJoCo has no MJCF form for: the core's friction law without its
        viscous part (MJCF joint damping), i.e. smoothed Coulomb friction and the ``lam``
        term, as ``qfrc_applied`` (sign: applied to the joints)."""
        if not (self.friction or self.lam):
            return np.zeros(4)
        f = _core.friction_torque(
            self.robot._model,
            self.theta[None],
            self.theta_dot[None],
            "plant" if self.friction else "none",
            float(self.lam),
            viscous=False,
        )
        return -f[0]

    def step(self, tau: ArrayLike, period: float | None = None) -> FloatArray:
        """Hold ``tau`` [N m] for ``period`` [s] (default: one physics step), in whole
        physics steps of ``timestep``; Coulomb friction and ``lam`` are updated every step.
        Returns :meth:`state`; :class:`SimulationDivergedError` if MuJoCo's state is not
        finite."""
        mj, m, d = self._mj, self.model, self.data
        n = 1 if period is None else max(1, round(period / m.opt.timestep))
        if period is not None and abs(n * m.opt.timestep - period) > 1e-9 * period:
            raise ParameterError(
                f"period = {period!r} s is not a whole number of MuJoCo steps of "
                f"{m.opt.timestep!r} s: choose a timestep that divides the control period",
                key="timestep",
                value=float(m.opt.timestep),
            )
        if self.payload is not None:
            # The mass in force at the period's start (the core's rule: a jump takes effect at
            # the first step at or after its instant, ON_BOUNDARY against rounding).
            self._set_payload(self.payload.mass_at(self.t0 + self.time + 1e-6 * n * m.opt.timestep))
        d.ctrl[:] = np.asarray(tau, dtype=float)
        applied = self.friction or self.lam
        for _ in range(n):
            if applied:
                d.qfrc_applied[self._v_theta] = self._joint_torque()
            mj.mj_step(m, d)
        self.time += n * m.opt.timestep
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise SimulationDivergedError(
                f"MuJoCo state is not finite at t = {self.time:.6f} s",
                time=self.time,
                value=float("nan"),
            )
        if self._eq is not None:
            res = float(np.max(np.abs(d.efc_pos[self._eq][:24])))
            self.max_residual = max(self.max_residual, res)
        return self.state()

    def _set_payload(self, mass: float) -> None:
        """The ``ee`` body with the part of ``mass`` [kg]: mass and inertia (the core's
        ``scheduled_params``: ``payload_inertia`` scaled with the mass), then MuJoCo's
        constants of ``body_mass`` (``body_subtreemass``, the inverse weights of the
        constraint solver) recomputed on a scratch ``MjData``."""
        if mass == self._payload_now:
            return
        m = self.model
        i_ee = self._ee_inertia + self._inertia_per_kg * mass
        m.body_mass[self._ee_body] = max(self._ee_mass + mass, 1e-9)
        m.body_inertia[self._ee_body] = max(i_ee, 1e-9)
        self._mj.mj_setConst(m, self._scratch)
        self._payload_now = mass

    def residuals(self) -> dict[str, float]:
        """Loop-closure errors of the current state (after ``mj_forward``).

        ``connect``: largest distance between a rod end and its platform point [m];
        ``transmission``: violation of the platform transmission,
        ``travel - offset = h phi / 2 pi`` [m];
        ``loop``: largest ``abs(|C_i - B_i| - l)``, the core's loop equation (2) on MuJoCo's
        state: ``B_i`` the core's elbow at MuJoCo's hinge angle (:meth:`Robot.elbows`),
        ``C_i`` MuJoCo's platform joint (site ``joint{i}`` on its sub-platform) [m];
        ``velocity``: largest constraint-velocity error of the equalities [m/s].
        """
        mj, m, d = self._mj, self.model, self.data
        mj.mj_forward(m, d)
        eq = d.efc_type == mj.mjtConstraint.mjCNSTR_EQUALITY
        pos, vel = d.efc_pos[eq], d.efc_vel[eq]
        connect = float(np.max(np.linalg.norm(pos[:24].reshape(8, 3), axis=1)))
        # MuJoCo's travel minus the core's at MuJoCo's phi.
        transmission = float(d.qpos[self._q_travel] - self.robot.slider_travel(self.pose))
        links = d.site_xpos[self._site_joint] - self.robot.elbows(self.theta)
        loop = float(np.max(np.abs(np.linalg.norm(links, axis=1) - self._geo.link)))
        return {
            "connect": connect,
            "transmission": abs(transmission),
            "loop": loop,
            "velocity": float(np.max(np.abs(vel))),
        }


# -------------------------------------------------------------------------------- open loop
@dataclass(frozen=True)
class OpenLoopResult:
    """MuJoCo driven open-loop by a torque history.

    Attributes:
        t: sample times (N,) [s]; theta, theta_dot: (N, 4) MuJoCo's arm state at ``t``;
        pose: (N, 4) MuJoCo's platform coordinates; residual: (N,) largest ``connect``
        error [m]; wall: wall-clock seconds of the stepping.
    """

    t: FloatArray
    theta: FloatArray
    theta_dot: FloatArray
    pose: FloatArray
    residual: FloatArray
    wall: float


def run_open_loop(
    plant: MujocoPlant,
    t: ArrayLike,
    tau: ArrayLike,
    pose0: ArrayLike,
    pose_dot0: ArrayLike | None = None,
) -> OpenLoopResult:
    """Apply the torque history ``tau(t)`` ((N, 4) [N m] at times ``t`` (N,) [s]) to MuJoCo
    from the assembled state ``(pose0, pose_dot0)``; ``tau`` is linearly interpolated and
    held over each physics step at its midpoint value. Returns the state at every ``t``."""
    mj, m, d = plant._mj, plant.model, plant.data
    tt = np.asarray(t, dtype=float).reshape(-1)
    tq = np.asarray(tau, dtype=float).reshape(-1, 4)
    if tq.shape[0] != tt.shape[0]:
        raise ParameterError(f"tau has {tq.shape[0]} rows, t has {tt.shape[0]}", key="tau")
    plant.reset(pose0, pose_dot0)
    dt = float(m.opt.timestep)
    out_th, out_thd, out_p, out_r = [], [], [], []
    eq = None
    start = time.perf_counter()
    now = tt[0]
    for k in range(tt.shape[0]):
        while now < tt[k] - 1e-12:
            h = min(dt, tt[k] - now)
            m.opt.timestep = h
            mid = now + h / 2
            d.ctrl[:] = [np.interp(mid, tt, tq[:, j]) for j in range(4)]
            if plant.friction or plant.lam:
                d.qfrc_applied[plant._v_theta] = plant._joint_torque()
            mj.mj_step(m, d)
            now += h
        mj.mj_forward(m, d)
        if eq is None:
            eq = d.efc_type == mj.mjtConstraint.mjCNSTR_EQUALITY
        out_th.append(plant.theta)
        out_thd.append(plant.theta_dot)
        out_p.append(plant.pose)
        out_r.append(float(np.max(np.abs(d.efc_pos[eq][:24]))))
    m.opt.timestep = dt
    wall = time.perf_counter() - start
    return OpenLoopResult(
        tt, np.array(out_th), np.array(out_thd), np.array(out_p), np.array(out_r), wall
    )
