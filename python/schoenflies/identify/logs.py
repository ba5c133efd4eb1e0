"""Measured logs: CSV and MCAP (ROS 2 ``sensor_msgs/JointState``) in, MCAP out.

A :class:`Log` is what identification needs: time, joint angles, joint torques (and, if
recorded, joint rates), on a uniform time grid.

**CSV** (``docs/identification.md``): a header row of column names that carry their unit,
then one row per sample; lines starting with ``#`` are comments.

==================  ========  =========================================================
column              unit      required
==================  ========  =========================================================
``t_s``             s         yes, strictly increasing
``theta_{i}_rad``   rad       yes, i = 1..4 (or ``theta_{i}_deg`` in degrees)
``tau_{i}_Nm``      N m       yes, the joint torque (motor side, reflected to the joint)
``theta_dot_{i}_rad_s`` rad/s no (not used unless ``velocity="log"``)
==================  ========  =========================================================

Other columns are ignored, so the CSV that :meth:`SimulationResult.to_csv` writes is a log.

**MCAP**: ``sensor_msgs/msg/JointState`` messages (``position`` [rad], ``velocity`` [rad/s],
``effort`` [N m]) on one topic; the joints are found by name (default ``theta1..theta4``, the
names of the MJCF export). Time is the message header stamp. Irregular stamps are
resampled onto a uniform grid at the median rate (positions and rates by cubic spline,
torques linearly); a gap longer than ``max_gap`` periods is an error.
:func:`write_mcap` writes a :class:`SimulationResult` as ``/joint_states`` (the plant),
``/joint_reference`` (the reference) and ``/platform_pose`` (``geometry_msgs/PoseStamped``),
for Foxglove, PlotJuggler or ``ros2 bag``.
"""

from __future__ import annotations

import io
import math
import os
import struct
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _checks
from .._files import decode_text
from ..errors import LogError, MissingDependencyError, ParameterError

__all__ = [
    "JOINT_NAMES",
    "MIN_SAMPLES",
    "Log",
    "load_log",
    "read_csv",
    "read_mcap",
    "write_mcap",
]

FloatArray = NDArray[np.float64]

#: Joint names of the MCAP logs written here (and of the MJCF export).
JOINT_NAMES = ("theta1", "theta2", "theta3", "theta4")
#: Fewest samples a log may have.
MIN_SAMPLES = 50
#: Shortest and longest median sample period of a log [s] (1 MHz to 0.1 Hz): outside, the
#: time column is in another unit than seconds (or is not time).
MIN_PERIOD, MAX_PERIOD = 1e-6, 10.0

