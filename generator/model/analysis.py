"""Numbers that describe an arm: beam and arm natural frequencies, and the payload-dominance
residual of the paper's section 3 (the node condition M_tt J_t^-1 J_e = M_te)."""
from __future__ import annotations

import math

import numpy as np

from ..errors import FlexarmError
from ..reproducible import MP, generalized_eigenvalues, matrix

from .shapes import exact_tip_loaded_frequencies, loaded_frequencies, tip_loaded_frequencies
from .spatial_beam import exact_torsion_frequencies

TWO_PI = 2.0 * np.pi
SINGULAR_CONDITION = 1e10  # cond(J_theta) beyond which a pose counts as kinematically singular


def beam_frequencies(model) -> list:
    """Per beam (per family of a spatial beam): the clamped, tip-loaded natural frequencies (Hz)
    in its own assumed-mode basis (tip load as in the clamped_mass definition), and the exact
    ones from the frequency equation."""
    if not model.planar:
        return [entry for beam in model.spec.beams for entry in _spatial_beam_frequencies(model, beam)]
    out = []
    for beam in model.spec.beams:
        load = model.tip_loads[beam.name]
        bi = model.integrals[beam.name]
        own = tip_loaded_frequencies(bi, load.m, load.Izz)
        exact = exact_tip_loaded_frequencies(beam.modes, beam.length, beam.mass, beam.flexible.EI,
                                             load.m, load.Izz)
        out.append({"name": beam.name, "shape": beam.flexible.shape, "modes": beam.modes,
                    "tip_mass": load.m, "tip_inertia": load.Izz,
                    "frequencies_hz": list(own / TWO_PI), "exact_hz": list(exact / TWO_PI)})
    return out


FAMILY_WORDS = {"y": "bending y", "z": "bending z", "t": "torsion"}


def _spatial_beam_frequencies(model, beam) -> list:
    """One entry per family: bending along y loaded by the outboard inertia about the tip's z,
    along z by the one about y, torsion by the one about x (docs/physics.md)."""
    bi, load = model.integrals[beam.name], model.tip_loads[beam.name]
    inertia = np.array(load.inertia)
    families = {"y": (bi.M_yy, bi.K_y, bi.psi_y_tip, bi.slope_y_tip, inertia[2, 2]),
                "z": (bi.M_zz, bi.K_z, bi.psi_z_tip, bi.slope_z_tip, inertia[1, 1])}
    out = []
    for family, stiffness, modes, shape in beam.families:
        if family == "t":
            tip_inertia = inertia[0, 0]
            own = loaded_frequencies(bi.M_tt, bi.K_t, (tip_inertia, bi.chi_tip))
            exact = exact_torsion_frequencies(modes, beam.length, stiffness,
                                              beam.torsion.polar_inertia, tip_inertia)
        else:
            M, K, psi, slope, tip_inertia = families[family]
            own = loaded_frequencies(M, K, (load.m, psi), (tip_inertia, slope))
            exact = exact_tip_loaded_frequencies(modes, beam.length, beam.mass, stiffness, load.m,
                                                 tip_inertia)
        out.append({"name": beam.name, "family": FAMILY_WORDS[family], "shape": shape,
                    "modes": modes, "tip_mass": load.m, "tip_inertia": float(tip_inertia),
                    "frequencies_hz": list(own / TWO_PI),
                    "exact_hz": list(exact / TWO_PI)})
    return out


def arm_frequencies(model, theta) -> dict:
    """Undamped natural frequencies (Hz) of the arm linearised at q = (theta, 0): with the joints
    locked (K_ee, M_ee) and with the joints free (K_ee on the Schur complement
    M_ee - M_et M_tt^-1 M_te; the nj rigid-body modes at zero frequency are left out). In MP
    from the model's M(q) (flexarm.reproducible): they set the emitted example's plant steps
    and bound the tuned gains."""
    nj = model.nj
    if model.ne == 0:
        return {"joints_locked": [], "joints_free": []}
    q = np.concatenate([theta, np.zeros(model.ne)])
    M = model.numeric().mass_matrix(q)
    K = model.K[nj:, nj:]
    if not np.all(np.isfinite(M)):
        raise np.linalg.LinAlgError("arm_frequencies: the mass matrix is not finite")
    Mm = matrix(M)
    Mtt, Mte, Mee = Mm[:nj, :nj], Mm[:nj, nj:], Mm[nj:, nj:]
    try:
        schur = Mee - Mte.T * MP.inverse(Mtt) * Mte
    except ZeroDivisionError:
        raise np.linalg.LinAlgError("arm_frequencies: the joints' mass matrix is singular") from None
    locked = generalized_eigenvalues(K, Mee, "arm_frequencies")
    free = generalized_eigenvalues(K, schur, "arm_frequencies")
    return {"joints_locked": [math.sqrt(max(v, 0.0)) / TWO_PI for v in locked],
            "joints_free": [math.sqrt(max(v, 0.0)) / TWO_PI for v in free]}


