"""The plant a certificate linearises at any payload scale of its range.

The payload enters an arm's model affinely: the mass matrix, the gravity forces and the rigid
parameters are linear in the payload's mass, first moment and inertia, which a payload scale s
multiplies together (spec.types.RigidBody.scaled). In one basis the plant at s is then exactly
the nominal one plus (s - 1) / (S - 1) times its difference to the variant at S = REFERENCE_SCALE,
so that two derivations serve the whole range. The basis is the nominal arm's (the one its
emitted code runs with other parameters: derive's shapes_from), not each variant's own
clamped_mass shapes; stiffness and damping depend on the beams alone and are the nominal ones.
"""
from __future__ import annotations

REFERENCE_SCALE = 2.0     # the heavier variant that sets the slope


class PayloadFamily:
    """The plant at any payload scale (module docstring): the nominal model and one heavier
    variant in its basis, combined affinely."""

    def __init__(self, spec, model):
        from ..model import derive
        from ..spec.variants import plant_variant
        self.model = model
        self.nominal = model.numeric()
        heavier = derive(plant_variant(spec, REFERENCE_SCALE, name=spec.name), shapes_from=spec)
        self.heavier = heavier.numeric()
        self.parameter_slope = (heavier.parameter_values - model.parameter_values) / (REFERENCE_SCALE - 1.0)

    def at(self, scale: float):
        return ScaledPlant(self, float(scale))


class ScaledPlant:
    """The plant of PayloadFamily at one payload scale, with the attributes and the numeric
    evaluators grid_point reads."""

    def __init__(self, family: PayloadFamily, scale: float):
        m = family.model
        self._family, self._k = family, (scale - 1.0) / (REFERENCE_SCALE - 1.0)
        self.spec, self.task, self.n, self.nj, self.ne = m.spec, m.task, m.n, m.nj, m.ne
        self.K, self.D = m.K, m.D
        self.parameter_names = m.parameter_names
        self.parameter_values = m.parameter_values + (scale - 1.0) * family.parameter_slope

    def numeric(self):
        return self

    def _blend(self, a, b):
        return a + self._k * (b - a)

    def mass_matrix(self, q):
        f = self._family
        return self._blend(f.nominal.mass_matrix(q), f.heavier.mass_matrix(q))

    def gravity(self, q):
        f = self._family
        return self._blend(f.nominal.gravity(q), f.heavier.gravity(q))

    def jacobians(self, q):          # kinematics: the payload's mass does not move them
        return self._family.nominal.jacobians(q)

    def tip_pose(self, q):
        return self._family.nominal.tip_pose(q)
