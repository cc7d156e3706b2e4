"""Writing an output folder so that nothing is lost or half-written.

`write_atomically(outdir, files)` renders into a temporary sibling folder and swaps it with the
old folder in one step (Linux renameat2 with RENAME_EXCHANGE), so OUTDIR is never missing and a
kill leaves either the old output or the new one, never a mix. `check_output(outdir)` says up
front whether an output can be written there, before any work is done.

Rules: OUTDIR is replaced only if it is empty or a flexarm output (it holds a manifest.json),
and never while it holds a file its manifest does not list (a user's file would be deleted); a
symbolic link to a folder is followed (the folder it points to is replaced, the link kept). The
temporary folders carry the writer's process id, so that those of a killed run are recognised
and removed by the next one, while a concurrent writer's are left alone.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import errno
import json
import os
import shutil
import tempfile
from pathlib import Path

from ..errors import OutputPathError

_TEMP_MARKERS = (".tmp-", ".old-")
_RENAME_EXCHANGE = 2          # linux/fs.h
_AT_FDCWD = -100


def _target(outdir) -> Path:
    outdir = Path(outdir).absolute()
    return outdir.resolve() if outdir.is_symlink() else outdir


def _manifest_files(outdir: Path):
    """The file names a flexarm manifest lists, or None where there is no readable manifest."""
    try:
        manifest = json.loads((outdir / "manifest.json").read_text())
        return set(manifest["files"]) | {"manifest.json"}
    except (OSError, ValueError, KeyError, TypeError):
        return None


NAME_MAX = 255      # bytes of one file name on Linux and macOS file systems


def name_problem(path):
    """Why `path` cannot name a file (a component too long for any file system), or None."""
    for part in Path(path).parts:
        if len(os.fsencode(part)) > NAME_MAX:
            return f"{path}: a name in it is longer than {NAME_MAX} bytes"
    return None


def check_output(outdir) -> Path:
    """The folder that would be written for OUTDIR, or OutputPathError saying why not."""
    if name_problem(outdir):
        raise OutputPathError(name_problem(outdir))
    given = Path(outdir)
    if given.is_symlink() and not given.exists():
        raise OutputPathError(f"{given} is a symbolic link to nothing: remove it or give another -o")
    outdir = _target(given)
    if outdir.exists():
        if not outdir.is_dir():
            raise OutputPathError(f"{outdir} exists and is not a directory: give a folder for -o")
        entries = {p.name for p in outdir.iterdir()}
        if entries:
            listed = _manifest_files(outdir)
            if listed is None:
                raise OutputPathError(f"{outdir} is not empty and holds no flexarm manifest.json: "
                                      "refusing to replace it")
            foreign = sorted(entries - listed)
            if not os.access(outdir, os.W_OK | os.X_OK):
                raise OutputPathError(f"{outdir} is read-only: flexarm cannot replace its files; "
                                      "make it writable or give another -o")
            if foreign:
                raise OutputPathError(
                    f"{outdir} holds files its flexarm manifest does not list, which replacing it "
                    f"would delete: {', '.join(foreign[:5])}{' ...' if len(foreign) > 5 else ''}; "
                    "move them out or give another -o")
    parent = outdir.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"cannot write {outdir}: {parent} is not a writable folder")
    return outdir


def _writer_alive(name: str, stem: str) -> bool:
    """Whether the process that made the temporary folder `name` still runs."""
    rest = name[len(stem):]
    pid = rest.split("-", 1)[0]
    if not pid.isdigit():
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temporaries(outdir: Path):
    """Remove the .NAME.tmp-PID-* and .NAME.old-PID-* folders of writers that no longer run."""
    if not outdir.parent.is_dir():
        return
    for marker in _TEMP_MARKERS:
        stem = f".{outdir.name}{marker}"
        for path in outdir.parent.glob(stem + "*"):
            if path.is_dir() and not path.is_symlink() and not _writer_alive(path.name, stem):
                shutil.rmtree(path, ignore_errors=True)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step; False where the system cannot (then the caller renames)."""
    libc_name = ctypes.util.find_library("c")
    if libc_name is None:
        return False
    libc = ctypes.CDLL(libc_name, use_errno=True)
    renameat2 = getattr(libc, "renameat2", None)
    if renameat2 is None:
        return False
    result = renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if result == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _fsync_directory(path: Path):
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_atomically(outdir, files: dict):
    """Write `files` (name -> bytes) as the whole content of `outdir` (module docstring)."""
    outdir = check_output(outdir)
    outdir.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(outdir)
    pid = os.getpid()
    tmp = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.tmp-{pid}-", dir=outdir.parent))
    try:
        for name, data in files.items():
            with open(tmp / name, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
        os.chmod(tmp, 0o755)
        if not outdir.exists():
            os.rename(tmp, outdir)
        elif _exchange(tmp, outdir):
            shutil.rmtree(tmp)               # now the old output
        else:
            # no atomic exchange here: the old output is moved aside first, a window of two renames
            old = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.old-{pid}-", dir=outdir.parent))
            os.rmdir(old)
            os.rename(outdir, old)
            os.rename(tmp, outdir)
            shutil.rmtree(old)
        _fsync_directory(outdir.parent)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
