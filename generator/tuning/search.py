"""The region a certificate claims, and the search for the worst case of a controller over it.

A region is the motion's joint path (PATH_POSES poses of motion.joint_path, the path between them
linear in joint space) and, unless narrowed to that path, the joint box it sweeps widened by a
margin on every side (motion.workspace_box, every joint), times a payload range (multiples of
the spec's payload mass, first moment and inertia). Poses where the task Jacobian is singular (the
controllers need J_t^-1) are no part of it.

The search (worst_case) looks for the largest spectral radius of the sampled closed loop
linearised at rest (certificate.py) over the whole region, not at a list of points:
1. the path at every PATH_STRIDE-th of its poses, at the payload range's ends and its middle,
   halved between neighbours whose radii differ by more than PATH_RESOLUTION until they do not
   (or the poses are adjacent);
2. in a box region: the box's corners (MAX_CORNERS random points of it beyond that), and
   RANDOM_POINTS random poses and payloads of it;
3. local maximisations (bounded Nelder-Mead, LOCAL_EVALUATIONS evaluations each) from the
   LOCAL_STARTS worst points found: along the path (its parameter and the payload's logarithm)
   after step 1, and in a box region over the box's joints and the payload after step 2.
The path's steps come first and are the same in both kinds of region, so that a box's search
covers its path's.
It reports the worst radius found with its pose and payload, and every number of evaluations:
a search, not a proof; tests/test_certificate_search.py checks it against independent random
draws of the same region.

The plant at any payload scale of the range is exact (plants.PayloadFamily: the payload enters
affinely), so the payload is searched as continuously as the poses.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from . import motion

REGION_KINDS = ("box", "path")
PATH_POSES = 65           # poses of the path the search moves along (linear in between)
PATH_STRIDE = 4           # the first scan: every 4th of them (17 poses)
PATH_RESOLUTION = 1e-4    # neighbours' radii closer than this end the path's refinement
MAX_CORNERS = 16          # beyond this, random points of the box instead of its corners
RANDOM_POINTS = 24
LOCAL_STARTS = 4
LOCAL_EVALUATIONS = 40


@dataclass(frozen=True, eq=False)
class Region:
    """What a certificate claims: the path, the box and the payload range."""
    kind: str                   # "box" or "path"
    path: tuple                 # PATH_POSES joint poses, np arrays
    lo: np.ndarray              # the box's corners, every joint
    hi: np.ndarray
    payload_range: tuple        # (lo, hi) multiples of the spec's payload
    margin: float               # rad, the box beyond the path's joint range
    trajectory_kind: str
    joint_names: tuple

    def as_dict(self) -> dict:
        out = {"kind": self.kind, "path": {"trajectory": self.trajectory_kind,
                                            "poses": len(self.path)},
               "payload_range": [float(v) for v in self.payload_range], "words": self.words()}
        if self.kind == "box":
            out["joint_box"] = {"lo_rad": [float(v) for v in self.lo],
                                "hi_rad": [float(v) for v in self.hi],
                                "margin_rad": float(self.margin),
                                "free_joints": list(range(len(self.lo)))}
        return out

    def words(self) -> str:
        """The region in words (the reports' and the tuned scenario's header's)."""
        path = f"the motion's path ({self.trajectory_kind.replace('_', ' ')}, {len(self.path)} poses)"
        payload = f"payloads x{self.payload_range[0]:g} to x{self.payload_range[1]:g}"
        if self.kind == "path":
            return f"{path} x {payload}"
        ranges = ", ".join(f"{name} in [{lo:.3g}, {hi:.3g}]"
                           for name, lo, hi in zip(self.joint_names, self.lo, self.hi))
        return f"{path} and its joint box widened by {self.margin:g} rad ({ranges} rad) x {payload}"


def region_of(model, trajectory, payload_range, kind="box", margin=motion.WORKSPACE_MARGIN) -> Region:
    """The Region of a motion (module docstring)."""
    if kind not in REGION_KINDS:
        raise ValueError(f"region kind {kind!r}: expected one of {', '.join(REGION_KINDS)}")
    path = tuple(np.asarray(p, float) for p in motion.joint_path(model, trajectory, PATH_POSES))
    lo, hi = motion.workspace_box(model, trajectory, margin, path)
    return Region(kind, path, lo, hi, tuple(float(v) for v in payload_range),
                  float(margin), trajectory.kind, tuple(j.name for j in model.spec.joints))


SCREENING_STRIDE = 8      # the screening table's path: every 8th pose of the search's (9 poses)


def screening_poses(model, region: Region) -> list:
    """The poses of a synthesis' screening table (certificate.Grid): the path at every
    SCREENING_STRIDE-th pose and, in a box region, the box's corners; the regular ones."""
    path = list(region.path[::SCREENING_STRIDE])
    if len(region.path) % SCREENING_STRIDE != 1:
        path.append(region.path[-1])
    corners = _corners(region, np.random.default_rng(0)) if region.kind == "box" else []
    return [p for p in path + corners if motion.regular(model, p)]


@dataclass
class Evaluation:
    theta: np.ndarray
    payload_scale: float
    radius: float
    stage: str                   # "path", "corner", "random" or "local"


@dataclass
class SearchResult:
    """What worst_case found: every evaluation, and the counts by stage."""
    evaluations: list = field(default_factory=list)
    singular: int = 0            # poses drawn that were singular, left out
    local_starts: int = 0        # Nelder-Mead runs
    stopped_unstable: bool = False   # the search stopped at the first radius >= stop_at

    @property
    def worst(self) -> Evaluation:
        # the first of the largest (ties go to the search's order)
        return max(self.evaluations, key=lambda e: e.radius)

    def counts(self) -> dict:
        out = {}
        for e in self.evaluations:
            out[e.stage] = out.get(e.stage, 0) + 1
        return out


class _Stop(Exception):
    """A radius at or above the search's stop_at: the rest cannot change its verdict."""


def payload_scales(payload_range) -> list:
    """The payload scales of a scan (the path's, the corners', a synthesis' table): the range's
    ends and its nominal 1 (its geometric middle where 1 is outside it)."""
    lo, hi = payload_range
    return sorted({lo, 1.0, hi}) if lo <= 1.0 <= hi else sorted({lo, math.sqrt(lo * hi), hi})


def worst_case(lin, gains, region: Region, stop_at=None, seed=0):
    """The Certificate of `gains` over `region` by the search of the module docstring, on the
    Linearisation `lin`; stop_at: end the search at the first radius at or above it (a synthesis
    that only wants to know that a candidate fails)."""
    from .certificate import Certificate, CertificateError, marginal_count, spectral_radius
    rng = np.random.default_rng(seed)
    model = lin.model
    scales = payload_scales(region.payload_range)
    found = SearchResult()
    regular = {}

    def evaluate(theta, scale, stage):
        key = tuple(np.round(theta, 12))
        if key not in regular:
            regular[key] = motion.regular(model, theta)
        if not regular[key]:
            found.singular += 1
            return None
        rho = spectral_radius(lin.point(theta, scale), gains)
        found.evaluations.append(Evaluation(np.array(theta, float), float(scale), rho, stage))
        if stop_at is not None and rho >= stop_at:
            raise _Stop
        return rho

    table = {}                       # path index -> radii at scales
    try:
        _scan_path(region, scales, evaluate, table)
        _maximise(_Coordinates(region, "path"), found, evaluate)
        if region.kind == "box":   # the path's evaluations first: a box's search covers its path's
            for theta in _corners(region, rng):
                table[("corner", len(table))] = (theta, [evaluate(theta, s, "corner") for s in scales])
            for _ in range(RANDOM_POINTS):
                evaluate(_random_pose(region, rng), _random_scale(region, rng), "random")
            _maximise(_Coordinates(region, "box"), found, evaluate)
    except _Stop:
        found.stopped_unstable = True
    rows = [(v[0], v[1]) if isinstance(k, tuple) else (region.path[k], v)
            for k, v in sorted(table.items(), key=lambda kv: _order(kv[0]))]
    rows = [(theta, radii) for theta, radii in rows if None not in radii]
    if not found.evaluations:
        raise CertificateError(f"no pose of {region.words()} is regular: every one is a kinematic "
                               "singularity of the task, where the controllers cannot run")
    point = lin.point(found.evaluations[0].theta, 1.0)    # a regular pose: the marginal modes
    worst = found.worst
    return Certificate([list(r) for _, r in rows], [list(map(float, t)) for t, _ in rows], scales,
                       lin.sample_rate, marginal_count(point, gains),
                       bool(point.self_motion and not np.any(gains.Kn)),
                       beyond_table=(list(map(float, worst.theta)), worst.payload_scale, worst.radius)
                       if worst is not None else None,
                       region=region, method=_method(found, region))


def _order(key):
    return (1, key[1]) if isinstance(key, tuple) else (0, key)


def _scan_path(region, scales, evaluate, table):
    """Step 1 of the module docstring: the coarse path, then halvings where neighbours differ."""
    last = len(region.path) - 1
    indices = sorted(set(range(0, last + 1, PATH_STRIDE)) | {last})
    for i in indices:
        table[i] = [evaluate(region.path[i], s, "path") for s in scales]
    while True:
        new = [(a + b) // 2 for a, b in zip(indices, indices[1:])
               if b - a > 1 and _differ(table[a], table[b])]
        if not new:
            return
        for i in new:
            table[i] = [evaluate(region.path[i], s, "path") for s in scales]
        indices = sorted(indices + new)


def _differ(a, b) -> bool:
    return any(x is None or y is None or abs(x - y) > PATH_RESOLUTION for x, y in zip(a, b))


def _corners(region, rng) -> list:
    if 2 ** len(region.lo) > MAX_CORNERS:
        return [_random_pose(region, rng) for _ in range(MAX_CORNERS)]
    # a joint of zero range (margin 0, not moved) has one end: each corner once
    corners = dict.fromkeys(itertools.product(*zip(region.lo, region.hi)))
    return [np.array(corner) for corner in corners]


def _random_pose(region, rng):
    return rng.uniform(region.lo, region.hi)


def _random_scale(region, rng) -> float:
    lo, hi = region.payload_range
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi)))) if hi > lo else lo


