"""A tour of the kinematics of the prototype robot.

Inverse geometry in the default working mode and in another one, the forward-geometry round
trip, the Jacobians at a pose, where the elbows lie (``describe_mode``) and the usable
workspace area at the home height. SI units inside (m, rad); printed in mm and degrees.

    python examples/kinematics_tour.py [--out DIR]

Writes ``workspace.png`` (the workspace map) to DIR (default: a new temporary directory).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import matplotlib
import numpy as np

import schoenflies as sf


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="directory for the figure")
    args = parser.parse_args()
    matplotlib.use("Agg")  # write files, no window
    out = args.out or Path(tempfile.mkdtemp(prefix="schoenflies-kinematics-"))
    out.mkdir(parents=True, exist_ok=True)

    robot = sf.Robot.prototype()
    print(robot)
    print(f"home pose: z = {robot.home[2] * 1e3:.1f} mm, working mode {robot.working_mode}")

    # A pose: 50 mm along x, 20 mm up from home, end effector turned by 30 deg.
    pose = robot.home + [0.05, 0.0, 0.02, np.radians(30.0)]  # x, y, z [m], phi [rad]

    # Inverse geometry (closed form) in the robot's working mode and in "+-+-" (all inboard).
    theta = robot.inverse_kinematics(pose)
    print("IK, mode", robot.working_mode, "theta [deg]:", np.round(np.degrees(theta), 3))
    theta_in = robot.inverse_kinematics(pose, mode="+-+-")
    print("IK, mode +-+- theta [deg]:", np.round(np.degrees(theta_in), 3))

    # Forward geometry (Newton on the loop constraints) gives the pose back.
    back = robot.forward_kinematics(theta)
    err = np.abs(back - pose)
    print(f"FK round trip: position error {err[:3].max() * 1e3:.2e} mm, phi {err[3]:.2e} rad")

    # Jacobians: pose_dot = J theta_dot, J = J_x^-1 J_theta (Eq. 8).
    jac = robot.jacobians(pose)
    print("J_theta (diagonal) [m^2]:", np.round(jac.jtheta, 5))
    theta_dot = np.array([1.0, 0.0, 0.0, 0.0])  # joint 1 at 1 rad/s
    pose_dot = jac.j @ theta_dot
    print(
        f"joint 1 at 1 rad/s moves the platform at "
        f"({pose_dot[0]:.3f}, {pose_dot[1]:.3f}, {pose_dot[2]:.3f}) m/s, "
        f"phi at {np.degrees(pose_dot[3]):.1f} deg/s"
    )
    m = robot.singularity_measures(pose)
    print(
        f"normalised det J_x = {m['det_jx_normalized']:.3f}, "
        f"cond(diag(1,1,1,L) J) = {m['j_condition']:.1f}"
    )

    # Where each elbow lies, and whether any two arms cross, in both modes.
    print(robot.describe_mode(pose))
    other = robot.describe_mode(pose, mode="+-+-")
    print(f"mode +-+-: arms cross = {other.crossing}")

    # Usable workspace (reachable, away from singularities, joint limits, arm clearance) at
    # the home height, on a 20 mm grid to keep this quick.
    ws = robot.workspace(z=[float(robot.home[2])], resolution=0.02)
    print(f"usable workspace at z = {ws.z[0] * 1e3:.0f} mm: {ws.area()[0]:.3f} m^2")
    fig = ws.plot()
    fig.savefig(out / "workspace.png", dpi=100)
    print(f"wrote {out / 'workspace.png'}")


if __name__ == "__main__":
    main()
