"""The data-only context of the controller templates: the task, the inverse-kinematics geometry,
the estimator's constant blocks and the strain-gauge reconstruction matrices."""
from __future__ import annotations

import math

import numpy as np

from .printer import RealType

from ..lower.sensing import GAUGES_PER_BEAM, POLYNOMIAL_POWERS, gauge_positions, tip_from_curvature
from ..lower.task import task_rows

TASK_NAMES = ("x", "y", "phi")
REACH_SLACK = 1e-9           # |cos| of the 2R triangle allowed above 1 by rounding


def _ik_geometry(ks, real: RealType):
    c = ks.constants
    bx, by = c["base_reach"]
    reaches = [np.array(r, dtype=float) for r in c["link_reaches"]]
    ee = np.array(c["ee_offset"], dtype=float)
    nj = ks.nj
    if nj == 1:
        return {"kind": "angle"}, "phi = theta_1"
    if nj > 3:
        return {"kind": "newton"}, "damped least squares from the warm start (redundant arm)"
    d1 = reaches[0]
    d2 = reaches[1] + (ee if nj == 2 else 0.0)
    d3 = reaches[2] + ee if nj == 3 else np.zeros(2)
    l1, l2 = float(np.hypot(*d1)), float(np.hypot(*d2))
    if l1 == 0.0 or l2 == 0.0:
        return {"kind": "newton"}, "damped least squares from the warm start (a zero-length link)"
    values = {"bx": bx, "by": by, "d1x": d1[0], "d1y": d1[1], "d2x": d2[0], "d2y": d2[1],
              "d3x": d3[0], "d3y": d3[1], "l1sq": l1 * l1, "l2sq": l2 * l2, "two_l1l2": 2 * l1 * l2,
              "a1": math.atan2(d1[1], d1[0]), "a2": math.atan2(d2[1], d2[0]),
              "reach_slack_hi": 1.0 + REACH_SLACK, "reach_slack_lo": -1.0 - REACH_SLACK}
    ik = {"kind": "planar3" if nj == 3 else "planar2"}
    for key, value in values.items():
        ik[key] = real.literal(value)
        ik["py_" + key] = repr(float(value))
    text = "closed form: wrist point, then the 2R triangle" if nj == 3 else "closed form (2R)"
    return ik, text


def control_context(ks, real: RealType) -> dict:
    nj, ne = ks.nj, ks.ne
    rows = task_rows(nj)
    ik, ik_text = _ik_geometry(ks, real)
    K = np.array(ks.constants["K"])[nj:, nj:]
    D = np.array(ks.constants["D"])[nj:, nj:]
    beams, gauge_rows, py_positions = [], [], []
    for name, length in zip(ks.beam_names, ks.constants["beam_lengths"]):
        x, G = gauge_positions(length), tip_from_curvature(length)
        terms = [[f"{real.literal(G[r, i])} * curvature[{i}]" for i in range(len(x))] for r in (0, 1)]
        py_terms = [[f"{G[r, i]!r} * c[{i}]" for i in range(len(x))] for r in (0, 1)]
        beams.append({"name": name, "positions_text": ", ".join(f"{v:.6g}" for v in x),
                      "row0": " + ".join(terms[0]), "row1": " + ".join(terms[1]),
                      "py_row0": " + ".join(py_terms[0]), "py_row1": " + ".join(py_terms[1])})
        gauge_rows.append(", ".join(real.literal(v) for v in x))
        py_positions += [repr(float(v)) for v in x]
    if not beams:
        gauge_rows = [", ".join([real.literal(0.0)] * GAUGES_PER_BEAM)]
        py_positions = ["0.0"] * GAUGES_PER_BEAM
    single = real.name == "float"
    return {
        "nt": len(rows), "task_rows": ", ".join(map(str, rows)),
        "task_text": ", ".join(TASK_NAMES[r] for r in rows),
        "redundant": nj > len(rows), "ne1": max(ne, 1), "nj3": max(nj, 3),
        "gauges": GAUGES_PER_BEAM,
        "gauge_polynomial": " + ".join(f"c{p} x^{p}" for p in POLYNOMIAL_POWERS),
        "ik": ik, "ik_text": ik_text,
        "K_ee": ", ".join(real.literal(v) for v in K.ravel()) or real.literal(0.0),
        "D_ee": ", ".join(real.literal(v) for v in D.ravel()) or real.literal(0.0),
        "py_K_ee": ", ".join(repr(float(v)) for v in K.ravel()),
        "py_D_ee": ", ".join(repr(float(v)) for v in D.ravel()),
        "gauge_rows": gauge_rows, "py_gauge_positions": ", ".join(py_positions),
        "beams": beams, "single": single, "one": real.literal(1.0),
        "default_dt": real.literal(0.005),
        "default_ik_tolerance": real.literal(1e-5 if single else 1e-10),
        "default_ik_damping": real.literal(1e-6),
        "default_rcond": real.literal(1e-4 if single else 1e-6),
        "py_default_dt": "0.005", "py_default_ik_tolerance": "1e-10",
        "py_default_ik_damping": "1e-06", "py_default_rcond": "1e-06",
    }
