"""flexarm: YAML spec of a planar flexible-link arm -> verified symbolic model -> emitted code.

The pipeline reads as stages, each in its own subpackage, each importing only the ones before it:
`load_spec(path) -> Spec` (flexarm.spec), `derive(spec) -> Model` (flexarm.model),
`lower(model) -> KernelSet` (flexarm.lower), `render(kernels) -> files` (flexarm.emit), chained
once in flexarm.pipeline: `flexarm.generate(spec, outdir, real="double")`.
"""
__version__ = "0.1.0"

from .errors import FlexarmError, SpecError
from .spec import Spec, load_spec, load_spec_text
from .model import Model, derive
from .pipeline import Generated, generate

__all__ = ["FlexarmError", "SpecError", "Spec", "load_spec", "load_spec_text", "Model", "derive",
           "Generated", "generate", "__version__"]