def payload_dominance(model, theta):
    """||M_tt J_t^-1 J_e - M_te||_F / ||M_te||_F at q = (theta, 0): zero when every mode has a
    node at the end effector (paper section 3). J_t^-1 is the pseudo-inverse when nj != 3.
    None for a rigid arm or at a singular pose."""
    if model.ne == 0:
        return None
    num = model.numeric()
    q = np.concatenate([theta, np.zeros(model.ne)])
    M = num.mass_matrix(q)
    Jt, Je = num.jacobians(q)
    nj = model.nj
    if not model.planar:          # a spatial arm's Jacobians have six rows: its task rows
        rows = list(model.task.rows)
        Jt, Je = Jt[rows], Je[rows]
    if np.linalg.cond(Jt) > SINGULAR_CONDITION:
        return None
    Mtt, Mte = M[:nj, :nj], M[:nj, nj:]
    Jinv = np.linalg.solve(Jt, Je) if Jt.shape == (nj, nj) else np.linalg.pinv(Jt) @ Je
    return float(np.linalg.norm(Mtt @ Jinv - Mte) / np.linalg.norm(Mte))


def rigid_jacobian_condition(model, theta) -> float:
    """Condition number of J_theta(theta, 0)'s controlled task rows: large near a kinematic
    singularity, infinite at one."""
    q = np.concatenate([theta, np.zeros(model.ne)])
    J = model.numeric().jacobians(q)[0][list(model.task.rows)]
    s = np.linalg.svd(J, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


def _wrap(angle):
    return (angle + math.pi) % (2 * math.pi) - math.pi


def pose_residual(target, pose) -> np.ndarray:
    """target - pose in task coordinates: (x, y, phi) with the angle modulo 2 pi, or a spatial
    arm's (x, y, z, rotation vector) with the orientation's part log(R_target R^T), the rotation
    whose rate is the Jacobian's omega."""
    target, pose = np.asarray(target, dtype=float), np.asarray(pose, dtype=float)
    residual = target - pose
    if len(target) == 3:
        residual[2] = _wrap(residual[2])
    else:
        residual[3:] = rotation_errors(target[3:], pose[3:])
    return residual


MAX_ROTATION = 1e6    # rad: a rotation vector beyond is none a log gives (a NaN fails it too)


def rotation_errors(a, b) -> np.ndarray:
    """log(R_a R_b^T) of rotation vectors a and b (one, or rows of them): the rotation that takes
    b's orientation to a's, in the base frame; NaN where either is not finite or beyond any
    angle a log gives (a diverged run's log)."""
    from scipy.spatial.transform import Rotation
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    rows_a, rows_b = np.atleast_2d(a), np.atleast_2d(b)
    with np.errstate(all="ignore"):
        finite = (np.linalg.norm(rows_a, axis=1) <= MAX_ROTATION) & \
            (np.linalg.norm(rows_b, axis=1) <= MAX_ROTATION)
    out = np.full(rows_a.shape, np.nan)
    if finite.any():
        out[finite] = (Rotation.from_rotvec(rows_a[finite])
                       * Rotation.from_rotvec(rows_b[finite]).inv()).as_rotvec()
    return out if a.ndim == 2 else out[0]


def central_difference(f, x0, step=1e-6):
    """The Jacobian of f at x0 by central differences of `step` in each coordinate."""
    columns = []
    for k in range(len(x0)):
        dx = np.zeros(len(x0))
        dx[k] = step
        columns.append((f(x0 + dx) - f(x0 - dx)) / (2 * step))
    return np.column_stack(columns)


def sampled_plant(model, q0, dt):
    """(Phi, Gamma, M): the arm linearised at rest at q0, M dqdd + D dqd + (K + dg/dq) dq = B dtau
    with B the joint columns, sampled with a zero-order hold of period dt, x = (q, qd):
    x' = Phi x + Gamma tau; and M = M(q0)."""
    from scipy.linalg import expm
    num, n, nj = model.numeric(), model.n, model.nj
    M = num.mass_matrix(q0)
    K = model.K.copy()
    if model.spec.has_gravity:
        K = K + central_difference(num.gravity, q0)
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(M, K), -np.linalg.solve(M, model.D)]])
    B = np.vstack([np.zeros((n, nj)), np.linalg.solve(M, np.eye(n)[:, :nj])])
    augmented = expm(np.block([[A, B], [np.zeros((nj, 2 * n + nj))]]) * dt)
    return augmented[:2 * n, :2 * n], augmented[:2 * n, 2 * n:], M


