"""The corresponding rigid robot's parameters (docs/physics.md) and its base parameters.

The rigid joint-space model is linear in alpha = per joint i: link{i}.m, link{i}.mx, link{i}.my,
link{i}.Izz (about joint i's frame) and rotor{i}.I. Not all of them are identifiable: the base
(minimal) set is found numerically from the regressor sampled at random states, the standard
approach of Gautier (1990): keep a column when it is independent of those kept before it, in a
preference order that folds masses and rotors into inertias as the textbook regrouping does, and
express every other column through the kept ones, so that Y alpha = Y_b (base_map alpha).
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from .lumping import rigid_links, rigid_links3

LINK_FIELDS = ("m", "mx", "my", "Izz")
# a spatial chain's link parameters: Pinocchio's order of dynamic parameters (docs/physics.md)
SPATIAL_LINK_FIELDS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
# rotors fold into inertias, masses into first moments and inertias
BASE_PREFERENCE = ("Izz", "Iyy", "Ixx", "Ixy", "Ixz", "Iyz", "mx", "my", "mz", "I", "m")
INDEPENDENCE_TOLERANCE = 1e-8                    # relative residual for "independent column"
COEFFICIENT_ZERO = 1e-10


def parameter_names(nj: int, planar: bool = True) -> list:
    fields = LINK_FIELDS if planar else SPATIAL_LINK_FIELDS
    names = []
    for i in range(1, nj + 1):
        names += [f"link{i}.{f}" for f in fields] + [f"rotor{i}.I"]
    return names


def parameter_values(spec) -> np.ndarray:
    values = []
    if spec.is_planar:
        _, links = rigid_links(spec)
        for link, joint in zip(links, spec.joints):
            values += [link.m, link.mx, link.my, link.Izz, joint.rotor_inertia]
    else:
        _, links = rigid_links3(spec)
        for link, joint in zip(links, spec.joints):
            (xx, xy, xz), (_, yy, yz), (_, _, zz) = link.inertia
            values += [link.m, *link.s, xx, xy, yy, xz, yz, zz, joint.rotor_inertia]
    return np.array(values, dtype=float)


def link_values(alpha, i: int, planar: bool) -> tuple:
    """Joint i's (0-based) slice of alpha: (m, mx, my, Izz, rotor) planar, else (m, (mx, my, mz),
    3 x 3 inertia rows, rotor)."""
    if planar:
        return tuple(alpha[5 * i + k] for k in range(5))
    a = [alpha[11 * i + k] for k in range(11)]
    m, mx, my, mz, xx, xy, yy, xz, yz, zz, rotor = a
    return m, (mx, my, mz), ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz)), rotor


@dataclass(frozen=True)
class BaseParameters:
    """beta = base_map @ alpha; the base regressor is Y[:, columns]."""
    columns: tuple        # indices into alpha of the kept parameters
    names: tuple          # the kept parameters' names
    expressions: tuple    # each beta_k written out in terms of alpha
    base_map: np.ndarray  # nb x np


def base_parameters(names, regressor_samples: np.ndarray) -> BaseParameters:
    """regressor_samples: the stacked Y of many random states, (rows x np)."""
    W = np.asarray(regressor_samples, dtype=float)
    norms = np.linalg.norm(W, axis=0)
    scale = norms.max() if norms.size and norms.max() > 0 else 1.0

    def rank_of(name):
        owner, field = name.split(".")
        return (int(re.search(r"\d+", owner).group()), BASE_PREFERENCE.index(field))

    order = sorted(range(len(names)), key=lambda k: rank_of(names[k]))
    kept, basis = [], np.zeros((W.shape[0], 0))
    for k in order:
        col = W[:, k]
        if norms[k] <= INDEPENDENCE_TOLERANCE * scale:
            continue
        residual = col - basis @ (basis.T @ col) if basis.shape[1] else col
        if np.linalg.norm(residual) > INDEPENDENCE_TOLERANCE * norms[k]:
            kept.append(k)
            basis = np.column_stack([basis, residual / np.linalg.norm(residual)])
    kept.sort()
    coefficients, *_ = np.linalg.lstsq(W[:, kept], W, rcond=None)
    coefficients[np.abs(coefficients) < COEFFICIENT_ZERO] = 0.0
    expressions = []
    for row in coefficients:
        terms = [(c, names[k]) for k, c in enumerate(row) if c != 0.0]
        expressions.append(" + ".join(n if abs(c - 1.0) < 1e-12 else f"{c:.6g}*{n}"
                                      for c, n in terms).replace("+ -", "- "))
    return BaseParameters(tuple(kept), tuple(names[k] for k in kept), tuple(expressions),
                          coefficients)
