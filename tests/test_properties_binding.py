"""Property tests of what the bindings add to the core (the core's proptests cover the kernels:
crates/schoenflies/tests/kinematics.rs, dynamics.rs): the conversion of arguments. Over random
batch sizes and memory layouts (lists, tuples, Fortran order, strided views, float32, a single
sample as (4,)), every public kinematics and dynamics call gives, bit for bit, what the
canonical C-contiguous float64 batch gives, row for row; batches of different lengths are a
``ParameterError`` naming the argument."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import schoenflies as sf

ROBOT = sf.Robot.prototype()
LAYOUTS = ("c", "fortran", "strided", "list", "tuple", "float32")


def _poses(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    h = ROBOT.home
    box = np.array([0.15, 0.08, 0.04, 2.0])
    return h + rng.uniform(-1.0, 1.0, (n, 4)) * box


def _as(layout: str, a: np.ndarray):
    """``a`` in another memory layout or Python form (float32: rounded, see the caller)."""
    if layout == "c":
        return np.ascontiguousarray(a)
    if layout == "fortran":
        return np.asfortranarray(a)
    if layout == "strided":
        big = np.zeros((a.shape[0] * 2, 8))
        big[::2, 1:8:2] = a
        return big[::2, 1:8:2]
    if layout == "list":
        return a.tolist()
    if layout == "tuple":
        return tuple(tuple(r) for r in a)
    if layout == "float32":
        return a.astype(np.float32)
    raise AssertionError(layout)


def _canonical(layout: str, a: np.ndarray) -> np.ndarray:
    """The float64 C-contiguous array the layout stands for."""
    return a.astype(np.float32).astype(np.float64) if layout == "float32" else a


def _equal(got, want) -> None:
    assert isinstance(got, np.ndarray) and got.dtype == np.float64
    np.testing.assert_array_equal(got, want, strict=True)


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 40), seed=st.integers(0, 2**32 - 1), layout=st.sampled_from(LAYOUTS))
def test_kinematics_calls_are_independent_of_the_argument_layout(n, seed, layout):
    pose = _canonical(layout, _poses(n, seed))
    m = ROBOT.singularity_measures(pose)
    pose = np.ascontiguousarray(pose[m["reachable"] & (m["j_condition"] < 1e3)])
    assume(len(pose) > 0)
    theta = ROBOT.inverse_kinematics(pose)
    _equal(ROBOT.inverse_kinematics(_as(layout, pose)), theta)
    # A single sample as (4,) is the batch's row.
    _equal(ROBOT.inverse_kinematics(_as(layout, pose)[0]), theta[0])
    back = ROBOT.forward_kinematics(theta)
    _equal(ROBOT.forward_kinematics(_as("fortran", theta)), back)
    _equal(ROBOT.forward_kinematics(theta[-1]), back[-1])
    jac = ROBOT.jacobians(pose)
    other = ROBOT.jacobians(_as(layout, pose))
    for name in ("theta", "jx", "jtheta", "j"):
        _equal(getattr(other, name), getattr(jac, name))


@settings(max_examples=30, deadline=None)
@given(
    n=st.integers(1, 40),
    seed=st.integers(0, 2**32 - 1),
    layout=st.sampled_from(LAYOUTS),
    model=st.sampled_from(["rigid", "lumped"]),
)
def test_dynamics_calls_are_independent_of_the_argument_layout(n, seed, layout, model):
    rng = np.random.default_rng(seed)
    pose = _poses(n, seed)
    m = ROBOT.singularity_measures(pose)
    pose = np.ascontiguousarray(pose[m["reachable"] & (m["j_condition"] < 1e3)])
    assume(len(pose) > 0)
    theta = ROBOT.inverse_kinematics(pose)
    k = len(theta)
    w = _canonical(layout, rng.normal(size=(k, 4)))
    acc = _canonical(layout, rng.normal(scale=20.0, size=(k, 4)))
    terms = ROBOT.dynamics_terms(theta, w, model=model, pose=pose)
    got = ROBOT.dynamics_terms(_as("fortran", theta), _as(layout, w), model=model, pose=pose)
    for name in ("M", "c", "g"):
        _equal(getattr(got, name), getattr(terms, name))
    tau = ROBOT.inverse_dynamics(theta, w, acc, model=model, friction="plant", pose=pose)
    _equal(
        ROBOT.inverse_dynamics(
            theta, _as(layout, w), _as(layout, acc), model=model, friction="plant", pose=pose
        ),
        tau,
    )
    single = ROBOT.inverse_dynamics(
        theta[0], w[0], acc[0], model=model, friction="plant", pose=pose[0]
    )
    _equal(single, tau[0])
    qdd = ROBOT.forward_dynamics(theta, w, tau, model=model, friction="plant", pose=pose)
    _equal(
        ROBOT.forward_dynamics(
            theta, _as(layout, w), _as("strided", tau), model=model, friction="plant", pose=pose
        ),
        qdd,
    )


@pytest.mark.parametrize(
    ("call", "key"),
    [
        (lambda th, z: ROBOT.dynamics_terms(th, z[:-1]), "theta_dot"),
        (lambda th, z: ROBOT.inverse_dynamics(th, z, z[:1]), "theta_ddot"),
        (lambda th, z: ROBOT.forward_dynamics(th, z, z[:2]), "tau"),
        (lambda th, z: ROBOT.dynamics_terms(th, z, pose=ROBOT.home[None].repeat(2, 0)), "pose"),
    ],
)
def test_batches_of_different_lengths_name_the_argument(call, key):
    theta = ROBOT.inverse_kinematics(np.tile(ROBOT.home, (3, 1)))
    with pytest.raises(sf.ParameterError) as info:
        call(theta, np.zeros((3, 4)))
    assert info.value.key == key
    assert key in str(info.value)