class _Coordinates:
    """A region's coordinates in the unit cube: the joints' (kind "box") or the path's
    parameter (kind "path"), then the payload scale's logarithm."""

    def __init__(self, region, kind):
        self.region, self.kind = region, kind
        lo, hi = region.payload_range
        self.log_lo, self.log_span = math.log(lo), math.log(hi) - math.log(lo)

    @property
    def dimension(self) -> int:
        return (len(self.region.lo) if self.kind == "box" else 1) + (1 if self.log_span > 0 else 0)

    def point(self, u):
        u = np.clip(np.asarray(u, float), 0.0, 1.0)
        r = self.region
        if self.kind == "box":
            nj = len(r.lo)
            theta, rest = r.lo + u[:nj] * (r.hi - r.lo), u[nj:]
        else:
            x = u[0] * (len(r.path) - 1)
            k = min(int(x), len(r.path) - 2)
            theta = r.path[k] + (x - k) * (r.path[k + 1] - r.path[k])
            rest = u[1:]
        scale = math.exp(self.log_lo + rest[0] * self.log_span) if len(rest) else r.payload_range[0]
        return theta, scale

    def of(self, theta, scale):
        r = self.region
        if self.kind == "box":
            span = np.where(r.hi > r.lo, r.hi - r.lo, 1.0)
            u = list((theta - r.lo) / span)
        else:   # the nearest path pose's parameter
            k = int(np.argmin([np.linalg.norm(theta - p) for p in r.path]))
            u = [k / (len(r.path) - 1)]
        if self.log_span > 0:
            u.append((math.log(scale) - self.log_lo) / self.log_span)
        return np.clip(np.array(u, float), 0.0, 1.0)


