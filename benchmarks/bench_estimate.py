"""Benchmark: Telemetry -> Estimate on a 1-hour, 100 Hz walking log (not a test).

In: nothing (a reference-gait walk long enough for ``--minutes`` at 100 Hz joint states and
IMU is simulated once with :mod:`pipeline.simulate`, written as MCAP and cached under
``swaylab-bench/`` in the temporary directory, with its truth sidecar). Out: a table on
stdout:

1. ``pipeline.estimate.estimate(telemetry, robot)`` on all samples (360,000 for an hour):
   seconds and samples/s (target <= 30 s on 2 cores);
2. the per-sample loop a user would write: Pinocchio forward kinematics of the feet, a
   ``numpy.linalg.lstsq`` support plane, the spring-mass balance by
   ``scipy.optimize.least_squares`` (Levenberg-Marquardt, the thesis' method) and
   tau = g(q) - J^T F from Pinocchio's generalized gravity and frame Jacobians, on a subset
   of samples, scaled to all of them; its agreement with (1) on that subset;
3. ``swaylab estimate LOG -o DIR`` in its own process: seconds and peak RSS (target 1 GB).

Run: ``python benchmarks/bench_estimate.py [--minutes 60] [--subset 300] [--quick] [--tiled]``
(``--quick``: a 5-minute log and a 60-sample subset; ``--tiled``: the hour built from
alternately forward and time-reversed copies of the 5-minute walk, continuous at the seams,
when simulating the whole hour is too slow; wall and CPU seconds are both printed, as the
wall time depends on the machine's load).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

CACHE = Path(tempfile.gettempdir()) / "swaylab-bench"
STEP_S = 7.2
"""Duration of one reference step with the default move timing (lift, swing, plant, shift,
four holds), s."""


def make_walk_log(minutes: float) -> Path:
    """The cached walking log of about ``minutes`` at 100 Hz (MCAP + truth sidecar)."""
    from pipeline.gait import plan_reference_gait
    from pipeline.robot.model import default_robot
    from pipeline.simulate import SimulationConfig, first_steps, true_springs, write_simulation
    from pipeline.simulate import simulate as run_simulation

    CACHE.mkdir(exist_ok=True)
    path = CACHE / f"walk_{minutes:g}min_100hz.mcap"
    if path.exists():
        return path
    t0 = time.perf_counter()
    robot = default_robot()
    steps = max(1, round(minutes * 60.0 / STEP_S))
    plan = plan_reference_gait(robot, distance_m=max(1.0, 0.159 * steps * 1.05))
    plan = first_steps(plan, min(steps, max(m.step for m in plan.moves)))
    springs = true_springs(robot.n_legs, np.random.default_rng(1))
    cfg = SimulationConfig(seed=1, joint_rate_hz=100.0, imu_rate_hz=100.0)
    sim = run_simulation(robot, plan, springs, cfg)
    write_simulation(sim, path, "mcap")
    print(f"simulated and wrote {path} ({len(sim.truth.t)} samples, "
          f"{path.stat().st_size / 1e6:.1f} MB) in {time.perf_counter() - t0:.1f} s",
          file=sys.stderr)
    return path


def _mirror_tiles(stamps: np.ndarray, n_tiles: int) -> tuple[np.ndarray, np.ndarray]:
    """Row order and new stamps (ns) of ``n_tiles`` alternately forward and time-reversed
    copies of a stream: positions stay continuous at every seam (the walk is replayed
    backwards, itself a quasi-static walk)."""
    rel = stamps - stamps[0]
    span = int(rel[-1]) + int(np.median(np.diff(rel)))
    order, out = [], []
    for k in range(n_tiles):
        idx = np.arange(len(rel)) if k % 2 == 0 else np.arange(len(rel))[::-1]
        off = rel[idx] if k % 2 == 0 else rel[-1] - rel[idx]
        order.append(idx)
        out.append(stamps[0] + k * span + off)
    return np.concatenate(order), np.concatenate(out)


def make_tiled_log(minutes: float, tile_minutes: float = 5.0) -> Path:
    """A ``minutes`` log from mirror-tiled copies of the cached ``tile_minutes`` simulated
    walk (quicker than simulating the whole hour on a loaded machine; no truth sidecar)."""
    from dataclasses import replace as dc_replace

    from pipeline.logio import write_log
    from pipeline.logio.streams import ImuStream, JointStateStream

    path = CACHE / f"walk_{minutes:g}min_100hz_tiled.mcap"
    if path.exists():
        return path
    tile = make_walk_log(tile_minutes)
    t0 = time.perf_counter()
    streams = _streams_of(tile)
    n = int(np.ceil(minutes / tile_minutes))
    js = streams.joint_states
    idx, stamps = _mirror_tiles(js.header_stamp_ns, n)
    sign = np.concatenate([np.full(len(js.header_stamp_ns), 1.0 if k % 2 == 0 else -1.0)
                           for k in range(n)])[:, None]
    lag = js.log_time_ns - js.header_stamp_ns
    joints = JointStateStream(stamps, stamps + np.resize(lag, len(stamps)), js.names,
                              js.position[idx], js.velocity[idx] * sign, js.effort[idx])
    imu = streams.imu
    assert imu is not None
    iidx, istamps = _mirror_tiles(imu.header_stamp_ns, n)
    isign = np.concatenate([np.full(len(imu.header_stamp_ns), 1.0 if k % 2 == 0 else -1.0)
                            for k in range(n)])[:, None]
    ilag = imu.log_time_ns - imu.header_stamp_ns
    imu_t = ImuStream(istamps, istamps + np.resize(ilag, len(istamps)),
                      imu.orientation_xyzw[iidx], imu.angular_velocity[iidx] * isign,
                      imu.linear_acceleration[iidx])
    write_log(dc_replace(streams, joint_states=joints, imu=imu_t, ranges=()), path, "mcap")
    print(f"wrote {path} ({len(stamps)} samples, {path.stat().st_size / 1e6:.1f} MB) in "
          f"{time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return path


def _streams_of(log: Path) -> Any:
    """The sensor streams of a cached simulated tile (re-simulated: same seed, same plan)."""
    from pipeline.gait import plan_reference_gait
    from pipeline.robot.model import default_robot
    from pipeline.simulate import SimulationConfig, first_steps, read_truth, true_springs
    from pipeline.simulate import simulate as run_simulation

    _, meta = read_truth(log)
    robot = default_robot()
    steps = max(m["step"] for m in meta["moves"])
    plan = first_steps(plan_reference_gait(robot, distance_m=max(1.0, 0.159 * steps * 1.05)),
                       steps)
    springs = true_springs(robot.n_legs, np.random.default_rng(1))
    return run_simulation(robot, plan, springs,
                          SimulationConfig(seed=1, joint_rate_hz=100.0, imu_rate_hz=100.0)).streams


def per_sample_loop(robot: Any, tel: Any, springs: Any, rows: np.ndarray
                    ) -> tuple[np.ndarray, float]:
    """The straightforward per-sample estimate (module docstring, 2.); (tau (k, J), s)."""
    import pinocchio as pin
    from scipy.optimize import least_squares
    from scipy.spatial.transform import Rotation

    from pipeline.statics.compliant import foot_forces
    from pipeline.statics.compliant_lm import spring_residual

    model = robot.model
    data = model.createData()
    fids = [model.getFrameId(f) for f in robot.foot_frames]
    jid = [model.getJointId(n) for n in robot.joint_names]
    iq = np.array([model.idx_qs[j] for j in jid])
    iv = np.array([model.idx_vs[j] for j in jid])
    r = robot.wheel_radius_m
    out = np.zeros((len(rows), robot.n_joints))
    start = time.perf_counter()
    for k, i in enumerate(rows):
        qq = pin.neutral(model)
        qq[iq] = tel.q[i]
        pin.framesForwardKinematics(model, data, qq)
        centres = np.array([data.oMf[f].translation for f in fids])
        a = np.c_[centres[:, :2], np.ones(len(centres))]
        coef = np.linalg.lstsq(a, centres[:, 2], rcond=None)[0]  # all feet (a user's guess)
        n = np.array([-coef[0], -coef[1], 1.0]) / np.hypot(1.0, np.hypot(coef[0], coef[1]))
        tilt = Rotation.align_vectors([[0.0, 0.0, 1.0]], [n])[0]
        height = -coef[2] / np.hypot(1.0, np.hypot(coef[0], coef[1])) + r
        qq[:3] = [0.0, 0.0, height]
        qq[3:7] = tilt.as_quat()
        pin.framesForwardKinematics(model, data, qq)
        contacts = np.array([data.oMf[f].translation for f in fids]) - [0.0, 0.0, r]
        com = pin.centerOfMass(model, data, qq)
        rho0 = contacts - com
        u0 = np.array([0.0, 0.0, -robot.weight_n / springs.k_zz_n_per_m.sum(), 0, 0, 0])
        sol = least_squares(spring_residual, u0, method="lm",
                            args=(rho0, np.zeros(robot.n_legs), springs, robot.weight_n))
        rot = Rotation.from_rotvec(sol.x[3:])
        forces = foot_forces(sol.x[:3] + rot.apply(rho0) - rho0, np.zeros(robot.n_legs),
                             springs)[0]
        qq[:3] = com + sol.x[:3] + rot.apply(qq[:3] - com)
        qq[3:7] = (rot * tilt).as_quat()
        pin.computeJointJacobians(model, data, qq)
        pin.framesForwardKinematics(model, data, qq)
        tau = pin.computeGeneralizedGravity(model, data, qq).copy()
        for leg, f in enumerate(fids):
            jac = pin.getFrameJacobian(model, data, f, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            shift = np.array([0.0, 0.0, -r])
            jv = jac[:3] - np.cross(shift, jac[3:].T).T
            tau -= jv.T @ forces[leg]
        out[k] = tau[iv]
    return out, time.perf_counter() - start


MEASURE = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
           "subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL); "
           "print(time.perf_counter() - t, "
           "resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0)")
"""A fresh, small helper runs the command and reports its children's peak RSS: forking the
command straight from this (large) process would count this process's pages in the
child's peak before its exec."""


