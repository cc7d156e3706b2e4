"""`model.numeric()`: numpy-in, numpy-out evaluators of a Model, backed by its CasADi Functions.
Matrices are returned as 2-D row-major numpy arrays, vectors as 1-D arrays."""
from __future__ import annotations

import numpy as np

from ..errors import FlexarmError
from ..lazy import lazy_module

scipy_linalg = lazy_module("scipy.linalg")
scipy_rotation = lazy_module("scipy.spatial.transform")


class NumericModel:
    """Evaluators with the method names of the emitted code (issue contract)."""

    def __init__(self, model):
        self.model = model
        self.n, self.nj, self.ne = model.n, model.nj, model.ne
        self._f = model.sx.functions
        self._K = model.K.copy()
        self._D = model.D.copy()
        self.parameter_names = list(model.parameter_names)
        self.parameter_values = model.parameter_values.copy()

    def _vec(self, x, size, what):
        x = np.asarray(x, dtype=float).reshape(-1)
        if x.size != size:
            raise ValueError(f"{what}: expected {size} values, got {x.size}")
        return x

    def mass_matrix(self, q):
        return self._f["mass_matrix"](self._vec(q, self.n, "q")).full()

    def bias(self, q, qd):
        """h = C(q, qd) qd."""
        return self._f["bias"](self._vec(q, self.n, "q"), self._vec(qd, self.n, "qd")).full().ravel()

    def coriolis(self, q, qd):
        return self._f["coriolis"](self._vec(q, self.n, "q"), self._vec(qd, self.n, "qd")).full()

    def gravity(self, q):
        return self._f["gravity"](self._vec(q, self.n, "q")).full().ravel()

    def stiffness(self):
        return self._K.copy()

    def damping(self):
        return self._D.copy()

    def tip_pose(self, q):
        """Planar: (x, y, phi). Spatial: (x, y, z, rx, ry, rz), the position and the rotation
        vector of the end effector's orientation (its axis times its angle in [0, pi])."""
        q = self._vec(q, self.n, "q")
        if "tip_pose" in self._f:
            return self._f["tip_pose"](q).full().ravel()
        T = self.tip_transform(q)
        return np.concatenate([T[:3, 3], scipy_rotation.Rotation.from_matrix(T[:3, :3]).as_rotvec()])

    def tip_transform(self, q):
        """The end effector's 4 x 4 homogeneous transform in the base frame."""
        return self._f["tip_transform"](self._vec(q, self.n, "q")).full()

    def rigid_tip_transform(self, theta):
        """tip_transform of the rigid robot (every beam straight), F_r(theta) as a transform."""
        return self._f["rigid_tip_transform"](self._vec(theta, self.nj, "theta")).full()

    @property
    def task_dimension(self) -> int:
        """Rows of the Jacobians: 3 (x, y, phi) planar, 6 (linear; angular velocity) spatial."""
        return 3 if self.model.planar else 6

    def jacobians(self, q):
        """(J_theta, J_e), task_dimension rows: planar d(x, y, phi)/dt; spatial the end effector's
        linear and angular velocity in the base frame."""
        Jt, Je = self._f["jacobians"](self._vec(q, self.n, "q"))
        return Jt.full(), Je.full().reshape(self.task_dimension, self.ne)

    def jdot_theta(self, q, qd):
        return self._f["jdot_theta"](self._vec(q, self.n, "q"), self._vec(qd, self.n, "qd")).full()

    def rigid_regressor(self, theta, thetadot, v, a):
        """Y (nj x np), columns in parameter_names order."""
        nj = self.nj
        return self._f["rigid_regressor"](self._vec(theta, nj, "theta"),
                                          self._vec(thetadot, nj, "thetadot"),
                                          self._vec(v, nj, "v"), self._vec(a, nj, "a")).full()

    def rigid_mass_matrix(self, theta, alpha=None):
        alpha = self.parameter_values if alpha is None else alpha
        return self._f["rigid_mass_matrix"](self._vec(theta, self.nj, "theta"), alpha).full()

    def rigid_gravity(self, theta, alpha=None):
        """g_theta(theta; alpha) of the rigid robot (zero without gravity)."""
        alpha = self.parameter_values if alpha is None else alpha
        return self._f["rigid_gravity"](self._vec(theta, self.nj, "theta"), alpha).full().ravel()

    def rigid_coriolis(self, theta, thetadot, alpha=None):
        alpha = self.parameter_values if alpha is None else alpha
        return self._f["rigid_coriolis"](self._vec(theta, self.nj, "theta"),
                                         self._vec(thetadot, self.nj, "thetadot"), alpha).full()

    def forward_dynamics(self, q, qd, tau):
        """qdd from M qdd = B tau - h - D qd - K q - g (eq. 1)."""
        q, qd = self._vec(q, self.n, "q"), self._vec(qd, self.n, "qd")
        tau = self._vec(tau, self.nj, "tau")
        rhs = -self.bias(q, qd) - self._D @ qd - self._K @ q - self.gravity(q)
        rhs[:self.nj] += tau
        try:
            factor = scipy_linalg.cho_factor(self.mass_matrix(q))
        except np.linalg.LinAlgError:
            raise FlexarmError("forward_dynamics: the mass matrix is not positive definite") from None
        return scipy_linalg.cho_solve(factor, rhs)
