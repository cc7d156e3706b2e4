"""The one pipeline from a spec to emitted code, in its four stages:
`load_spec(path) -> Spec`, `derive(spec) -> Model`, `lower(model) -> KernelSet`,
`render(kernels) -> files`, with the controller's tuned default gains (flexarm.tuning) composed
in here (the model knows nothing of tuning), and, for `generate`, the atomic write of the output
folder.
The command line, the simulation, `verify`, the benchmarks and the tests all go through here.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from .cache import read_blob, source_fingerprint, write_blob
from .emit import render as render_files
from .emit import write_atomically
from .emit.output import check_output
from .emit.printer import C_SECTION_OPERATIONS
from .lower import KernelSet, lower
from .model import Model, derive
from .spec import Spec, load_spec


@dataclass(frozen=True)
class Generated:
    """What the pipeline made: the model, its kernels, every output file (name -> bytes,
    manifest included) and the folder they were written to (None when only rendered)."""
    model: Model
    kernels: KernelSet
    files: dict
    outdir: Optional[Path] = None


def model_of(spec, progress=None) -> Model:
    """`spec` as a path, a loaded Spec or an already derived Model."""
    if isinstance(spec, Model):
        return spec
    if not isinstance(spec, Spec):
        path = spec
        spec = load_spec(path)
        if progress:
            progress.stage(f"loaded {path}")
    model = derive(spec)
    if progress:
        progress.stage(f"derived {model.name}: {model.nj} joints, {model.ne} elastic coordinates")
    return model


def render(spec, real: str = "double", progress=None,
           section_operations: int = C_SECTION_OPERATIONS, model_only: bool = False,
           kernels: Optional[KernelSet] = None, forward_dynamics: str = "auto",
           mass_matrix: str = "auto") -> Generated:
    """Every output file of `spec` (path, Spec or Model), in memory; model_only: the model's
    files alone (a simulated plant: no controller, so no gain tuning). kernels: the model's,
    when they were lowered already; forward_dynamics, mass_matrix: the routes of those kernels
    (lower)."""
    model = model_of(spec, progress)
    step = (lambda i, n, what: progress.step(i, n, f"lowering {what}")) if progress else None
    kernels = kernels or lowered(model, step, forward_dynamics, mass_matrix)
    if progress:
        progress.stage(f"lowered {len(kernels.kernels)} kernels, "
                       f"{sum(k.n_operations for k in kernels.kernels)} operations")
        progress.stage(f"forward dynamics: {kernels.forward_dynamics.description}")
        for what, route in (("mass matrix", kernels.mass_matrix), ("bias", kernels.bias),
                            ("gravity", kernels.gravity)):
            if route is not None:
                progress.stage(f"{what}: {route.description}")
    defaults = None if model_only else default_gains(model)
    if progress and defaults is not None:
        progress.stage("tuned the controller's default gains")
    files = render_files(kernels, real, section_operations, defaults, model_only)
    return Generated(model, kernels, files)


LOWERED_KIND = "lowered"


def lowered(model, progress=None, forward_dynamics="auto", mass_matrix="auto") -> KernelSet:
    """lower(model) with those routes, kept in the cache directory by the content it is made of
    (the spec, its file's name and text hash, which the banners name; flexarm's sources; CasADi's
    version): an arm generated before is read back (a digest-checked pickle) instead of lowered
    again, in a new process too."""
    import casadi
    import pickle
    text = "\n".join((repr(model.spec), source_fingerprint(), casadi.__version__, forward_dynamics,
                      mass_matrix))
    key = hashlib.sha256(text.encode()).hexdigest()
    stored = read_blob(LOWERED_KIND, key)
    if stored is not None:
        try:
            kernels = pickle.loads(stored)
            if isinstance(kernels, KernelSet) and kernels.name == model.name:
                return kernels
        except Exception:      # an entry of another layout: lowered again, and replaced
            pass
    kernels = lower(model, progress=progress, forward_dynamics=forward_dynamics,
                    mass_matrix=mass_matrix)
    write_blob(LOWERED_KIND, key, pickle.dumps(kernels, protocol=pickle.HIGHEST_PROTOCOL))
    return kernels


def default_gains(model):
    """The gains the emitted controller defaults to (flexarm.tuning.defaults): tuned for the arm's
    default motion, read back from the cache when this spec was tuned before."""
    from .tuning.defaults import tuned_defaults   # SciPy's and the certificate's, only if emitted
    return tuned_defaults(model)


def generate(spec, outdir, real: str = "double", progress=None,
             section_operations: int = C_SECTION_OPERATIONS,
             forward_dynamics: str = "auto", mass_matrix: str = "auto") -> Generated:
    """Emit the code of `spec` (path, Spec or Model) into `outdir`, replaced atomically and only
    once complete; returns what was written. `real` is "double" or "float"; forward_dynamics
    "auto" (the route of fewer operations), "articulated" or "mass_matrix"; mass_matrix "auto",
    "composite" or "energy"."""
    check_output(outdir)          # a path that cannot be written is refused before any work
    made = render(spec, real, progress, section_operations, forward_dynamics=forward_dynamics,
                  mass_matrix=mass_matrix)
    write_atomically(outdir, made.files)
    if progress:
        progress.stage(f"wrote {len(made.files)} files to {outdir}")
    return Generated(made.model, made.kernels, made.files, Path(outdir))