def run_cli(log: Path) -> tuple[float, float]:
    """``swaylab estimate`` in a child process: (seconds, peak RSS MB)."""
    out = Path(tempfile.mkdtemp(prefix="bench-est-")) / "est"
    done = subprocess.run([sys.executable, "-c", MEASURE, sys.executable, "-m",
                           "pipeline.cli.main", "estimate", str(log), "-o", str(out)],
                          check=True, capture_output=True, text=True)
    dt, rss = (float(x) for x in done.stdout.split())
    shutil.rmtree(out.parent, ignore_errors=True)
    return dt, rss


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--subset", type=int, default=300)
    ap.add_argument("--quick", action="store_true", help="5-minute log, 60-sample subset")
    ap.add_argument("--no-cli", action="store_true", help="skip the swaylab estimate run")
    ap.add_argument("--tiled", action="store_true",
                    help="build the log from mirror-tiled 5-minute simulated walks (no truth)")
    args = ap.parse_args()
    if args.quick:
        args.minutes, args.subset = 5.0, 60
    from pipeline.estimate import estimate
    from pipeline.fileio.springs_file import springs_from_json
    from pipeline.ingest import ingest
    from pipeline.robot.model import default_robot
    from pipeline.simulate import read_truth

    log = make_tiled_log(args.minutes) if args.tiled else make_walk_log(args.minutes)
    robot = default_robot()
    truth, meta = read_truth(make_walk_log(5.0) if args.tiled else log)
    springs = springs_from_json(meta["springs"], robot.n_legs)
    t0 = time.perf_counter()
    tel = ingest(log)
    t_ingest = time.perf_counter() - t0
    t0, c0 = time.perf_counter(), time.process_time()
    est = estimate(tel, robot, springs=springs)
    t_est, c_est = time.perf_counter() - t0, time.process_time() - c0
    n = len(est)
    rows = np.linspace(0, n - 1, min(args.subset, n)).astype(int)
    tau_loop, t_loop = per_sample_loop(robot, tel, springs, rows)
    t_loop_all = t_loop * n / len(rows)
    still = ~np.isnan(est.tau[rows]).any(axis=1)
    dis = np.abs(tau_loop[still] - est.tau[rows][still]) / robot.tau_max_nm
    err = (np.abs(est.tau_ratio - truth.tau_ratio).max() if len(truth.t) == n
           else float("nan"))
    print(f"log: {log.name}, {n} samples ({n / 100 / 60:.1f} min at 100 Hz); ingest "
          f"{t_ingest:.1f} s (not counted)")
    print(f"{'method':58s} {'seconds':>9s} {'samples/s':>11s} {'ratio':>8s}")
    print(f"{'pipeline.estimate.estimate (batched)':58s} {t_est:9.2f} {n / t_est:11.0f} "
          f"{1.0:8.1f}   (CPU {c_est:.1f} s)")
    print(f"{'per-sample Pinocchio + least_squares loop (scaled)':58s} {t_loop_all:9.1f} "
          f"{n / t_loop_all:11.0f} {t_loop_all / t_est:8.1f}")
    print(f"  loop on {len(rows)} samples: {t_loop:.2f} s; its torque ratios differ from "
          f"the estimate by up to {100 * np.percentile(dis, 50):.2f} pts (median), "
          f"{100 * dis.max():.2f} pts (max): it fits the plane through all feet and "
          "ignores the lifted foot's partial load")
    print(f"  estimate vs truth: torque ratio error max {100 * err:.3f} pts; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    if not args.no_cli:
        dt, rss = run_cli(log)
        print(f"{'swaylab estimate LOG -o DIR (own process, ingest included)':58s} {dt:9.1f}"
              f" {n / dt:11.0f}   peak RSS {rss:.0f} MB")
    print(json.dumps({"samples": n, "estimate_s": t_est, "estimate_cpu_s": c_est,
                      "loop_scaled_s": t_loop_all}))


if __name__ == "__main__":
    main()