_JOINT_STATE = """std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""

_POSE_STAMPED = """std_msgs/Header header
geometry_msgs/Pose pose
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Pose
geometry_msgs/Point position
geometry_msgs/Quaternion orientation
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
================================================================================
MSG: geometry_msgs/Quaternion
float64 x
float64 y
float64 z
float64 w
"""


@dataclass(frozen=True, eq=False)
class Log:
    """A measured (or simulated) joint log on a uniform grid.

    Attributes:
        t: time (N,) [s], uniform.
        theta: joint angles (N, 4) [rad].
        tau: joint torques (N, 4) [N m].
        theta_dot: joint rates (N, 4) [rad/s], or None if not recorded.
        hold: True if ``tau[k]`` is a command held over ``[t_k, t_k+1)`` (a sampled-data
            controller's output, e.g. a :class:`SimulationResult` with a control rate); False
            if it is the torque at ``t_k`` (a sensor or current measurement).
        source: where it came from (file name, ``"SimulationResult"``).
        notes: what was done on loading (resampling, conversions).
    """

    t: FloatArray
    theta: FloatArray
    tau: FloatArray
    theta_dot: FloatArray | None = None
    hold: bool = False
    source: str = "arrays"
    notes: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).reshape(-1)
        arrays: dict[str, FloatArray | None] = {"theta": self.theta, "tau": self.tau}
        if self.theta_dot is not None:
            arrays["theta_dot"] = self.theta_dot
        for name, a in arrays.items():
            a = np.asarray(a, dtype=float)
            if a.ndim != 2 or a.shape != (t.size, 4):
                raise LogError(
                    f"{self.source}: {name} has shape {a.shape}, expected ({t.size}, 4) to match t",
                    key=name,
                    value=a.shape,
                )
            object.__setattr__(self, name, a)
        object.__setattr__(self, "t", t)
        _check_samples(self.source, t, arrays)

    @property
    def rate(self) -> float:
        """Sample rate [Hz]."""
        return float((self.t.size - 1) / (self.t[-1] - self.t[0]))

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])

    def __len__(self) -> int:
        return int(self.t.size)

    def with_measurement(
        self,
        *,
        encoder_counts: int | None = None,
        torque_noise: float = 0.0,
        seed: int = 0,
    ) -> Log:
        """The log as sensors would record it: angles rounded to ``2 pi / encoder_counts``
        (e.g. ``2**17`` counts/rev), white Gaussian noise of std ``torque_noise`` [N m] on
        every torque sample; the recorded rates are dropped (an encoder gives angles)."""
        theta = self.theta
        notes = list(self.notes)
        if encoder_counts is not None:
            if int(encoder_counts) < 4:
                raise ParameterError(
                    f"encoder_counts = {encoder_counts} must be >= 4", key="encoder_counts"
                )
            q = 2.0 * math.pi / int(encoder_counts)
            theta = np.round(theta / q) * q
            notes.append(f"angles quantised to {int(encoder_counts)} counts/rev")
        tau = self.tau
        if torque_noise:
            torque_noise = _checks.real("torque_noise", torque_noise, nonneg=True, unit="N m")
            rng = np.random.default_rng(seed)
            tau = tau + torque_noise * rng.standard_normal(tau.shape)
            notes.append(f"Gaussian torque noise, std {torque_noise:g} N m")
        return replace(self, theta=theta, tau=tau, theta_dot=None, notes=tuple(notes))

    def slice(self, start: float, stop: float) -> Log:
        """The samples with ``start <= t <= stop`` [s]."""
        k = (self.t >= start) & (self.t <= stop)
        return replace(
            self,
            t=self.t[k],
            theta=self.theta[k],
            tau=self.tau[k],
            theta_dot=None if self.theta_dot is None else self.theta_dot[k],
        )


def _check_samples(source: str, t: FloatArray, arrays: dict[str, Any]) -> None:
    if t.size < MIN_SAMPLES:
        raise LogError(
            f"{source}: {t.size} samples; identification needs at least {MIN_SAMPLES}",
            key="t",
            value=t.size,
        )
    bad = ~np.isfinite(t)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise LogError(f"{source}: t[{k}] = {t[k]} is not finite", key="t", sample=k)
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        k = int(np.argmax(dt <= 0.0)) + 1
        raise LogError(
            f"{source}: time is not strictly increasing at sample {k}: t = {t[k - 1]:.9g} s "
            f"then {t[k]:.9g} s",
            key="t",
            sample=k,
            time=float(t[k]),
        )
    for name, a in arrays.items():
        bad = ~np.isfinite(a)
        if np.any(bad):
            k, i = (int(v) for v in np.argwhere(bad)[0])
            raise LogError(
                f"{source}: {name} of joint {i + 1} is {a[k, i]} at sample {k} (t = {t[k]:.6g} s)",
                key=f"{name}_{i + 1}",
                sample=k,
                time=float(t[k]),
                limb=i + 1,
            )


def _uniform(
    source: str,
    t: FloatArray,
    theta: FloatArray,
    tau: FloatArray,
    theta_dot: FloatArray | None,
    max_gap: float,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None, list[str]]:
    """Resample onto a uniform grid at the median rate if the stamps are irregular."""
    arrays: dict[str, Any] = {"theta": theta, "tau": tau}
    if theta_dot is not None:
        arrays["theta_dot"] = theta_dot
    _check_samples(source, t, arrays)
    dt = np.diff(t)
    h = float(np.median(dt))
    if not MIN_PERIOD <= h <= MAX_PERIOD:
        raise LogError(
            f"{source}: the median sample period is {h:.3g} s ({1.0 / h:.3g} Hz); a joint log "
            f"is sampled every {MIN_PERIOD:g} to {MAX_PERIOD:g} s: is the time column t_s in "
            "seconds (not ms, us or ns)?",
            key="t",
            value=h,
        )
    k = int(np.argmax(dt))
    if dt[k] > max_gap * h:
        raise LogError(
            f"{source}: a gap of {dt[k] * 1e3:.4g} ms after t = {t[k]:.6g} s (sample {k}), "
            f"{dt[k] / h:.1f} sample periods (median {h * 1e3:.4g} ms); more than max_gap = "
            f"{max_gap:g}: split the log there",
            key="t",
            sample=k,
            time=float(t[k]),
        )
    if np.max(np.abs(dt - h)) <= 1e-6 * h:
        return t, theta, tau, theta_dot, []
    from scipy.interpolate import CubicSpline

    n = math.floor((t[-1] - t[0]) / h + 1e-9) + 1
    grid = t[0] + h * np.arange(n)
    theta_u = CubicSpline(t, theta, axis=0)(grid)
    tau_u = np.column_stack([np.interp(grid, t, tau[:, i]) for i in range(4)])
    td_u = None if theta_dot is None else CubicSpline(t, theta_dot, axis=0)(grid)
    jitter = float(np.std(dt) / h)
    note = (
        f"irregular stamps (period {h * 1e3:.4g} ms median, jitter {100 * jitter:.2g} %) "
        f"resampled onto a uniform grid: {t.size} -> {n} samples"
    )
    return grid, theta_u, tau_u, td_u, [note]


# ------------------------------------------------------------------------------------- CSV
def read_csv(path: str | os.PathLike[str], *, hold: bool = False, max_gap: float = 10.0) -> Log:
    """Read a CSV log (columns in the module docs; ``LogError`` names a missing column, a
    bad cell with its line, NaN with its sample and time, non-increasing time). ``hold``:
    the torques are commands held over each period (see :class:`Log`)."""
    hold = _checks.boolean("hold", hold)
    max_gap = _gap(max_gap)
    path = Path(path)
    if not path.is_file():
        raise LogError(f"no such log file: {path}", key="log")
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise LogError(f"cannot read log {path}: {e.strerror}", key="log") from None
    lines = decode_text(raw, path, "CSV log", LogError).splitlines()
    rows = [(n + 1, s) for n, s in enumerate(lines) if s.strip() and not s.lstrip().startswith("#")]
    if not rows:
        raise LogError(f"{path}: empty (no header row)", key="log")
    head_line, head = rows[0]
    cols = [c.strip() for c in head.split(",")]
    index = {c: j for j, c in enumerate(cols)}
    missing = []
    theta_cols, deg = [], False
    for i in range(1, 5):
        if f"theta_{i}_rad" in index:
            theta_cols.append(index[f"theta_{i}_rad"])
        elif f"theta_{i}_deg" in index:
            theta_cols.append(index[f"theta_{i}_deg"])
            deg = True
        else:
            missing.append(f"theta_{i}_rad")
    if "t_s" not in index:
        missing.insert(0, "t_s")
    missing += [f"tau_{i}_Nm" for i in range(1, 5) if f"tau_{i}_Nm" not in index]
    if missing:
        shown = ", ".join(cols[:12]) + (", ..." if len(cols) > 12 else "")
        raise LogError(
            f"{path}: missing column(s) {', '.join(missing)} (line {head_line} has: {shown}); "
            "a log needs t_s, theta_1..4_rad (or _deg) and tau_1..4_Nm",
            key=missing[0],
        )
    try:
        # Fast path: numpy parses the whole body at once.
        data = np.loadtxt(
            io.StringIO("\n".join(r[1] for r in rows[1:])), delimiter=",", ndmin=2
        ).reshape(len(rows) - 1, -1)
        if data.shape[1] != len(cols):
            raise ValueError("column count")
    except ValueError:
        data = _parse_rows(path, rows[1:], cols)
    t = data[:, index["t_s"]]
    theta = data[:, theta_cols]
    if deg:
        theta = np.radians(theta)
    tau = data[:, [index[f"tau_{i}_Nm"] for i in range(1, 5)]]
    td = None
    if all(f"theta_dot_{i}_rad_s" in index for i in range(1, 5)):
        td = data[:, [index[f"theta_dot_{i}_rad_s"] for i in range(1, 5)]]
    t, theta, tau, td, notes = _uniform(str(path), t, theta, tau, td, max_gap)
    if deg:
        notes.append("angles converted from degrees")
    return Log(t, theta, tau, td, hold=bool(hold), source=str(path), notes=tuple(notes))


def _gap(max_gap: Any) -> float:
    """``max_gap`` [sample periods]: a number >= 1 (inf: no limit)."""
    g = _checks.real("max_gap", max_gap, allow_inf=True, unit="sample periods")
    if not g >= 1.0:
        raise ParameterError(
            f"max_gap = {g:g} sample periods must be >= 1 (a gap is longer than one period)",
            key="max_gap",
            value=g,
        )
    return g


def _parse_rows(path: Path, rows: list[tuple[int, str]], cols: list[str]) -> FloatArray:
    """Row by row, to name the first bad line and column."""
    data = np.empty((len(rows), len(cols)))
    for r, (line_no, s) in enumerate(rows):
        cells = s.split(",")
        if len(cells) != len(cols):
            raise LogError(
                f"{path}, line {line_no}: {len(cells)} values, the header has {len(cols)}",
                key="log",
                sample=r,
            )
        try:
            data[r] = [float(c) for c in cells]
        except ValueError:
            bad = next(j for j, c in enumerate(cells) if not _is_float(c))
            raise LogError(
                f"{path}, line {line_no}, column {cols[bad]}: {cells[bad].strip()!r} is not a "
                "number",
                key=cols[bad],
                sample=r,
            ) from None
    return data


def _is_float(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


# ------------------------------------------------------------------------------------ MCAP
def _mcap() -> tuple[Any, Any]:
    try:
        from mcap.reader import make_reader
        from mcap_ros2.decoder import DecoderFactory
    except ImportError as exc:
        raise MissingDependencyError(
            "MCAP logs need the 'identify' extra: pip install 'schoenflies[identify]' "
            "(mcap, mcap-ros2-support)"
        ) from exc
    return make_reader, DecoderFactory


def read_mcap(
    path: str | os.PathLike[str],
    *,
    topic: str | None = None,
    joint_names: tuple[str, ...] = JOINT_NAMES,
    hold: bool | None = None,
    max_gap: float = 10.0,
) -> Log:
    """Read ``sensor_msgs/msg/JointState`` messages of ``topic`` (default ``/joint_states``,
    else the file's only JointState topic) from an MCAP file. ``LogError`` if the topic is
    absent (listing the topics there), not a JointState, a joint name is missing, or a
    message lacks positions or efforts (naming the message and its time). ``hold``: the
    torques are held commands (default: what the file's ``schoenflies`` metadata says, as
    :func:`write_mcap` records it; else measured torques)."""
    make_reader, decoder_factory = _mcap()
    if hold is not None:
        hold = _checks.boolean("hold", hold)
    max_gap = _gap(max_gap)
    joint_names = _joint_names(joint_names)
    if topic is not None and not isinstance(topic, str):
        raise ParameterError(f"topic = {_checks.show(topic)} must be a string", key="topic")
    path = Path(path)
    if not path.is_file():
        raise LogError(f"no such log file: {path}", key="log")
    if path.stat().st_size == 0:
        raise LogError(f"{path}: the file is empty (0 bytes), not an MCAP log", key="log")
    with path.open("rb") as f:
        if f.read(8) != b"\x89MCAP0\r\n":
            raise LogError(
                f"{path}: not an MCAP file (it does not start with the MCAP magic bytes; a CSV "
                "log must be named .csv)",
                key="log",
            )
        f.seek(0)
        try:
            reader = make_reader(f, decoder_factories=[decoder_factory()])
            summary = reader.get_summary()
        except Exception as exc:  # mcap raises its own error types for damaged files
            raise LogError(f"{path}: not a readable MCAP file ({_why(exc)})", key="log") from exc
        every: list[Any] | None = None
        if summary is None:
            # No summary section (a recorder that stopped, or one that writes none): the
            # channels are those of the messages, read once from the start.
            every = _records(path, reader, None)
            topics = {ch.topic: sc.name if sc is not None else "?" for sc, ch, _ in every}
        else:
            topics = {
                ch.topic: summary.schemas[ch.schema_id].name
                if ch.schema_id in summary.schemas
                else "?"
                for ch in summary.channels.values()
            }
        if hold is None:
            try:
                hold = any(
                    m.name == "schoenflies" and m.metadata.get("torque_hold") == "true"
                    for m in reader.iter_metadata()
                )
            except Exception as exc:
                raise LogError(
                    f"{path}: damaged MCAP file: its metadata cannot be read ({_why(exc)})",
                    key="log",
                ) from exc
        listing = ", ".join(f"{k} ({v})" for k, v in sorted(topics.items())) or "none"
        states = [k for k, v in topics.items() if v == "sensor_msgs/msg/JointState"]
        if topic is None:
            if "/joint_states" in states:
                topic = "/joint_states"
            elif len(states) == 1:
                topic = states[0]
            else:
                what = "no" if not states else "several"
                raise LogError(
                    f"{path}: {what} sensor_msgs/msg/JointState topic(s) and no /joint_states; "
                    f"topics: {listing}; pass topic=",
                    key="topic",
                )
        elif topic not in topics:
            raise LogError(
                f"{path}: unknown topic {topic!r}; the file has: {listing}",
                key="topic",
                value=topic,
            )
        elif topics[topic] != "sensor_msgs/msg/JointState":
            raise LogError(
                f"{path}: topic {topic!r} carries {topics[topic]}, not sensor_msgs/msg/JointState",
                key="topic",
                value=topic,
            )
        t, pos, eff, vel = [], [], [], []
        names: list[str] | None = None
        cols: list[int] = []
        has_vel = True
        records = (
            _records(path, reader, [topic])
            if every is None
            else [r for r in every if r[1].topic == topic]
        )
        for k, msg in enumerate(_joint_states(path, records)):
            sec, nanosec, msg_names, position, velocity, effort = msg
            stamp = sec + 1e-9 * nanosec
            if msg_names != names:
                names = msg_names
                absent = [n for n in joint_names if n not in names]
                if absent:
                    raise LogError(
                        f"{path}: message {k} of {topic!r} has joints {names}, not "
                        f"{', '.join(absent)}; pass joint_names= (joint 1 first)",
                        key="joint_names",
                        sample=k,
                    )
                cols = [names.index(n) for n in joint_names]
            n = max(cols) + 1
            for field_name, values in (("position", position), ("effort", effort)):
                if len(values) < n:
                    raise LogError(
                        f"{path}: message {k} of {topic!r} (t = {stamp:.6f} s) has "
                        f"{len(values)} {field_name} values, expected {len(names)}",
                        key=field_name,
                        sample=k,
                        time=stamp,
                    )
            t.append(stamp)
            pos.append(position[cols])
            eff.append(effort[cols])
            if has_vel and len(velocity) >= n:
                vel.append(velocity[cols])
            else:
                has_vel = False
    ta = np.asarray(t)
    if ta.size < MIN_SAMPLES:
        raise LogError(
            f"{path}: {ta.size} messages on {topic!r}; identification needs at least {MIN_SAMPLES}",
            key="t",
            value=ta.size,
        )
    src = f"{path} [{topic}]"
    out = _uniform(
        src,
        ta,
        np.asarray(pos, dtype=float),
        np.asarray(eff, dtype=float),
        np.asarray(vel, dtype=float) if has_vel else None,
        max_gap,
    )
    notes = list(out[4]) + (["torques are commands held over each period"] if hold else [])
    return Log(out[0], out[1], out[2], out[3], hold=bool(hold), source=src, notes=tuple(notes))


def _cdr_joint_state(data: bytes) -> tuple[int, int, list[str], Any, Any, Any]:
    """Decode one little-endian CDR ``sensor_msgs/msg/JointState`` (the ROS 2 default
    encoding) with numpy: about 30 times faster than the generic decoder of
    ``mcap-ros2-support``. ``ValueError`` for anything else (the caller falls back)."""
    if len(data) < 12 or data[0] != 0 or data[1] != 1:
        raise ValueError("not little-endian CDR")
    buf = memoryview(data)[4:]
    u32 = struct.Struct("<I").unpack_from
    sec, nanosec, flen = struct.unpack_from("<iII", buf, 0)
    o = 12 + flen  # frame_id: length (with its NUL), bytes
    o = (o + 3) & ~3
    (count,) = u32(buf, o)
    o += 4
    names = []
    for _ in range(count):
        o = (o + 3) & ~3
        (n,) = u32(buf, o)
        names.append(bytes(buf[o + 4 : o + 3 + n]).decode())
        o += 4 + n
    arrays = []
    for _ in range(3):
        o = (o + 3) & ~3
        (count,) = u32(buf, o)
        o += 4
        if count:
            o = (o + 7) & ~7
            arrays.append(np.frombuffer(buf, "<f8", count, o))
            o += 8 * count
        else:
            arrays.append(np.zeros(0))
    if o > len(buf):
        raise ValueError("truncated JointState")
    return sec, nanosec, names, arrays[0], arrays[1], arrays[2]


def _why(exc: BaseException) -> str:
    """An exception of the mcap package in words (some have no message)."""
    text = str(exc)
    name = type(exc).__name__
    if name == "EndOfFile":
        return "it ends in the middle of a record: truncated"
    return f"{name}: {text}" if text else name


def _joint_names(names: Any) -> tuple[str, ...]:
    """Four distinct joint names (joint 1 first)."""
    if (
        isinstance(names, str)
        or not isinstance(names, tuple | list)
        or len(names) != 4
        or not all(isinstance(n, str) and n for n in names)
        or len(set(names)) != 4
    ):
        raise ParameterError(
            f"joint_names = {_checks.show(names)} must be four distinct names, joint 1 first "
            f"(default {JOINT_NAMES})",
            key="joint_names",
            value=names,
        )
    return tuple(names)


def _records(path: Path, reader: Any, topics: list[str] | None) -> list[Any]:
    """The ``(schema, channel, message)`` records of ``topics`` (None: all) in file order
    (the log-time merge of mcap's reader costs more than the decoding), then sorted by the
    recorder's log time; a damaged file (bad chunk, truncated) is a :class:`LogError`."""
    try:
        records = list(reader.iter_messages(topics=topics, log_time_order=False))
    except Exception as exc:  # zstd/lz4 errors, bad records, a truncated file
        raise LogError(
            f"{path}: damaged MCAP file: its messages cannot be read ({_why(exc)})", key="log"
        ) from exc
    records.sort(key=lambda r: r[2].log_time)
    return records


def _joint_states(path: Path, records: list[Any]) -> Any:
    """The JointState messages of ``records`` as (sec, nanosec, names, position, velocity,
    effort): decoded by :func:`_cdr_joint_state`, or by mcap-ros2-support's decoder if a
    message is not plain little-endian CDR."""
    slow = None
    for k, (schema, _, message) in enumerate(records):
        try:
            yield _cdr_joint_state(message.data)
        except (ValueError, IndexError):
            try:
                if slow is None:
                    from mcap_ros2.decoder import DecoderFactory

                    slow = DecoderFactory().decoder_for("cdr", schema)
                m = slow(message.data)
            except Exception as exc:
                raise LogError(
                    f"{path}: message {k} is not a decodable sensor_msgs/msg/JointState "
                    f"({_why(exc)})",
                    key="log",
                    sample=k,
                ) from exc
            yield (
                m.header.stamp.sec,
                m.header.stamp.nanosec,
                list(m.name),
                np.asarray(m.position, dtype=float),
                np.asarray(m.velocity, dtype=float),
                np.asarray(m.effort, dtype=float),
            )


def write_mcap(result: Any, path: str | os.PathLike[str], *, start_ns: int = 0) -> None:
    """Write a :class:`SimulationResult` as MCAP (ROS 2 profile, CDR): ``/joint_states``
    (plant angles, rates, torques), ``/joint_reference`` (reference angles and rates; no
    effort) and ``/platform_pose`` (``geometry_msgs/PoseStamped``, frame ``base``; the
    orientation is the rotation ``phi`` about z). Stamps are ``start_ns`` + the simulation time.
    """
    _mcap()
    from mcap_ros2.writer import Writer

    from .._files import check_target, write_file

    check_target(path)

    t = np.asarray(result.t, dtype=float)
    stamps = start_ns + np.round(t * 1e9).astype(np.int64)
    names = list(JOINT_NAMES)

    def write(f: Any) -> None:
        w = Writer(f)
        opts = getattr(result, "options", {}) or {}
        rate = opts.get("control_rate")
        w.add_metadata(
            "schoenflies",
            {
                # A sampled-data controller's torque is held over the period (Log.hold).
                "torque_hold": "true" if rate is not None else "false",
                "control_rate_hz": "" if rate is None else f"{float(rate):.17g}",
                "plant": str(opts.get("plant", "")),
            },
        )
        js = w.register_msgdef("sensor_msgs/msg/JointState", _JOINT_STATE)
        ps = w.register_msgdef("geometry_msgs/msg/PoseStamped", _POSE_STAMPED)
        for k, ns in enumerate(stamps.tolist()):
            header = {"stamp": {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}}
            w.write_message(
                "/joint_states",
                js,
                {
                    "header": {**header, "frame_id": ""},
                    "name": names,
                    "position": result.theta[k].tolist(),
                    "velocity": result.theta_dot[k].tolist(),
                    "effort": result.tau[k].tolist(),
                },
                log_time=ns,
                sequence=k,
            )
            w.write_message(
                "/joint_reference",
                js,
                {
                    "header": {**header, "frame_id": ""},
                    "name": names,
                    "position": result.theta_d[k].tolist(),
                    "velocity": result.theta_dot_d[k].tolist(),
                    "effort": [],
                },
                log_time=ns,
                sequence=k,
            )
            x, y, z, phi = (float(v) for v in result.pose[k])
            w.write_message(
                "/platform_pose",
                ps,
                {
                    "header": {**header, "frame_id": "base"},
                    "pose": {
                        "position": {"x": x, "y": y, "z": z},
                        "orientation": {
                            "x": 0.0,
                            "y": 0.0,
                            "z": math.sin(phi / 2.0),
                            "w": math.cos(phi / 2.0),
                        },
                    },
                },
                log_time=ns,
                sequence=k,
            )
        w.finish()

    write_file(path, write)  # never through a link (see _files)


# ------------------------------------------------------------------------------------ any
def load_log(source: Any, **kw: Any) -> Log:
    """A :class:`Log` from a path (``.csv`` or ``.mcap``), a :class:`SimulationResult`, or a
    :class:`Log` (returned as is). ``kw`` go to the reader."""
    if isinstance(source, Log):
        return source
    if isinstance(source, str | os.PathLike):
        suffix = Path(source).suffix.lower()
        if suffix == ".csv":
            return read_csv(source, **kw)
        if suffix == ".mcap":
            return read_mcap(source, **kw)
        raise LogError(
            f"{source}: unknown log format {suffix!r}; expected .csv or .mcap", key="log"
        )
    if all(hasattr(source, a) for a in ("t", "theta", "tau", "theta_dot", "options")):
        opts = getattr(source, "options", {}) or {}
        return Log(
            np.asarray(source.t),
            np.asarray(source.theta),
            np.asarray(source.tau),
            np.asarray(source.theta_dot),
            hold=opts.get("control_rate") is not None,
            source="SimulationResult",
        )
    raise LogError(
        f"log = {type(source).__name__}: expected a .csv or .mcap path, a SimulationResult "
        "or a Log",
        key="log",
    )
