"""Stage 3: lowering. Turns a Model into language-neutral straight-line kernels (no text)."""
from .kernels import Arg, Kernel, KernelSet
from .lower import lower

__all__ = ["Arg", "Kernel", "KernelSet", "lower"]
