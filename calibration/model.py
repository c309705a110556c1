"""The spring-mass measurement model of a calibration run and its Jacobian.

In: the unsagged :class:`~calibration.stance.Stance` of H holds, the robot's weight (N), the
rig's corner points (C, 3) in {R}, m, and a parameter vector theta (P,) of a
:class:`~calibration.params.Layout`.
Out: a :class:`Prediction` per hold -- corner heights (H, C) m above the ground, tire
compressions (H, L) m, the IMU's up vector in the IMU frame (H, 3) -- and its Jacobian with
respect to theta.

Physics (thesis 2.2.2, eqs. 2.1-2.14): :func:`~pipeline.statics.compliant.solve_compliant`
gives each hold's sag, a rigid displacement u = (d, theta_R) of the body about its centre of
mass c. With the sagged base pose of :func:`~pipeline.statics.compliant.apply_sag`:
  corner height  h_k = z of the rig point r_k (in {R}) transformed by the sagged pose;
  compression    delta_i = -(Delta r_i,z + Delta h_i), reported as max(delta_i, 0);
  IMU up vector  v = M^T (R_sag R_ref)^T e_z, with M = exp([phi]x) the IMU mounting rotation
                 (its x/y parts also absorb the ground's absolute tilt; yaw drops out).

Jacobian by the implicit-function theorem: the balance residual G(u, theta) (sum of forces
and of moments about c, eqs. 2.5-2.6) is zero at the solution, so
  du/dtheta = -(dG/du)^-1 dG/dtheta,   dm/dtheta = dm/du du/dtheta + dm/dtheta|_u.
dG/du and dm/du are central differences over the six components of u (evaluated for every
hold at once with :func:`~pipeline.statics.compliant.foot_forces`), dG/dtheta is analytic
(every force is a stiffness times a deflection): 12 small batched evaluations instead of
P full spring-mass solves (``benchmarks/bench_calibrate.py`` compares with plain finite
differences of the solver; ``tests/calibration/test_model.py`` checks the two agree).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from calibration.params import Layout
from calibration.stance import Stance
from pipeline.statics.compliant import apply_sag, foot_forces, solve_compliant
from pipeline.statics.springs import Springs

STEP_U = 1e-6
"""Central-difference step of the sag displacement, m and rad."""
STEP_THETA = 1e-6
"""Central-difference step of the mount rotation, rad."""


@dataclass(frozen=True)
class Prediction:
    """Model predictions of H holds.

    corner_m : (H, C) corner heights above the ground, m.
    tire_m : (H, L) tire compressions (>= 0), m.
    up_imu : (H, 3) unit up vector in the IMU frame.
    forces_world_n : (H, L, 3) contact forces, {W}, N. sag_pose : (H, 7) sagged base pose.
    converged : (H,) bool, holds with a statically stable spring-mass solution.
    """

    corner_m: np.ndarray
    tire_m: np.ndarray
    up_imu: np.ndarray
    forces_world_n: np.ndarray
    sag_pose: np.ndarray
    converged: np.ndarray

    def stacked(self) -> np.ndarray:
        """(H, C + L + 3) every measurement of a hold in block order corner, tire, up."""
        return np.concatenate([self.corner_m, self.tire_m, self.up_imu], axis=1)


def _rotvec_matrices(rotvec: np.ndarray) -> np.ndarray:
    return Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_matrix().reshape(*rotvec.shape[:-1],
                                                                          3, 3)


@dataclass(frozen=True, eq=False)
class CalibrationModel:
    """The measurement model of one set of holds (see module docstring).

    stance : unsagged stance of the H holds. weight_n : robot weight (with payload), N.
    corners_base_m : (C, 3) rig corner points in {R}, m. layout : the fitted parameters.
    """

    stance: Stance
    weight_n: float
    corners_base_m: np.ndarray
    layout: Layout

    @property
    def n_holds(self) -> int:
        """H."""
        return int(self.stance.base_pose.shape[0])

    def subset(self, holds: np.ndarray) -> CalibrationModel:
        """The model of a subset (or resampling) of the holds, index array (H',)."""
        s = self.stance
        sub = Stance(base_pose=s.base_pose[holds], contact_world_m=s.contact_world_m[holds],
                     com_world_m=s.com_world_m[holds], lift_m=s.lift_m[holds],
                     planted=s.planted[holds])
        return CalibrationModel(sub, self.weight_n, self.corners_base_m, self.layout)

    def _measure(self, d: np.ndarray, rot: np.ndarray, mount: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Corner heights (..., H, C), compressions (..., H, L), IMU up vectors (..., H, 3)
        and sagged poses (..., H, 7) at sag displacements d (..., H, 3), rot (..., H, 3, 3)
        and mounting rotation (3,) (leading axes: perturbation copies)."""
        s = self.stance
        shape = d.shape[:-1]
        pose = np.broadcast_to(s.base_pose, (*shape, 7)).reshape(-1, 7)
        com = np.broadcast_to(s.com_world_m, (*shape, 3)).reshape(-1, 3)
        rotvec = Rotation.from_matrix(rot.reshape(-1, 3, 3)).as_rotvec()
        sagged = apply_sag(pose, com, d.reshape(-1, 3), rotvec)
        r_total = Rotation.from_quat(sagged[:, 3:]).as_matrix()
        corner_z = sagged[:, None, 2] + np.einsum("nj,cj->nc", r_total[:, 2, :],
                                                  self.corners_base_m)
        up_body = r_total[:, 2, :]  # R^T e_z: the third row of R
        up_imu = up_body @ Rotation.from_rotvec(mount).as_matrix()  # M^T v as a row vector
        rho0 = s.contact_world_m - s.com_world_m[:, None, :]
        moved = np.einsum("...hij,hlj->...hli", rot, rho0)
        drz = d[..., None, 2] + moved[..., 2] - rho0[..., 2]
        tire = np.maximum(-(drz + s.lift_m), 0.0)
        return (corner_z.reshape(*shape, -1), tire, up_imu.reshape(*shape, 3),
                sagged.reshape(*shape, 7))

    def _balance(self, d: np.ndarray, rot: np.ndarray, springs: Springs) -> np.ndarray:
        """Balance residual G (..., H, 6): sum of forces + weight (N) and sum of moments
        about the displaced CoM (N m) at sag (d, rot) (eqs. 2.5-2.6)."""
        s = self.stance
        rho0 = s.contact_world_m - s.com_world_m[:, None, :]
        rho = np.einsum("...hij,hlj->...hli", rot, rho0)
        dr = d[..., None, :] + rho - rho0
        f, _, _ = foot_forces(dr, np.broadcast_to(s.lift_m, dr.shape[:-1]), springs)
        out = np.empty((*d.shape[:-1], 6))
        out[..., :3] = f.sum(axis=-2)
        out[..., 2] -= self.weight_n
        out[..., 3:] = np.cross(rho, f).sum(axis=-2)
        return out

    def _spring_sensitivity(self, d: np.ndarray, rot: np.ndarray, springs: Springs
                            ) -> np.ndarray:
        """dG/dtheta (H, 6, n_springs) at fixed sag (d (H, 3), rot (H, 3, 3)): the forces of
        eqs. 2.11-2.13 differentiated by ln k (f = k x deflection, so df/dln k = f; for the
        second Tweel stage f = F + k2 (delta - F / k1))."""
        s, lay = self.stance, self.layout
        n_legs, n_spr = lay.n_legs, lay.n_springs
        rho0 = s.contact_world_m - s.com_world_m[:, None, :]
        rho = np.einsum("hij,hlj->hli", rot, rho0)
        f, comp, _ = foot_forces(d[:, None, :] + rho - rho0, s.lift_m, springs)
        h = len(d)
        df = np.zeros((h, n_legs, 3, n_spr))  # d f_foot / d theta_j
        legs = np.arange(n_legs)
        dfz_dk1 = f[..., 2]
        k1 = springs.k_zz_n_per_m
        d_break = springs.break_compression_m
        if lay.two_stage and springs.k_zz2_n_per_m is not None and springs.f_break_n is not None \
                and d_break is not None:
            k2, fb = springs.k_zz2_n_per_m, springs.f_break_n
            second = comp > d_break
            dfz_dk1 = np.where(second, k2 * d_break, f[..., 2])
            df[:, :, 2, -2] = np.where(second, k2 * (comp - d_break), 0.0)
            df[:, :, 2, -1] = np.where(second, fb * (1.0 - k2 / k1), 0.0)
        df[:, legs, 2, legs] = dfz_dk1
        tang = legs + n_legs if lay.tangential else legs  # tied: k_xx = k_yy = k_zz
        df[:, legs, 0, tang] = f[..., 0]
        df[:, legs, 1, tang] = f[..., 1]
        r = rho[..., None]  # (H, L, 3, 1)
        out = np.empty((h, 6, n_spr))
        out[:, :3] = df.sum(axis=1)
        out[:, 3] = (r[:, :, 1] * df[:, :, 2] - r[:, :, 2] * df[:, :, 1]).sum(axis=1)
        out[:, 4] = (r[:, :, 2] * df[:, :, 0] - r[:, :, 0] * df[:, :, 2]).sum(axis=1)
        out[:, 5] = (r[:, :, 0] * df[:, :, 1] - r[:, :, 1] * df[:, :, 0]).sum(axis=1)
        return out

    def solve(self, theta: np.ndarray) -> tuple[Prediction, np.ndarray, np.ndarray]:
        """Predictions at ``theta`` plus the sag (d (H, 3) m, rot (H, 3, 3))."""
        springs = self.layout.springs(theta)
        s = self.stance
        sol = solve_compliant(s.contact_world_m, s.com_world_m, self.weight_n, springs,
                              s.lift_m, on_failure="flag")
        rot = _rotvec_matrices(sol.sag_rotvec_rad)
        corner, tire, up, sagged = self._measure(sol.sag_translation_m, rot,
                                                 self.layout.mount_rotvec(theta))
        pred = Prediction(corner_m=corner, tire_m=tire, up_imu=up,
                          forces_world_n=sol.forces_world_n, sag_pose=sagged,
                          converged=sol.converged)
        return pred, sol.sag_translation_m, rot

    def predict(self, theta: np.ndarray) -> Prediction:
        """Predictions of every hold at ``theta`` (P,)."""
        return self.solve(theta)[0]

    def jacobian(self, theta: np.ndarray,
                 solved: tuple[Prediction, np.ndarray, np.ndarray] | None = None
                 ) -> tuple[Prediction, np.ndarray]:
        """Predictions and d(stacked measurements)/d theta, (H, C + L + 3, P); ``solved``:
        :meth:`solve`'s result at ``theta`` when already at hand."""
        lay = self.layout
        pred, d, rot = self.solve(theta) if solved is None else solved
        springs = lay.springs(theta)
        mount = lay.mount_rotvec(theta)
        h = self.n_holds
        # six +- perturbations of u = (d, rotation increment on the left)
        eye = np.eye(6) * STEP_U
        du = np.concatenate([eye, -eye])  # (12, 6)
        d_p = d[None] + du[:, None, :3]
        rot_p = np.einsum("khij,hjl->khil", _rotvec_matrices(
            np.broadcast_to(du[:, None, 3:], (12, h, 3)).copy()), rot)
        g_p = self._balance(d_p, rot_p, springs)  # (12, H, 6)
        m_p = np.concatenate(self._measure(d_p, rot_p, mount)[:3], axis=-1)  # (12, H, M)
        dg_du = ((g_p[:6] - g_p[6:]) / (2 * STEP_U)).transpose(1, 2, 0)  # (H, 6, 6)
        dm_du = ((m_p[:6] - m_p[6:]) / (2 * STEP_U)).transpose(1, 2, 0)  # (H, M, 6)
        n_spr = lay.n_springs
        dg_dth = np.zeros((h, 6, lay.size))
        dg_dth[:, :, :n_spr] = self._spring_sensitivity(d, rot, springs)
        du_dth = -np.linalg.solve(dg_du, dg_dth)  # (H, 6, P)
        jac = dm_du @ du_dth
        for j in range(n_spr, lay.size):  # the IMU mount moves only the IMU reading
            step = np.zeros(3)
            step[j - n_spr] = STEP_THETA
            up_p = pred.up_imu @ np.linalg.solve(
                Rotation.from_rotvec(mount).as_matrix(),
                Rotation.from_rotvec(mount + step).as_matrix())
            up_m = pred.up_imu @ np.linalg.solve(
                Rotation.from_rotvec(mount).as_matrix(),
                Rotation.from_rotvec(mount - step).as_matrix())
            jac[:, -3:, j] = (up_p - up_m) / (2 * STEP_THETA)
        return pred, jac
