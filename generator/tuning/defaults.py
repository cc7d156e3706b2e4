"""The controller defaults an arm's emitted code carries (NAME_control_default_params): the gains
`flexarm tune` chooses for the arm's default motion at DEFAULT_SAMPLE_RATE, and where they came
from, in words for the emitted header."""
from __future__ import annotations

import dataclasses
import hashlib
import weakref
from dataclasses import dataclass

import numpy as np

from ..cache import read_entry, source_fingerprint, write_entry

DEFAULT_SAMPLE_RATE = 200.0    # Hz, the paper's


@dataclass(frozen=True)
class ControllerDefaults:
    """Flattened NT x NT row-major gains, mu, the period, and the header's account of them."""
    certified: bool
    mu: float
    Kp: tuple
    Kd: tuple
    Lambda: tuple
    Kn: tuple                   # NJ
    dt: float
    provenance: tuple           # lines of text


_TUNED = weakref.WeakKeyDictionary()     # model -> its ControllerDefaults, in this process
CACHE_KIND = "tuned-defaults"


def tuned_defaults(model) -> ControllerDefaults:
    """controller_defaults(model.spec, model), tuned once per model in a process and kept in the
    cache directory by the spec's content (with flexarm's sources and the numerical libraries'
    versions): generating an arm again, in a new process, reads its gains back instead of
    certifying them again (the tuning is most of a generation's time)."""
    if model not in _TUNED:
        key = defaults_key(model.spec)
        stored = read_entry(CACHE_KIND, key)
        defaults = _from_data(stored, model) if stored is not None else None
        if defaults is None:
            defaults = controller_defaults(model.spec, model)
            write_entry(CACHE_KIND, key, dataclasses.asdict(defaults))
        _TUNED[model] = defaults
    return _TUNED[model]


def defaults_key(spec) -> str:
    """What the tuned defaults depend on: the spec's data (not its file's name or layout),
    flexarm's sources and the versions of the libraries that compute them."""
    from importlib.metadata import version

    data = dataclasses.replace(spec, source="", sha256="", warnings=())
    libraries = ",".join(f"{name}={version(name)}" for name in ("numpy", "scipy", "casadi"))
    text = "\n".join((repr(data), source_fingerprint(), libraries))
    return hashlib.sha256(text.encode()).hexdigest()


def _from_data(data, model):
    """A stored entry as ControllerDefaults, or None where it does not fit the model."""
    nt, nj = len(model.task.rows), model.nj
    try:
        d = ControllerDefaults(**{f.name: data[f.name] for f in dataclasses.fields(ControllerDefaults)})
        d = dataclasses.replace(d, **{name: tuple(float(v) for v in getattr(d, name))
                                      for name in ("Kp", "Kd", "Lambda", "Kn")},
                                provenance=tuple(str(line) for line in d.provenance),
                                certified=bool(d.certified), mu=float(d.mu), dt=float(d.dt))
    except (KeyError, TypeError, ValueError):
        return None
    sizes = (len(d.Kp), len(d.Kd), len(d.Lambda), len(d.Kn))
    return d if sizes == (nt * nt,) * 3 + (nj,) else None


def controller_defaults(spec, model) -> ControllerDefaults:
    """Tuned fixed-gain defaults; Lambda = K_d^-1 K_p = w / (2 zeta) I, so that the adaptive law
    linearised at rest without estimates is the same PD. Zero gains (and the header says so)
    where no candidate certifies."""
    from .certificate import CertificateError
    from .motion import default_trajectory
    from .synthesis import DEFAULT_PAYLOAD_RANGE, NoCertifiedGains, tune

    nt = len(model.task.rows)
    rate = DEFAULT_SAMPLE_RATE
    lo, hi = DEFAULT_PAYLOAD_RANGE
    trajectory = default_trajectory(model)
    start = ", ".join(f"{v:.4g}" for v in trajectory.start)
    end = ", ".join(f"{v:.4g}" for v in trajectory.end)
    zero = tuple([0.0] * (nt * nt))
    try:
        tuned = tune(spec, model, rate, "fixed", DEFAULT_PAYLOAD_RANGE, trajectory)
    except CertificateError as exc:   # the task itself cannot be held (it says why)
        return ControllerDefaults(False, 0.0, zero, zero, zero, tuple([0.0] * model.nj), 1.0 / rate, (
            "No gains: the defaults are zero (feedforward only).", str(exc)))
    except (NoCertifiedGains, ArithmeticError, ValueError, np.linalg.LinAlgError):
        # no gains certify, or the arm's numbers leave the linearisation no meaning (a payload
        # variant scaled negative, say): the defaults say so
        return ControllerDefaults(False, 0.0, zero, zero, zero, tuple([0.0] * model.nj), 1.0 / rate, (
            f"No gains could be certified for this arm at {rate:g} Hz over payloads x{lo:g} to x{hi:g}: the "
            "defaults are zero (feedforward only).",
            "Run `flexarm tune` with a higher --sample-rate or a narrower --payload-range."))
    g, cert = tuned.gains, tuned.certificate
    lam = tuned.omega / (2 * tuned.zeta)
    Lambda = np.round(lam * np.eye(nt), 6)
    pose, scale = cert.worst
    lines = (
        f"Tuned by `flexarm tune` (fixed mode, {rate:g} Hz) for the default motion, a "
        f"{trajectory.kind.replace('_', ' ')} from theta = ({start}) to ({end}) rad: task bandwidth "
        f"{tuned.omega:.4g} rad/s ({tuned.bound_reason} bounds it at {tuned.bandwidth_bound:.4g}), "
        f"damping ratio {tuned.zeta:g}, mu = {g.mu:g}; Kp = w^2 Lambda_t, Kd = 2 zeta w Lambda_t "
        "with Lambda_t the rigid robot's task-space inertia at the start.",
        f"Certified: the sampled closed loop linearised at rest has spectral radius at most "
        f"{cert.max_spectral_radius:.6f} (slowest decay {cert.decay_rate:.3g} 1/s, at theta = "
        f"({', '.join(f'{v:.3g}' for v in pose)}) rad, payload x{scale:g}), its worst case "
        f"searched over {cert.claim_words()} ({cert.search_words().split(':')[0]}).",
        f"Lambda = Kd^-1 Kp = {lam:.4g} I (1/s) for the adaptive law; nothing adapted (Gamma = 0). For "
        "another motion, rate or payload range, run `flexarm tune`.")
    Kn = tuple(float(v) for v in g.Kn) if g.Kn.size else tuple([0.0] * model.nj)
    if any(Kn):
        lines += (f"The self-motion of this redundant arm is damped by Kn = ({', '.join(f'{v:.4g}' for v in Kn)}) "
                  "N m s/rad in the task's null space.",)
    return ControllerDefaults(True, float(g.mu), tuple(float(v) for v in g.Kp.ravel()),
                              tuple(float(v) for v in g.Kd.ravel()), tuple(float(v) for v in Lambda.ravel()),
                              Kn, 1.0 / rate, lines)
