"""Stage 4: emission. The only stage that knows text: printers, Jinja2 templates, files."""
from .emit import emit, render, write_atomically

__all__ = ["emit", "render", "write_atomically"]
