"""Modules imported when first used: sympy (the readable symbolic model) and SciPy (a few
numerical routines) cost more to import than most commands spend working, and most commands
never touch them (`flexarm --help`, `flexarm check`, a generation)."""
from __future__ import annotations

import importlib


class lazy_module:
    """A stand-in for the module `name`, imported on the first attribute read through it."""

    def __init__(self, name: str):
        self._name = name
        self._module = None

    def __getattr__(self, attribute):
        if self._module is None:
            self._module = importlib.import_module(self._name)
        return getattr(self._module, attribute)

    def __repr__(self):
        return f"<lazy module {self._name!r}{' (imported)' if self._module else ''}>"