def _maximise(coords, found, evaluate):
    """Bounded Nelder-Mead in `coords` from the LOCAL_STARTS worst points found so far."""
    from scipy.optimize import minimize
    d = coords.dimension
    if d == 0 or not found.evaluations:
        return
    starts, seen = [], set()
    for e in sorted(found.evaluations, key=lambda e: -e.radius):
        key = tuple(np.round(coords.of(e.theta, e.payload_scale), 6))
        if key not in seen:
            seen.add(key)
            starts.append(coords.of(e.theta, e.payload_scale))
        if len(starts) == LOCAL_STARTS:
            break

    def objective(u):
        theta, scale = coords.point(u)
        rho = evaluate(theta, scale, "local")
        return 0.0 if rho is None else -rho

    for u0 in starts:
        found.local_starts += 1
        simplex = [u0] + [np.clip(u0 + np.where(np.arange(d) == i, 0.1 if u0[i] < 0.5 else -0.1, 0.0), 0, 1)
                          for i in range(d)]
        minimize(objective, u0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * d,
                 options={"maxfev": LOCAL_EVALUATIONS, "initial_simplex": np.array(simplex),
                          "xatol": 1e-4, "fatol": 1e-9})


def _method(found: SearchResult, region: Region) -> dict:
    counts = found.counts()
    out = {"kind": "worst-case search", "path_resolution": PATH_RESOLUTION,
           "path_evaluations": counts.get("path", 0), "corner_evaluations": counts.get("corner", 0),
           "random_evaluations": counts.get("random", 0), "local_starts": found.local_starts,
           "local_evaluations": counts.get("local", 0), "evaluations": len(found.evaluations),
           "singular_poses_left_out": found.singular, "complete": not found.stopped_unstable}
    out["words"] = method_words(out, region)
    return out


def method_words(method: dict, region: Region) -> str:
    parts = [f"{method['path_evaluations']} along the path (halved until neighbours differ by "
             f"< {method['path_resolution']:g})"]
    if region.kind == "box":
        parts.append(f"{method['corner_evaluations']} at the box's corners, "
                     f"{method['random_evaluations']} at random points")
    if method["local_starts"]:
        parts.append(f"{method['local_evaluations']} of {method['local_starts']} Nelder-Mead "
                     "maximisations from the worst points" + (" (along the path, then in the box)"
                                                              if region.kind == "box" else ""))
    words = f"{method['evaluations']} evaluations: " + ", ".join(parts)
    if method["singular_poses_left_out"]:
        words += f"; {method['singular_poses_left_out']} singular poses left out"
    if not method["complete"]:
        words += "; stopped at the first unstable point (the region is not certified)"
    return words
