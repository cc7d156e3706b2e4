"""flexarm's cache directory: $FLEXARM_CACHE, default ~/.cache/flexarm. It holds only what can be
rebuilt (compiled simulation libraries, compiled templates), keyed by content hashes."""
from __future__ import annotations

import os
from pathlib import Path


def cache_root() -> Path:
    return Path(os.environ.get("FLEXARM_CACHE", Path.home() / ".cache" / "flexarm"))
