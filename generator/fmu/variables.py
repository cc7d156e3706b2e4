"""The variables of an arm's FMU, in value-reference order: what each is (its kind), its name,
unit, start value and meaning, in blocks that the C core (runtime_c/flexarm_fmu.c) addresses by
their first value reference.

Model Exchange, the plant: the runtime parameters (tunable), the states q and qd (each rate
also the derivative of its coordinate), the accelerations, the joint torques (inputs), and the
outputs: joint angles and rates, the end-effector pose, each beam's tip deflection and the
strain-gauge readings.
Co-Simulation, the closed loop of a scenario: the plant's runtime parameters (tunable: a payload
changed between steps), those the controller knows (fixed), the gains Kp and Kd and mu (and the
adaptive law's Lambda and Gamma: tunable), the reference (the move's joint angles and times:
fixed), and the outputs: those of the plant, the desired pose, the torques (and the estimates)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model.arm_data import SPATIAL_FAMILIES
from ..sim.setup import MODES
from ..spec.runtime import runtime_slices
from ..spec.structure import PLANAR_TASK, SPATIAL_TASK
from .units import KG, M, N, ONE, RAD, S, Unit

# the C core's FMU_KIND_* of each kind of variable
C_KIND = {"fixed": 0, "tunable": 1, "state": 2, "input": 3, "independent": 4, "output": 4,
          "derivative": 4}
FAMILY_WORDS = {"y": ("v", "deflection along the beam's y axis", "curvature_y", "v''"),
                "z": ("w", "deflection along the beam's z axis", "curvature_z", "w''")}


@dataclass(frozen=True)
class Variable:
    name: str
    kind: str             # independent, fixed, tunable, state, input, output, derivative
    unit: Unit
    description: str
    start: float = None   # given for parameters, states and inputs
    derivative_of: int = None    # the value reference of the variable this is the rate of
    minimum: float = None
    maximum: float = None
    nominal: float = None         # a state's typical magnitude (an integrator scales by it)


@dataclass
class Layout:
    """An FMU's variables (value reference = index), each block's first value reference, the
    beam outputs' map from the elastic coordinates, and where each runtime value's component
    sits in the NAME_params struct (field expression, offset in its block)."""
    kind: str                                    # "me" or "cs"
    variables: list = field(default_factory=list)
    blocks: dict = field(default_factory=dict)
    beam_map: np.ndarray = None                  # beam outputs x NE1
    runtime_fields: tuple = ()

    def add(self, block, variables):
        self.blocks[block] = len(self.variables)
        self.variables.extend(variables)

    def block(self, name) -> list:
        """The variables of a block."""
        start = self.blocks[name]
        ends = sorted(v for v in self.blocks.values() if v > start)
        return self.variables[start:ends[0] if ends else len(self.variables)]

    def references(self, kinds) -> list:
        return [i for i, v in enumerate(self.variables) if v.kind in kinds]


def task_names(model) -> tuple:
    return PLANAR_TASK if model.planar else SPATIAL_TASK


def coordinate_unit(name: str) -> Unit:
    """A task coordinate's unit: m for the position, rad for an angle or rotation-vector row."""
    return M if name in ("x", "y", "z") else RAD


def wrench_unit(name: str) -> Unit:
    """What a gain turns an error in that coordinate's row into: a force (N) or a moment (N.m)."""
    return N if name in ("x", "y", "z") else N * M


def parameter_unit(name: str) -> Unit:
    """A rigid-robot parameter's unit from its name (link2.m, link2.mx, link2.Izz, rotor1.I)."""
    quantity = name.rsplit(".", 1)[-1]
    if quantity == "m":
        return KG
    if quantity in ("mx", "my", "mz"):
        return KG * M
    return KG * M ** 2


def _pose_variables(model, prefix, kind, what) -> list:
    words = {"x": "x", "y": "y", "z": "z", "phi": "angle phi", "rx": "rotation vector x",
             "ry": "rotation vector y", "rz": "rotation vector z"}
    return [Variable(f"{prefix}.{c}", kind, coordinate_unit(c),
                     f"{what}: {words[c]} in the base frame"
                     + (" (of log(R), R the orientation)" if c.startswith("r") else ""))
            for c in task_names(model)]


def runtime_variables(model, prefix, kind, values, who) -> list:
    values = np.asarray(values, float)
    return [Variable(prefix + name, kind, Unit.parse(r.unit), f"{who} {r.doc}", float(value))
            for r, at in runtime_slices(model.runtime) for name, value in zip(r.names, values[at])]


def runtime_fields(model) -> tuple:
    """(C lvalue in NAME_params, offset in a runtime block) of every runtime component."""
    return tuple((f"{r.field}[{i}]" if r.components else r.field, at.start + i)
                 for r, at in runtime_slices(model.runtime) for i in range(r.size))


