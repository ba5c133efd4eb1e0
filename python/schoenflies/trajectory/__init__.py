"""Cartesian pick-and-place trajectories, one module per concept.

Everything here is SI (m, rad, s) and follows ``docs/trajectories.md``. A pose is
``(x, y, z, phi)``; a batch is ``(N, 4)``.

The test cycle of the paper (section "Simulation and Experimental Tests", after Adept's
25 x 305 x 25 mm cycle) is built from *overlapped rest-to-rest moves*: the vertical and the
horizontal motion are each a rest-to-rest motion law (cycloidal by default), and the horizontal
move starts before the lift ends (and ends after the descent starts), which rounds the corners.
Every move starts and ends with zero velocity and zero acceleration, so position, velocity and
acceleration are continuous everywhere, the corners and the wrap from one cycle to the next
included, and every derivative is analytic.

Modules:

- :mod:`.laws`: motion laws (cycloidal, 5th- and 7th-order polynomials) and exact evaluators;
- :mod:`.container`: :class:`CartesianTrajectory`, the sampled trajectory with its exact
  evaluator, joint reference, summaries, CSV output and plots;
- :mod:`.cycle`: :func:`pick_and_place_cycle`, the test cycle;
- :mod:`.paths`: :func:`from_waypoints`;
- :mod:`.io`: :func:`from_csv`;
- :mod:`.check`: :func:`check` and :class:`CheckReport` (with the core's usability verdict);
- :mod:`.plot`: helpers of the figures.

Every public name is importable from here (and the main ones from ``schoenflies``).
Poses are ``(x, y, z, phi)`` [m, m, m, rad]; times in s.
"""

from __future__ import annotations

from ._common import DEFAULT_CENTRE
from .check import DEFAULT_MAX_JUMP, CheckReport, check
from .container import CartesianTrajectory
from .cycle import pick_and_place_cycle
from .io import from_csv
from .laws import MOTION_LAWS, MotionLaw
from .paths import from_waypoints

__all__ = [
    "DEFAULT_CENTRE",
    "DEFAULT_MAX_JUMP",
    "MOTION_LAWS",
    "CartesianTrajectory",
    "CheckReport",
    "MotionLaw",
    "check",
    "from_csv",
    "from_waypoints",
    "pick_and_place_cycle",
]
