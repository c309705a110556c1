"""Benchmark and accuracy study of ``swaylab calibrate``.

Prints, side by side:
* speed: the fit with the implicit-function Jacobian (calibration.model) against the same
  least-squares fit with plain finite differences of the spring-mass solver
  (``least_squares(jac="2-point")``), on the shipped 98 s calibration log: wall time, model
  evaluations, the optima reached, and the ratio;
* the bootstrap's one-step replicates against full nonlinear refits of the same data;
* the whole command from the shell on the shipped log (process wall time; target <= 5 s);
* accuracy over many seeds (default 24): random true springs within 3-5 kgf/mm, every other
  seed on a run the calibration was not designed around (random standing height, footprint,
  hold length, laser rate, shared laser stamps, payload, IMU mounting); per-foot k_zz error
  in laser and IMU-only mode against the targets (1.5 %, 2 %) and the coverage of the
  reported sigma (|error| < 1 sigma should hold ~68 % of the time, < 2 sigma ~95 %);
* with ``pipeline.estimate`` available: a walk of the same robot estimated with the default
  springs and with the calibrated ones, against its truth (forces, torques, body height).

Run: ``python benchmarks/bench_calibrate.py [--seeds 24] [--quick]``. Not a test.
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from calibration import calibrate
from calibration.api import observations
from calibration.diagnostics import bootstrap_refits, bootstrap_theta, leave_one_hold_out
from calibration.fit import fit, residuals
from calibration.holds import average_holds
from calibration.model import CalibrationModel
from calibration.params import Layout
from calibration.rig import default_rig
from calibration.stance import stance
from pipeline.errors import KinematicsError
from pipeline.ingest import ingest
from pipeline.robot.model import Robot, default_robot
from pipeline.simulate.calibration_routine import calibration_plan
from pipeline.simulate.config import SimulationConfig
from pipeline.simulate.output import write_simulation
from pipeline.simulate.run import simulate
from pipeline.simulate.springs_truth import true_springs

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_logs" / "calibration.mcap"
TARGET = {"laser": 0.015, "imu": 0.02}


def speed(robot: Robot, repeats: int) -> None:
    """Implicit Jacobian vs plain finite differences of the solver, same fit."""
    tel = ingest(SAMPLE)
    rig = default_rig(robot)
    hd = average_holds(tel, rig)
    print(f"speed: shipped log, {hd.n_holds} holds")
    print(f"{'fit':14s} {'jacobian':20s} {'wall ms':>8s} {'nfev':>5s} {'njev':>5s} "
          f"{'max |dk| vs implicit':>21s}")
    cases = (("laser", Layout(robot.n_legs)), ("imu", Layout(robot.n_legs, imu_mount=True)))
    for mode, lay in cases:
        obs = observations(hd, robot.n_legs, mode, rig.tire_ids, [])
        label = f"{mode} (P={lay.size})"
        model = CalibrationModel(stance(robot, hd.q_rad), robot.weight_n, rig.corners_base_m,
                                 lay)
        theta0 = lay.initial(default_springs(robot))
        times = {}
        for name in ("implicit", "finite differences"):
            best = np.inf
            for _ in range(repeats):
                t0 = time.perf_counter()
                if name == "implicit":
                    res = fit(model, obs, theta0)
                    theta, nfev, njev = res.theta, res.nfev, res.nfev
                else:
                    raw = least_squares(lambda th, m=model, o=obs: residuals(m, o, th), theta0,
                                        jac="2-point", method="trf", xtol=1e-10, ftol=1e-10,
                                        gtol=1e-10, max_nfev=50)
                    theta, nfev, njev = raw.x, raw.nfev, raw.njev
                best = min(best, time.perf_counter() - t0)
            times[name] = best
            if name == "implicit":
                ref = theta
            dk = np.abs(np.exp(theta[:6]) / np.exp(ref[:6]) - 1).max()  # k_zz
            print(f"{label:14s} {name:20s} {1e3 * best:8.1f} {nfev:5d} {njev:5d} {dk:21.2e}")
        print(f"{label:14s} ratio finite differences / implicit: "
              f"{times['finite differences'] / times['implicit']:.1f}x")


def bootstrap_check(robot: Robot, samples: int) -> None:
    """The one-step wild-bootstrap replicates against full nonlinear refits."""
    tel = ingest(SAMPLE)
    rig = default_rig(robot)
    hd = average_holds(tel, rig)
    print(f"bootstrap: {samples} replicates, one Gauss-Newton step vs full refit "
          "(k_zz sigma in %)")
    for mode, lay in (("laser", Layout(6)), ("imu", Layout(6, imu_mount=True))):
        obs = observations(hd, 6, mode, rig.tire_ids, [])
        model = CalibrationModel(stance(robot, hd.q_rad), robot.weight_n, rig.corners_base_m,
                                 lay)
        res = fit(model, obs, lay.initial(default_springs(robot)))
        rows, _ = np.nonzero(obs.use)
        loho = leave_one_hold_out(res, rows, hd.n_holds)
        t0 = time.perf_counter()
        one = bootstrap_theta(res, rows, hd.n_holds, loho.normalised)[:samples]
        t_one = time.perf_counter() - t0
        t0 = time.perf_counter()
        full = bootstrap_refits(model, obs, res, rows, loho.normalised, samples=samples)
        t_full = time.perf_counter() - t0
        dev = (np.abs(one - full) / res.sigma).max()
        print(f"  {mode:6s} one-step {1e3 * t_one:6.1f} ms, refits {t_full:5.2f} s; "
              f"max |difference| {dev:.3f} sigma; sigma one-step "
              + " ".join(f"{100 * v:.3f}" for v in one[:, :6].std(axis=0, ddof=1))
              + " | refits " + " ".join(f"{100 * v:.3f}" for v in full[:, :6].std(axis=0,
                                                                                  ddof=1)))


def jacobian_only(robot: Robot, repeats: int) -> None:
    """One Jacobian of every layout: implicit vs plain finite differences of the solver."""
    tel = ingest(SAMPLE)
    rig = default_rig(robot)
    hd = average_holds(tel, rig)
    st = stance(robot, hd.q_rad)
    print(f"one Jacobian ({hd.n_holds} holds): {'P':>3s} {'implicit ms':>12s} "
          f"{'finite diff ms':>15s} {'ratio':>6s}")
    for name, lay in (("linear", Layout(6)), ("linear + IMU mount", Layout(6, imu_mount=True)),
                      ("tangential", Layout(6, tangential=True)),
                      ("tangential + two-stage + mount",
                       Layout(6, tangential=True, two_stage=True, imu_mount=True))):
        model = CalibrationModel(st, robot.weight_n, rig.corners_base_m, lay)
        theta = lay.initial(default_springs(robot))
        n = 5 * repeats
        t0 = time.perf_counter()
        for _ in range(n):
            model.jacobian(theta)
        t_imp = (time.perf_counter() - t0) / n
        t0 = time.perf_counter()
        for _ in range(n):
            base = model.predict(theta).stacked()
            for j in range(lay.size):
                step = np.zeros(lay.size)
                step[j] = 1e-6
                _ = (model.predict(theta + step).stacked() - base) / 1e-6
        t_fd = (time.perf_counter() - t0) / n
        print(f"  {name:32s} {lay.size:3d} {1e3 * t_imp:12.2f} {1e3 * t_fd:15.2f} "
              f"{t_fd / t_imp:5.1f}x")


def default_springs(robot: Robot):
    from pipeline.statics.springs import Springs

    return Springs.uniform(robot.n_legs)


def process(repeats: int) -> None:
    """``swaylab calibrate`` on the shipped log, as a process from the shell."""
    walls = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "pipeline.cli.main", "calibrate", str(SAMPLE),
                            "-o", str(Path(tmp) / f"s{k}.toml")], check=True,
                           capture_output=True)
            walls.append(time.perf_counter() - t0)
    print(f"process: swaylab calibrate sample_logs/calibration.mcap: median "
          f"{np.median(walls):.2f} s, best {min(walls):.2f} s over {repeats} (target <= 5 s)")


def _run_settings(seed: int, attempt: int = 0
                  ) -> tuple[float, dict[str, object], dict[str, object]]:
    """(payload kg, plan kwargs, config kwargs) of study seed ``seed`` (``attempt``: a new
    draw when the previous one put a foot out of reach)."""
    if seed % 2 == 0:
        return 0.0, {}, {}
    rng = np.random.default_rng([seed, 77, attempt])
    legs = tuple(int(i) + 1 for i in rng.permutation(6))
    plan = {"height_m": float(rng.uniform(1.85, 2.05)),
            "foot_radius_m": float(rng.uniform(1.5, 1.65)),
            "shift_m": float(rng.uniform(0.1, 0.15)), "tilt_deg": float(rng.uniform(2, 3.5)),
            "legs": legs}
    cfg = {"calibration_hold_s": float(rng.uniform(1.5, 2.5)),
           "range_rate_hz": float(rng.choice([2.0, 5.0, 10.0])),
           "range_shared_stamp": bool(rng.integers(2)),
           "imu_mount_roll_deg": float(rng.uniform(-0.5, 0.5)),
           "imu_mount_pitch_deg": float(rng.uniform(-0.5, 0.5)),
           "imu_mount_yaw_deg": float(rng.uniform(-3, 3))}
    return float(rng.uniform(0, 200)), plan, cfg


def study(robot: Robot, seeds: int) -> None:
    """Accuracy and sigma coverage over ``seeds`` simulated runs."""
    errs: dict[str, list[np.ndarray]] = {"laser": [], "imu": []}
    sig: dict[str, list[np.ndarray]] = {"laser": [], "imu": []}
    boot: dict[str, list[np.ndarray]] = {"laser": [], "imu": []}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(seeds):
            springs = true_springs(6, np.random.default_rng([seed, 0x5EED]))
            for attempt in range(10):
                payload, plan_kw, cfg_kw = _run_settings(seed, attempt)
                heavy = robot.with_payload(payload) if payload else robot
                try:
                    plan = calibration_plan(heavy, **plan_kw)  # type: ignore[arg-type]
                except KinematicsError:
                    continue  # a pose out of the legs' reach: draw another run
                break
            cfg = SimulationConfig(seed=100 + seed, **cfg_kw)  # type: ignore[arg-type]
            sim = simulate(heavy, plan, springs, cfg)
            path = Path(tmp) / f"cal{seed}.mcap"
            write_simulation(sim, path, "mcap")
            tel = ingest(path)
            line = [f"seed {seed:2d} {'varied' if plan_kw else 'default'}"]
            for mode in ("laser", "imu"):
                cal = calibrate(tel, robot, mode=mode, payload_kg=payload)
                k = cal.springs.k_zz_n_per_m
                e = k / springs.k_zz_n_per_m - 1
                errs[mode].append(e)
                sig[mode].append(cal.k_zz_sigma_n_per_m / k)
                boot[mode].append(cal.bootstrap_sigma / k)
                line.append(f"{mode} max|err| {100 * np.abs(e).max():5.2f} % "
                            f"(sigma {100 * np.median(sig[mode][-1]):4.2f} %)")
            print("  " + "  ".join(line), flush=True)
    print(f"accuracy over {seeds} seeds x 6 feet (true k_zz 3-5 kgf/mm):")
    print(f"{'mode':6s} {'target':>7s} {'max|err|':>9s} {'rms err':>8s} {'median sigma':>13s} "
          f"{'<1 sigma':>9s} {'<2 sigma':>9s} {'<2 boot':>8s} {'seeds in target':>16s}")
    for mode in ("laser", "imu"):
        e, s, b = np.array(errs[mode]), np.array(sig[mode]), np.array(boot[mode])
        z = np.abs(e) / s
        ok = (np.abs(e).max(axis=1) < TARGET[mode]).sum()
        print(f"{mode:6s} {100 * TARGET[mode]:6.1f}% {100 * np.abs(e).max():8.2f}% "
              f"{100 * np.sqrt(np.mean(e**2)):7.2f}% {100 * np.median(s):12.2f}% "
              f"{100 * np.mean(z < 1):8.0f}% {100 * np.mean(z < 2):8.0f}% "
              f"{100 * np.mean(np.abs(e) / b < 2):7.0f}% {ok:>10d}/{seeds}")


def walk(robot: Robot) -> None:
    """The shipped walk estimated with default and calibrated springs, against its truth."""
    if importlib.util.find_spec("pipeline.estimate.api") is None:
        print("walk: pipeline.estimate is not available on this branch; comparison skipped")
        return
    from scipy.spatial.transform import Rotation

    from pipeline.estimate import estimate
    from pipeline.simulate.truth import read_truth
    from pipeline.statics.springs import Springs

    cal = calibrate(ingest(SAMPLE), robot)
    print("walk: walk_reference.mcap estimated with default and calibrated springs "
          "(same robot, seed 1), errors against the truth sidecar:")
    print(f"{'springs':12s} {'force rms N':>12s} {'tau rms Nm':>11s} {'z rms mm':>9s} "
          f"{'tilt rms mdeg':>14s}")
    log = ROOT / "sample_logs" / "walk_reference.mcap"
    tel = ingest(log)
    truth, meta = read_truth(log)
    side = meta["springs"]
    true = Springs.create(6, side["k_xx"], side["k_yy"], side["k_zz"])
    for name, springs in (("default", Springs.uniform(6)), ("calibrated", cal.springs),
                          ("true", true)):
        est = estimate(tel, robot, springs=springs)
        ok = est.valid & truth.in_contact.any(axis=1)
        f_err = (est.forces - truth.forces)[ok]
        tau_err = (est.tau - truth.tau)[ok]
        z_err = (est.base_pose[:, 2] - truth.base_pose[:, 2])[ok]
        up_e = Rotation.from_quat(est.base_pose[ok, 3:]).as_matrix()[:, 2, :]
        up_t = Rotation.from_quat(truth.base_pose[ok, 3:]).as_matrix()[:, 2, :]
        tilt = np.degrees(np.arccos(np.clip((up_e * up_t).sum(axis=1), -1, 1)))
        print(f"{name:12s} {np.sqrt(np.mean(f_err**2)):12.1f} "
              f"{np.sqrt(np.mean(tau_err**2)):11.2f} {1e3 * np.sqrt(np.mean(z_err**2)):9.2f} "
              f"{1e3 * np.sqrt(np.mean(tilt**2)):14.2f}")


def main() -> None:
    """Run the benchmark and print the tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=24, help="seeds of the accuracy study")
    ap.add_argument("--quick", action="store_true", help="3 seeds, one repeat")
    ap.add_argument("--skip-study", action="store_true")
    args = ap.parse_args()
    robot = default_robot()
    repeats = 1 if args.quick else 3
    speed(robot, repeats)
    jacobian_only(robot, repeats)
    bootstrap_check(robot, 10 if args.quick else 40)
    process(repeats)
    walk(robot)
    if not args.skip_study:
        study(robot, 3 if args.quick else args.seeds)


if __name__ == "__main__":
    main()
