"""``swaylab pose``: statics of one pose of the default robot, printed as a table or JSON.

In: command-line options (payload, springs model, lifted feet, body offset).
Out: on stdout the joint angles, foot forces, sag, torque ratios and the critical joint of
the standard driving pose (or of a body offset from it); exit code 0. Every option is checked
(finite, in range) before the robot model is loaded.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from pipeline.cli.options import add_robot_argument, robot_from_args
from pipeline.errors import UsageError

EXAMPLES = """examples:
  swaylab pose                         the standard driving pose, 4 kgf/mm tires
  swaylab pose --lift 6:0.10           foot 6 lifted 10 cm (spring-mass transition)
  swaylab pose --payload 300 --tweel   300 kg payload on two-stage Tweels
  swaylab pose --offset 0.1 0 0 --json body moved 10 cm towards face 1, as JSON
  swaylab pose --robot quadruped.toml --lift 4:0.01   another robot's standard pose
"""


MAX_LIFT_M = 1.0
"""A planted foot's lift at most (ATHLETE's legs lift a wheel well under a metre); 'inf' = in
the air."""
MAX_PAYLOAD_KG = 1000.0
MAX_OFFSET_M = 1.0
MAX_K_KGF_PER_MM = 1000.0


def register(subparsers: Any) -> None:
    """Add the ``pose`` subcommand."""
    p = subparsers.add_parser(
        "pose", help="statics of the standard driving pose (forces, sag, torque ratios)",
        description="Solve the spring-mass statics (thesis ch. 2) of ATHLETE's standard "
        "driving pose, optionally with a body offset, lifted feet and a payload.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--payload", type=float, default=0.0, metavar="KG",
                   help="mass added at the chassis, kg (default 0)")
    p.add_argument("--k", type=float, default=None, metavar="KGF_PER_MM",
                   help="tire stiffness of every foot, kgf/mm (default: the robot file's "
                        "[defaults] k_zz; ATHLETE's 4)")
    p.add_argument("--tweel", action="store_true", help="two-stage Michelin Tweel springs")
    p.add_argument("--lift", action="append", default=[], metavar="LEG:METRES",
                   help="lift foot LEG by METRES (repeatable); 'inf' for in the air")
    p.add_argument("--offset", type=float, nargs=3, default=(0.0, 0.0, 0.0),
                   metavar=("DX", "DY", "DYAW_DEG"), help="body offset from the pose, m m deg")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_robot_argument(p)
    p.set_defaults(func=run)


def parse_lifts(items: list[str], n_legs: int) -> list[float]:
    """``--lift LEG:METRES`` items -> lift per leg, m (0 = planted, inf = in the air)."""
    lift = [0.0] * n_legs
    for item in items:
        leg_s, _, h_s = item.partition(":")
        try:
            leg, h = int(leg_s), float(h_s)
        except ValueError as err:
            raise UsageError(f"--lift {item!r}: expected LEG:METRES, e.g. 6:0.1") from err
        if not 1 <= leg <= n_legs:
            raise UsageError(f"--lift {item!r}: LEG must be 1..{n_legs}")
        if not (0.0 <= h <= MAX_LIFT_M or h == math.inf):
            raise UsageError(f"--lift {item!r}: METRES must lie in 0..{MAX_LIFT_M:g} m, or be "
                             "'inf' for a foot in the air")
        lift[leg - 1] = h
    return lift


def check_options(args: argparse.Namespace) -> None:
    """Every numeric option finite and in range (a usage error otherwise)."""
    if not 0.0 <= args.payload <= MAX_PAYLOAD_KG:
        raise UsageError(f"--payload {args.payload:g}: give the payload in kg, "
                         f"0..{MAX_PAYLOAD_KG:g}")
    if args.k is not None and not 0.0 < args.k <= MAX_K_KGF_PER_MM:
        raise UsageError(f"--k {args.k:g}: give the tire stiffness in kgf/mm, > 0 and at "
                         f"most {MAX_K_KGF_PER_MM:g} (ATHLETE's tires: 3-5)")
    dx, dy, dyaw = args.offset
    if not (abs(dx) <= MAX_OFFSET_M and abs(dy) <= MAX_OFFSET_M and abs(dyaw) <= 180.0):
        raise UsageError(f"--offset {dx:g} {dy:g} {dyaw:g}: DX and DY in m within "
                         f"+-{MAX_OFFSET_M:g}, DYAW_DEG in degrees within +-180")


def run(args: argparse.Namespace) -> int:
    """Solve and print."""
    check_options(args)

    import numpy as np

    from pipeline.robot.ik import solve_ik
    from pipeline.robot.kinematics import leg_kinematics
    from pipeline.robot.poses import driving_pose
    from pipeline.robot.rotations import pose_from_rpy
    from pipeline.statics.pose import pose_statics
    from pipeline.statics.springs import Springs, default_k_n_per_m

    robot = robot_from_args(args, payload_kg=args.payload)
    lift = np.array(parse_lifts(args.lift, robot.n_legs))
    base, q0 = driving_pose(robot)  # another robot: its [stand], lowest foot on the ground
    dx, dy, dyaw = args.offset
    pose = pose_from_rpy(base[None, :3] + np.array([[dx, dy, 0.0]]),
                         np.array([[0.0, 0.0, np.radians(dyaw)]]))
    feet = leg_kinematics(robot, base, q0, jacobians=False, gravity=False).contact_world_m
    feet = feet.copy()
    feet[0, :, 2] += np.where(np.isfinite(lift), lift, 0.15)
    q = solve_ik(robot, pose, feet, q0)
    springs = (Springs.tweel(robot.n_legs) if args.tweel
               else Springs.uniform(robot.n_legs, default_k_n_per_m(robot.default_k_zz_n_m)
                                    if args.k is None else args.k * 9806.65))
    st = pose_statics(robot, pose, q, springs=springs, lift_m=lift[None])
    assert st.compliant is not None
    crit = int(st.critical_joint[0])
    out = {
        "robot": robot.name, "mass_kg": robot.total_mass_kg, "springs": springs.model,
        "base_pose": pose[0].tolist(),
        "joint_angles_deg": dict(zip(robot.joint_names, np.degrees(q[0]).round(3).tolist(),
                                     strict=True)),
        "forces_world_n": st.forces_world_n[0].round(3).tolist(),
        "in_contact": st.loaded[0].tolist(),
        "sag_m": st.compliant.sag_translation_m[0].tolist(),
        "sag_rotvec_rad": st.compliant.sag_rotvec_rad[0].tolist(),
        "tau_ratio": dict(zip(robot.joint_names, st.tau_ratio[0].round(4).tolist(), strict=True)),
        "max_tau_ratio": float(st.max_ratio[0]), "critical_joint": robot.joint_names[crit],
    }
    if args.json:
        json.dump(out, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    w = sys.stdout.write
    w(f"{robot.name}, {robot.total_mass_kg:.0f} kg, {springs.model} tires; body at "
      f"({pose[0, 0]:.3f}, {pose[0, 1]:.3f}, {pose[0, 2]:.3f}) m, yaw {dyaw:.1f} deg\n")
    kinds = ("HY", "HP", "KP", "KR", "AP", "AR") if robot.is_default else tuple(
        f"q{i + 1}" for i in range(robot.joints_per_leg))
    w("leg  " + " ".join(f"{k:>6}" for k in kinds) + " (deg) |  f_x     f_y     f_z (N) | "
      "max tau%\n")
    for leg in range(robot.n_legs):
        sl = robot.leg_slice(leg + 1)
        ang = " ".join(f"{a:6.1f}" for a in np.degrees(q[0, sl]))
        f = st.forces_world_n[0, leg]
        w(f" {leg + 1}  {ang}       | {f[0]:6.1f} {f[1]:7.1f} {f[2]:8.1f}  | "
          f"{100 * st.tau_ratio[0, sl].max():5.1f} %"
          + ("" if robot.is_default else f"  {robot.leg_names[leg]}") + "\n")
    sag = st.compliant.sag_translation_m[0]
    w(f"sag: {1000 * sag[0]:.2f} {1000 * sag[1]:.2f} {1000 * sag[2]:.2f} mm; "
      f"critical joint {robot.joint_names[crit]} at {100 * st.max_ratio[0]:.1f} % of tau_max\n")
    return 0

