"""Stage 2: the model. Knows sympy, CasADi and numpy; nothing of templates or C text."""
from .derive import Model, derive

__all__ = ["Model", "derive"]