def resting_deflection(model, theta) -> np.ndarray:
    """The elastic coordinates of the arm at rest at joint angles theta, with the spec's values:
    q_e = -K_ee^-1 g_e(theta, 0), its links sagging under their weight (zero without gravity)."""
    nj = model.nj
    if not model.spec.has_gravity or not model.ne:
        return np.zeros(model.ne)
    g = model.numeric().gravity(np.concatenate([theta, np.zeros(model.ne)]))
    return -np.linalg.solve(model.K[nj:, nj:], g[nj:])


def task_segment(start, end):
    """The task quintic's path between two points of task coordinates, as the controllers move
    along it: (point(s) for s in [0, 1], the rate d point / ds). A planar segment is a line; a
    spatial one moves the position on a line and the orientation as R_0 exp(s w), w =
    log(R_0^T R_1), whose angular rate per unit s is R_0 w (not the line between the two rotation
    vectors, which near pi goes another way)."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    if len(start) == 3:
        return (lambda s: start + s * (end - start)), end - start
    from scipy.spatial.transform import Rotation
    R0 = Rotation.from_rotvec(start[3:])
    w = (R0.inv() * Rotation.from_rotvec(end[3:])).as_rotvec()
    rate = np.concatenate([end[:3] - start[:3], R0.apply(w)])

    def point(s):
        return np.concatenate([start[:3] + s * (end[:3] - start[:3]),
                               (R0 * Rotation.from_rotvec(s * w)).as_rotvec()])

    return point, rate


def beam_tips(model, x) -> dict:
    """Per beam, over the states x (rows (q, qd)): (its tip deflection in m: |v(L)| planar,
    sqrt(v(L)^2 + w(L)^2) spatial; its tip twist phi(L) in rad, or None where it does not twist)."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    out = {}
    for beam in model.spec.beams:
        q = x[:, list(model.beam_coords[beam.name])]
        integrals = model.integrals[beam.name]
        if model.planar:
            out[beam.name] = (np.abs(q @ integrals.psi_tip), None)
            continue
        ny, nz, nt = integrals.ny, integrals.nz, integrals.nt
        v = q[:, :ny] @ integrals.psi_y_tip
        w = q[:, ny:ny + nz] @ integrals.psi_z_tip if nz else 0.0
        out[beam.name] = (np.sqrt(v ** 2 + w ** 2), q[:, ny + nz:] @ integrals.chi_tip if nt else None)
    return out


def rigid_pose(num, target, theta, rows, tolerance=1e-12, iterations=30):
    """F_r^-1(target) on the controlled rows (target the full task coordinates, pose_residual) by
    Newton's least-squares steps from theta, the solution nearest it; None when the residual does
    not fall below 1e-6. tolerance 0 takes every iteration (to rounding)."""
    theta = np.asarray(theta, dtype=float)
    zeros = np.zeros(num.ne)
    for _ in range(iterations):
        q = np.concatenate([theta, zeros])
        residual = pose_residual(target, num.tip_pose(q))[rows]
        if not np.all(np.isfinite(residual)):
            return None
        if np.abs(residual).max() < tolerance:
            return theta
        try:
            theta = theta + np.linalg.lstsq(num.jacobians(q)[0][rows], residual, rcond=None)[0]
        except np.linalg.LinAlgError:
            return None
    return theta if np.abs(residual).max() < 1e-6 else None


SPIN_EQUILIBRIUM_TOLERANCE = 1e-12   # relative residual of the elastic equations at equilibrium
SPIN_GROWTH_TOLERANCE = 1e-9         # |Re lambda| / |lambda| below which a mode is neutral
SPIN_NEWTON_ITERATIONS = 50


