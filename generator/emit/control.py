"""The data-only context of the controller templates: the model's ArmData (task rows, K_ee and
D_ee, the inverse-kinematics geometry, the strain-gauge fits) and the controller's tuned defaults,
formatted for C and Python."""
from __future__ import annotations

import textwrap

from ..model.arm_data import (GAUGE_POLYNOMIAL_POWERS, GAUGES_PER_BEAM, SPATIAL_FAMILIES,
                              TWIST_POLYNOMIAL_POWERS)
from ..shapers import MAX_IMPULSES
from .api import task_all, work_context
from .printer import RealType

# what a spatial beam's gauges of each family read, in the emitted comments
FAMILY_READINGS = {"y": "v''", "z": "w''", "t": "phi'"}

IK_MACROS = {"angle": "FLEXARM_IK_ANGLE", "planar2": "FLEXARM_IK_PLANAR2",
             "planar3": "FLEXARM_IK_PLANAR3", "newton": "FLEXARM_IK_NEWTON"}


def _c_list(values, real: RealType) -> str:
    return ", ".join(real.literal(v) for v in values)


def _py_list(values) -> str:
    return ", ".join(repr(float(v)) for v in values)


def control_context(arm, real: RealType, defaults=None) -> dict:
    """The controller templates' context; `defaults` (ControllerDefaults) only where the
    controller is emitted."""
    task, ik = arm.task, arm.ik
    K_ee = [v for row in arm.K_ee for v in row]
    D_ee = [v for row in arm.D_ee for v in row]
    beams = []
    for b in arm.gauges:
        beams.append({"name": b.name, "positions_text": ", ".join(f"{v:.6g}" for v in b.positions),
                      "fit": [_c_list(row, real) for row in b.fit],
                      "py_fit": [_py_list(row) for row in b.fit],
                      "positions": _c_list(b.positions, real), "py_positions": _py_list(b.positions)})
        if not arm.planar:
            present = [f in b.families for f in SPATIAL_FAMILIES]
            beams[-1].update({
                "readings": len(b.families), "twist_fit": _c_list(b.twist_fit, real),
                "py_twist_fit": _py_list(b.twist_fit),
                "families": ", ".join(str(int(x)) for x in present),
                "py_families": ", ".join(str(bool(x)) for x in present),
                "readings_text": ", ".join(FAMILY_READINGS[f] for f in b.families)})
    zero_row = ", ".join([real.literal(0.0)] * GAUGES_PER_BEAM)
    context = {
        "nt": len(task.rows), "task_rows": ", ".join(map(str, task.rows)),
        "task_text": ", ".join(task.names),
        "ne1": max(arm.ne, 1), "nj3": arm.trajectory_size, "shaper_max": MAX_IMPULSES, "gauges": GAUGES_PER_BEAM,
        "nv": arm.task_dimension, "npose": arm.pose_size, "spatial": not arm.planar,
        "task_coordinates": "(x, y, phi)" if arm.planar else "(x, y, z, rx, ry, rz)",
        "gauge_polynomial": " + ".join(f"c{p} x^{p}" for p in GAUGE_POLYNOMIAL_POWERS),
        "twist_polynomial": " + ".join(f"b{p} x{'^' + str(p) if p > 1 else ''}"
                                       for p in TWIST_POLYNOMIAL_POWERS),
        "ik_macro": IK_MACROS[ik.kind], "ik_kind": ik.kind, "ik_text": ik.description,
        "ik_planar": [(name, real.literal(v)) for name, v in ik.planar_values().items()],
        "py_ik_planar": [(name, repr(float(v))) for name, v in ik.planar_values().items()],
        "K_ee": _c_list(K_ee, real), "D_ee": _c_list(D_ee, real),
        "py_K_ee": _py_list(K_ee), "py_D_ee": _py_list(D_ee),
        "beams": beams, "gauge_zero_row": zero_row, "single": real.name == "float",
        "runtime_elastic": arm.runtime_elastic, "gravity": arm.gravity,
        "work_structs": work_context(arm.name, real, arm), "task_all": task_all(arm),
    }
    if defaults is not None:
        d = defaults
        context["defaults"] = {
            "Kp": _c_list(d.Kp, real), "Kd": _c_list(d.Kd, real), "Lambda": _c_list(d.Lambda, real),
            "Kn": _c_list(d.Kn, real), "mu": real.literal(d.mu), "dt": real.literal(d.dt),
            "py_Kp": _py_list(d.Kp), "py_Kd": _py_list(d.Kd), "py_Lambda": _py_list(d.Lambda),
            "py_Kn": _py_list(d.Kn), "py_mu": repr(float(d.mu)), "py_dt": repr(float(d.dt)),
            "provenance": [w for line in d.provenance for w in textwrap.wrap(line, 93)],
            "certified": d.certified}
    return context