def beam_outputs(model, arm) -> tuple:
    """(variables, map NBEAM x NE1): per beam its tip deflection (and twist) and its gauge
    readings, linear in the elastic coordinates."""
    nj, ne1 = model.nj, max(model.ne, 1)
    variables, rows = [], []
    gauges = {g.name: g for g in arm.gauges}

    def row(coords, values):
        r = np.zeros(ne1)
        r[[c - nj for c in coords]] = values
        rows.append(r)

    for beam in model.spec.beams:
        coords = list(model.beam_coords[beam.name])
        bi, g = model.integrals[beam.name], gauges[beam.name]
        stations = ", ".join(f"{x:.4g}" for x in g.positions)
        if model.planar:
            variables.append(Variable(f"{beam.name}.v_tip", "output", M,
                                      f"beam {beam.name}: its tip's deflection v(L)"))
            row(coords, bi.psi_tip)
            families = ["y"]
        else:
            ny, nz, nt = bi.ny, bi.nz, bi.nt
            families = [f for f, n in zip(SPATIAL_FAMILIES, (ny, nz, nt)) if n]
            if ny:
                variables.append(Variable(f"{beam.name}.v_tip", "output", M,
                                          f"beam {beam.name}: its tip's {FAMILY_WORDS['y'][1]}, v(L)"))
                row(coords[:ny], bi.psi_y_tip)
            if nz:
                variables.append(Variable(f"{beam.name}.w_tip", "output", M,
                                          f"beam {beam.name}: its tip's {FAMILY_WORDS['z'][1]}, w(L)"))
                row(coords[ny:ny + nz], bi.psi_z_tip)
            if nt:
                variables.append(Variable(f"{beam.name}.twist_tip", "output", RAD,
                                          f"beam {beam.name}: its tip's twist phi(L)"))
                row(coords[ny + nz:], bi.chi_tip)
        readings = np.array(g.curvature_from_modes)          # readings x the beam's modes
        k = len(g.positions)
        for n, family in enumerate(families):
            for i in range(k):
                if family == "t":
                    name, unit, what = "twist_rate", RAD / M, "the shear gauge's twist rate phi'"
                elif model.planar:
                    name, unit, what = "curvature", ONE / M, "the gauge's curvature u''"
                else:
                    _, _, name, symbol = FAMILY_WORDS[family]
                    unit, what = ONE / M, f"the gauge's curvature {symbol}"
                variables.append(Variable(
                    f"{beam.name}.gauge{i + 1}.{name}", "output", unit,
                    f"beam {beam.name}, strain gauge {i + 1} of {k} (stations x = {stations} m): "
                    f"{what} (strain = -(thickness / 2) x curvature)"))
                row(coords, readings[n * k + i])
    return variables, np.array(rows).reshape(len(rows), ne1)


NOMINAL_TIP_DEFLECTION = 1e-3   # m (or rad of twist): a mode's nominal moves its tip this far


def nominals(model) -> np.ndarray:
    """Each coordinate's nominal: 1 rad for a joint; for a mode, the amplitude that moves its
    beam's tip NOMINAL_TIP_DEFLECTION (m, or rad of twist), at most 1."""
    out = np.ones(model.n)
    for beam in model.spec.beams:
        coords, bi = list(model.beam_coords[beam.name]), model.integrals[beam.name]
        tips = bi.psi_tip if model.planar else np.concatenate(
            [bi.psi_y_tip if bi.ny else [], bi.psi_z_tip if bi.nz else [], bi.chi_tip if bi.nt else []])
        for c, tip in zip(coords, np.atleast_1d(tips)):
            out[c] = min(1.0, NOMINAL_TIP_DEFLECTION / abs(tip)) if tip else 1.0
    return out


def model_exchange(model, arm, start_q=None) -> Layout:
    """The plant's variables. start_q: the coordinates' start values (default zero)."""
    layout = Layout("me")
    names = list(model.coordinate_names)
    q0 = np.zeros(model.n) if start_q is None else np.asarray(start_q, float)
    units = [RAD] * model.nj + [ONE] * model.ne
    nominal = nominals(model)
    layout.add("TIME", [Variable("time", "independent", S, "simulation time")])
    layout.add("PLANT", runtime_variables(model, "", "tunable", model.runtime_defaults, "the plant:"))
    q_ref = len(layout.variables)
    layout.add("Q", [Variable(n, "state", u, _coordinate_words(model, i), float(q0[i]),
                              nominal=float(nominal[i]))
                     for i, (n, u) in enumerate(zip(names, units))])
    qd_ref = len(layout.variables)
    layout.add("QD", [Variable(f"der({n})", "state", u / S, f"rate of {n}", 0.0,
                               derivative_of=q_ref + i, nominal=float(nominal[i]))
                      for i, (n, u) in enumerate(zip(names, units))])
    layout.add("QDD", [Variable(f"der(der({n}))", "derivative", u / S ** 2, f"acceleration of {n}",
                                derivative_of=qd_ref + i)
                       for i, (n, u) in enumerate(zip(names, units))])
    layout.add("TAU", [Variable(f"tau.{j}", "input", N * M, f"the torque at joint {j}", 0.0)
                       for j in model.joint_names])
    _plant_outputs(layout, model, arm)
    return layout


