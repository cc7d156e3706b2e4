"""flexarm's cache directory: $FLEXARM_CACHE, default ~/.cache/flexarm. It holds only what can be
rebuilt (compiled simulation libraries, compiled templates, the emitted Python modules, the tuned
default gains of an arm and clang-format's output), keyed by content hashes, and nothing in it is
trusted: each entry is checked against a digest before use and rebuilt when it does not match
(flexarm.sim.backends, flexarm.emit.emit._TemplateCache, read_entry below).

When the directory cannot be created or written (a read-only home, a full disk, a path under a
file), flexarm warns once on stderr and uses a private temporary cache instead, removed at exit:
the command still works, only without keeping what it compiled."""
from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

_usable: dict = {}       # configured directory -> the directory to use (itself or the fallback)
_fallback: list = []     # the private temporary cache of this process, once made


def configured_root() -> Path:
    """The cache directory the environment asks for ($FLEXARM_CACHE, default ~/.cache/flexarm)."""
    return Path(os.environ.get("FLEXARM_CACHE") or Path.home() / ".cache" / "flexarm")


def _probe(directory: Path):
    """Raise OSError unless `directory` exists (made if need be) and a file can be created in it."""
    directory.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=".probe-", dir=directory)
    os.close(fd)
    os.unlink(name)


def _private_root() -> Path:
    if not _fallback:
        path = Path(tempfile.mkdtemp(prefix="flexarm-cache-"))
        pid = os.getpid()

        def remove():
            if os.getpid() == pid:      # not in a forked child that inherited the handler
                shutil.rmtree(path, ignore_errors=True)

        atexit.register(remove)
        _fallback.append(path)
    return _fallback[0]


def use_fallback(directory: Path, reason) -> Path:
    """Stop using `directory` (a write in it failed for `reason`): warn once, and from now on hand
    out the private temporary cache in its place."""
    key = str(directory)
    if _fallback and _usable.get(key) == _fallback[0]:
        return _fallback[0]
    private = _private_root()
    _usable[key] = private
    print(f"flexarm: warning: cannot use the cache directory {directory} ({reason}); using a "
          f"temporary cache, removed at exit (set FLEXARM_CACHE to a writable directory to keep "
          f"what flexarm compiles)", file=sys.stderr)
    return private


def cache_root() -> Path:
    """The cache directory to use: the configured one when it can be written, else (with one
    warning line) a private temporary one."""
    configured = configured_root()
    key = str(configured)
    usable = _usable.get(key)
    if usable is not None and usable.is_dir():
        return usable
    try:
        _probe(configured)
    except OSError as exc:
        return use_fallback(configured, exc.strerror or exc)
    _usable[key] = configured
    return configured


def in_fallback(directory: Path) -> bool:
    return bool(_fallback) and Path(directory) == _fallback[0]


def file_sha256(path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def write_file_atomically(path, data: bytes, mode: int = 0o644):
    """Write `data` as the whole content of the file `path`, with permission bits `mode`: readers
    see the old file or the new one, never a part. (A command's output goes through
    flexarm.outputs.write_output_file, which follows links and writes devices through.)"""
    path = Path(path)
    # the name's start only: a name of NAME_MAX bytes would leave no room for the rest
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name[:32]}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())   # on disk before it replaces the old: a kill keeps one whole
        os.chmod(tmp, mode)        # an ordinary file by default, not mkstemp's 0600
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


# -- results kept by content: small JSON entries ------------------------------------------------

def source_fingerprint() -> str:
    """sha256 of flexarm's own Python sources: a result computed by one version of the code is
    never read back by another, released or not."""
    if not _fingerprint:
        digest = hashlib.sha256()
        package = Path(__file__).resolve().parent
        for path in sorted(package.rglob("*.py")):
            digest.update(path.relative_to(package).as_posix().encode() + b"\0")
            digest.update(path.read_bytes())
        _fingerprint.append(digest.hexdigest())
    return _fingerprint[0]


_fingerprint: list = []


def _entry_path(kind: str, key: str) -> Path:
    return cache_root() / kind / f"{key}.json"


def read_entry(kind: str, key: str):
    """The data stored under (kind, key), or None when there is none or it does not check (the
    key it was stored under and the digest of its data are in the entry)."""
    import json

    try:
        entry = json.loads(_entry_path(kind, key).read_text())
        data = entry["data"]
        if entry["key"] != key or entry["digest"] != _digest(data):
            return None
        return data
    except (OSError, ValueError, KeyError, TypeError):
        return None


def write_entry(kind: str, key: str, data) -> None:
    """Store JSON-able `data` under (kind, key); a cache that cannot be written is only a warning
    (use_fallback), never a failure."""
    import json

    text = json.dumps({"key": key, "digest": _digest(data), "data": data}, sort_keys=True)
    _store(_entry_path(kind, key), text.encode())


def _store(path: Path, data: bytes) -> None:
    """`data` as the cache file `path`, whole; a cache that cannot be written is only a warning."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_file_atomically(path, data)
    except OSError as exc:
        use_fallback(cache_root(), exc.strerror or exc)


def _digest(data) -> str:
    import json

    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def read_blob(kind: str, key: str):
    """The bytes stored under (kind, key), or None when there are none or they do not match the
    sha256 stored before them."""
    try:
        data = (cache_root() / kind / key).read_bytes()
    except OSError:
        return None
    digest, payload = data[:32], data[32:]
    return payload if len(data) > 32 and hashlib.sha256(payload).digest() == digest else None


def write_blob(kind: str, key: str, payload: bytes) -> None:
    """Store `payload` under (kind, key), its sha256 first; a cache that cannot be written is only
    a warning (use_fallback)."""
    _store(cache_root() / kind / key, hashlib.sha256(payload).digest() + payload)
