"""Stage 4: emission. The only stage that knows text: printers, Jinja2 templates, files.
`render` and `write_atomically` are imported on first use: the command line's path checks read
emit.output without loading Jinja2 and the model."""
from importlib import import_module

_EXPORTS = {"render": "emit", "write_atomically": "output"}
__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module 'flexarm.emit' has no attribute {name!r}")
