"""flexarm: YAML spec of a planar or spatial flexible-link arm -> verified symbolic model ->
emitted code.

The pipeline reads as stages, each in its own subpackage, each importing only the ones before it:
`load_spec(path) -> Spec` (flexarm.spec), `derive(spec) -> Model` (flexarm.model),
`lower(model) -> KernelSet` (flexarm.lower), `render(kernels) -> files` (flexarm.emit), chained
once in flexarm.pipeline with the tuned controller defaults (flexarm.tuning):
`flexarm.generate(spec, outdir, real="double")`.

The names below are imported on first use (PEP 562), so that `import flexarm.cli` for
`flexarm --help` does not load sympy, CasADi or SciPy.
"""
from importlib import import_module

from .version import __version__

# public name -> the module that defines it
_EXPORTS = {"FlexarmError": "errors", "SpecError": "errors", "Spec": "spec", "load_spec": "spec",
            "load_spec_text": "spec", "Model": "model", "derive": "model",
            "Generated": "pipeline", "generate": "pipeline"}

__all__ = [*_EXPORTS, "__version__"]


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value     # looked up once
        return value
    if name.isidentifier() and not name.startswith("_"):
        try:            # a stage as an attribute, as the eager package had it: flexarm.spec
            return import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
    raise AttributeError(f"module 'flexarm' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