def _coordinate_words(model, i) -> str:
    if i < model.nj:
        return f"joint {model.joint_names[i]}'s angle"
    beam = next(b for b, coords in model.beam_coords.items() if i in coords)
    return f"a modal amplitude of beam {beam} (its deflection is the mode shape times it)"


def _plant_outputs(layout, model, arm):
    layout.add("THETA", [Variable(f"{j}.angle", "output", RAD, f"joint {j}'s angle")
                         for j in model.joint_names])
    layout.add("THETADOT", [Variable(f"{j}.rate", "output", RAD / S, f"joint {j}'s rate")
                            for j in model.joint_names])
    layout.add("POSE", _pose_variables(model, "tip", "output", "the end effector's pose"))
    variables, layout.beam_map = beam_outputs(model, arm)
    layout.add("BEAM", variables)
    layout.runtime_fields = runtime_fields(model)


def co_simulation(model, arm, setup, scenario) -> Layout:
    """The closed loop's variables, their start values the scenario's (its flexarm.sim.setup)."""
    layout = Layout("cs")
    tasks = [task_names(model)[r] for r in model.task.rows]
    adaptive = setup.mode == MODES["adaptive"]
    layout.add("TIME", [Variable("time", "independent", S, "simulation time")])
    layout.add("PLANT", runtime_variables(model, "plant.", "tunable", setup.plant_params,
                                          "the plant (simulated arm):"))
    layout.add("MODEL", runtime_variables(model, "controller.", "fixed", setup.model_params,
                                          "what the controller knows:"))

    def matrix(symbol, values, unit_of, words):
        return [Variable(f"{symbol}[{a},{b}]", "tunable", unit_of(a, b),
                         f"{words}, row {a}, column {b}", float(values[i, j]))
                for i, a in enumerate(tasks) for j, b in enumerate(tasks)]

    layout.add("KP", matrix("Kp", setup.Kp, lambda a, b: wrench_unit(a) / coordinate_unit(b),
                            "the mu-tip position gain K_p (eq. 20)"))
    layout.add("KD", matrix("Kd", setup.Kd, lambda a, b: wrench_unit(a) * S / coordinate_unit(b),
                            "the mu-tip rate gain K_d (eqs. 20, 48)"))
    layout.add("MU", [Variable("mu", "tunable", ONE, "the mu of the mu-tip output (eq. 5): 0 the "
                               "rigid tip, 1 the real tip", float(setup.mu))])
    if adaptive:
        layout.add("LAMBDA", matrix("Lambda", setup.Lambda,
                                    lambda a, b: coordinate_unit(a) / (S * coordinate_unit(b)),
                                    "the filtered-error weight Lambda (eq. 29)"))
        layout.add("GAMMA", [Variable(f"Gamma[{p}]", "tunable", parameter_unit(p) ** 2 / (N * M),
                                      f"the adaptation gain of {p} (eq. 49; 0: not adapted)",
                                      float(g), minimum=0.0)
                             for p, g in zip(model.parameter_names, setup.Gamma)])
    kind = "joint angles (rad)" if setup.trajectory_kind == 1 else \
        "joint angles (rad) of the arm resting at the move's end point"
    layout.add("START", [Variable(f"reference.start.{j}", "fixed", RAD,
                                  f"the move's start: {kind}; the arm starts there at rest",
                                  float(v))
                         for j, v in zip(model.joint_names, scenario.trajectory.start)])
    layout.add("END", [Variable(f"reference.end.{j}", "fixed", RAD, f"the move's end: {kind}",
                                float(v)) for j, v in zip(model.joint_names, scenario.trajectory.end)])
    layout.add("MOVE_TIME", [Variable("reference.move_time", "fixed", S,
                                      "the duration of one move", float(setup.move_time),
                                      minimum=0.0)])
    layout.add("REST_TIME", [Variable("reference.rest_time", "fixed", S,
                                      "the rest between reversals", float(setup.rest_time),
                                      minimum=0.0)])
    _plant_outputs(layout, model, arm)
    layout.add("POSE_D", _pose_variables(model, "tip_desired", "output", "the desired pose"))
    layout.add("TAU", [Variable(f"tau.{j}", "output", N * M,
                                f"the controller's torque at joint {j} over the control period "
                                "from this time") for j in model.joint_names])
    if adaptive:
        layout.add("ALPHA", [Variable(f"estimate.{p}", "output", parameter_unit(p),
                                      f"the adaptive law's estimate of {p}")
                             for p in model.parameter_names])
    return layout
