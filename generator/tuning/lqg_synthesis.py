"""Choosing the lqg law's weights for an arm (`flexarm tune --law lqg`), as synthesis.py chooses
the paper's gains:

1. Candidates: schedules of ENTRIES entries along the motion x the bandwidths BANDWIDTHS (rad/s)
   x the elastic weights ELASTIC_WEIGHTS (lqg.design; effort 1): a heavier elastic weight damps
   the modes harder and holds over a wider joint box, more slowly. Where the spec gives `torque_limit`s, a
   candidate whose feedback asks a joint for more than its limit at a tip error of
   ERROR_FOR_LIMIT (synthesis.py's rule) is left out.
2. Screen: each on the table of poses x payloads (certificate.Grid); its worst decay there.
3. Choose: among those within DECAY_SLACK of the fastest (90 %), the fewest entries, then the
   lightest elastic weight, then the lowest bandwidth (the gentlest law that decays about as
   fast). The chosen one's worst case is searched
   over the whole region (search.py); where it fails there, that point joins the table and the
   choice is made again (synthesis.SEARCH_ROUNDS at most).
"""
from __future__ import annotations

import numpy as np

from . import lqg, motion, search, shaping
from .certificate import Gains, Grid, Linearisation
from .search import payload_scales
from .synthesis import ERROR_FOR_LIMIT, SEARCH_ROUNDS, NoCertifiedGains, Tuned

BANDWIDTHS = (2.0, 5.0, 10.0, 20.0, 50.0)
ENTRIES = (1, 3, 5)
ELASTIC_WEIGHTS = (1.0, 10.0)
DECAY_SLACK = 0.9


def within_torque_limits(spec, model, design: lqg.LqgDesign) -> bool:
    """No joint asked for more than its limit by a tip error of ERROR_FOR_LIMIT in any task row
    (through the least-norm deviation of the coordinates that makes it), at every entry."""
    limits = np.array([j.torque_limit or np.inf for j in spec.joints])
    if not np.any(np.isfinite(limits)):
        return True
    rows, n = list(model.task.rows), model.n
    num = model.numeric()
    for theta, K in zip(design.poses, design.K):
        Jt, Je = num.jacobians(lqg.equilibrium(model, theta))
        deviation = np.linalg.pinv(np.hstack([Jt[rows], Je[rows]])) * ERROR_FOR_LIMIT   # n x nt
        torque = np.abs(K[:, :n] @ deviation).max(axis=1)
        if np.any(torque > limits):
            return False
    return True


def tune_lqg(spec, model, sample_rate, payload_range, trajectory=None, progress=None, sensing=None,
             region="box", margin=motion.WORKSPACE_MARGIN, shaper="none") -> Tuned:
    """The weights of the module docstring, certified over `region` of `trajectory` (default: the
    arm's default motion) at `sample_rate` Hz with `sensing` (None: ideal)."""
    trajectory = trajectory or motion.default_trajectory(model)
    lin = Linearisation(spec, model, sample_rate, "lqg", sensing)
    claimed = search.region_of(model, trajectory, payload_range, region, margin)
    grid = Grid(spec, model, sample_rate, search.screening_poses(model, claimed),
                payload_scales(payload_range), "lqg", linearisation=lin)
    path = motion.joint_path(model, trajectory)
    candidates, refused = [], []
    for entries in ENTRIES:
        for elastic_weight in ELASTIC_WEIGHTS:
            for bandwidth in BANDWIDTHS:
                weights = lqg.LqgWeights(bandwidth, elastic_weight, 1.0, entries)
                try:
                    design = lqg.design(model, path, sample_rate, sensing, weights)
                except lqg.LqgError as exc:
                    refused.append(str(exc))
                    continue
                if within_torque_limits(spec, model, design):
                    candidates.append(Gains.of_lqg(design))
    if progress:
        progress(f"designed {len(candidates)} lqg schedules")
    chosen, cert = [], None
    for _ in range(SEARCH_ROUNDS):
        screened = [(grid.certify(g), g) for g in candidates]
        certified = [(c, g) for c, g in screened if c.certified]
        if not certified:
            break
        fastest = max(c.decay_rate for c, _ in certified)
        # the first within the slack, in the order fewest entries, lightest elastic weight,
        # lowest bandwidth
        g = next(g for c, g in certified if c.decay_rate >= DECAY_SLACK * fastest)
        if any(g is other for other in chosen):
            break
        chosen.append(g)
        cert = search.worst_case(lin, g, claimed)
        if progress:
            progress(f"searched the worst case of the chosen lqg schedule: "
                     f"{cert.method['evaluations']} evaluations, largest spectral radius "
                     f"{cert.max_spectral_radius:.6f}")
        if cert.certified:
            design = shaping.design_for_loop(lin, g, cert, shaper) if shaper != "none" else None
            w = g.lqg.weights
            return Tuned(g, w.bandwidth, None, max(BANDWIDTHS),
                         "the largest of the lqg candidates' bandwidths", cert, float(sample_rate),
                         tuple(payload_range), trajectory, None, len(candidates), fastest, design)
        grid.add(*cert.worst)
    why = (f"the chosen schedules were unstable somewhere in {claimed.words()} (the last at "
           f"theta = ({', '.join(f'{v:.3g}' for v in cert.worst[0])}) rad, payload "
           f"x{cert.worst[1]:g}, spectral radius {cert.max_spectral_radius:.6f})"
           if cert is not None else "no schedule of the search certifies on the table of poses")
    extra = f"; {len(refused)} designs failed ({refused[0]})" if refused else ""
    raise NoCertifiedGains(f"lqg on {model.name} at {sample_rate:g} Hz: {why}{extra}: try a higher "
                           "--sample-rate, a narrower --payload-range or --region path")