def spin_frequencies(model, joint: int, rate: float, theta=None) -> dict:
    """The elastic modes about a steady spin: joint `joint` (0-based) turning at `rate` (rad/s), the
    other joints held at `theta` (default 0), the beams at their deflected equilibrium of the
    elastic equations h_e + K_ee q_e + g_e = 0 (Newton). Linearised about it,
        M_ee dq'' + (D_ee + G) dq' + K_eff dq = 0,  G = dh_e/dqd_e,  K_eff = d(h_e + K q + g)_e/dq_e,
    (the joints prescribed, as a hub driven at constant speed): the centrifugal stiffening and the
    spin softening enter K_eff, the Coriolis coupling G. Returns per mode its frequency (Hz), its
    growth rate (1/s, > 0 unstable), its state (neutral, decaying or growing) and the family (beam and y, z, t) carrying most of its kinetic
    energy; `stable` False when a mode grows (a divergence is a real pair +-sigma: both listed, at
    zero frequency)."""
    import casadi as ca
    sx, nj, ne = model.sx, model.nj, model.ne
    if ne == 0:
        return {"modes": [], "stable": True, "equilibrium": []}
    theta = np.zeros(nj) if theta is None else np.asarray(theta, dtype=float)
    K = ca.DM(model.K)
    residual = (sx.h + K @ sx.q + sx.g)[nj:]
    qe = sx.q[nj:]
    f = ca.Function("spin", [sx.q, sx.qd], [residual, ca.jacobian(residual, qe),
                                             ca.jacobian(residual, sx.qd[nj:]), sx.M[nj:, nj:]])
    qd = np.zeros(model.n)
    qd[joint] = rate
    q = np.concatenate([theta, np.zeros(ne)])
    scale = max(np.abs(model.K).max(), 1.0)
    for _ in range(SPIN_NEWTON_ITERATIONS):
        r, Kq, _, _ = (np.array(v) for v in f(q, qd))
        if np.abs(r).max() <= SPIN_EQUILIBRIUM_TOLERANCE * scale:
            break
        q[nj:] -= np.linalg.solve(Kq, r.ravel())
    r, K_eff, G, M = (np.array(v) for v in f(q, qd))
    if not np.abs(r).max() <= SPIN_EQUILIBRIUM_TOLERANCE * scale:
        raise FlexarmError(f"no deflected equilibrium of the beams about a spin of {rate:g} rad/s: "
                           f"Newton's method left a residual of {np.abs(r).max():.3g} N after "
                           f"{SPIN_NEWTON_ITERATIONS} steps (past a buckling or divergence speed, "
                           "the spin has no steady state)")
    D = model.D[nj:, nj:]
    A = np.block([[np.zeros((ne, ne)), np.eye(ne)],
                  [-np.linalg.solve(M, K_eff), -np.linalg.solve(M, D + G)]])
    lam, vectors = np.linalg.eig(A)
    size = max(np.abs(lam).max(), 1e-300)
    families = _family_labels(model)
    modes = []
    for k in np.argsort(np.abs(lam.imag) - 1e-3 * lam.real):
        if lam[k].imag < -SPIN_GROWTH_TOLERANCE * size:
            continue                      # the conjugate of a mode listed
        x = vectors[:ne, k]
        energy = np.abs(np.conj(x) * (M @ x))
        owner = max(families, key=lambda name: energy[list(families[name])].sum())
        growth = float(lam[k].real)
        # neutral relative to the mode's own |lambda| (a slow divergence is its own scale), with
        # the rounding of the largest as the floor
        neutral = SPIN_GROWTH_TOLERANCE * max(abs(lam[k]), 1e-3 * size)
        state = ("neutral" if abs(growth) <= neutral else
                 "growing" if growth > 0 else "decaying")
        modes.append({"frequency_hz": abs(lam[k].imag) / TWO_PI, "growth_per_s": growth,
                      "state": state, "family": owner})
    growing = any(m["state"] == "growing" for m in modes)
    return {"modes": modes, "stable": not growing, "equilibrium": list(q[nj:])}


def gravity_across_spin(model, joint: int, theta) -> bool:
    """True when the spec's gravity has a component across the spinning joint's axis (in the
    world, at the pose): the spin then has no steady state."""
    g = np.array(model.spec.gravity3)
    if not g.any():
        return False
    q = np.concatenate([np.asarray(theta, dtype=float), np.zeros(model.ne)])
    axis = model.numeric().jacobians(q)[0][3:, joint] if not model.planar else np.array([0, 0, 1.0])
    return bool(np.linalg.norm(g - (g @ axis) * axis) > 1e-12 * np.linalg.norm(g))


def _family_labels(model) -> dict:
    """{'bar bending y': (indices into q_e), ...} for every beam family."""
    out, nj = {}, model.nj
    for beam in model.spec.beams:
        coords = model.beam_coords[beam.name]
        k = 0
        for family, _, modes, _ in beam.families:
            out[f"{beam.name} {FAMILY_WORDS[family]}"] = tuple(c - nj for c in coords[k:k + modes])
            k += modes
    return out
