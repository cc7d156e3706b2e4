"""Single-file outputs: the file a command's `-o` or `--json` names (a spec, a scenario, an FMU, a
JSON report). Every command writes them with `write_output_file` and checks them before any work
with `check_output_file` (or `check_output_files` for several), by the same rules:

* absent, or a regular file: written whole, a temporary file beside it fsync'd and renamed onto
  it, so a reader or a kill sees the old content or the new, never a part. An existing file keeps
  its permission bits (a new one gets 0644); missing folders above a new file are created.
* a symbolic link: followed to its final target, which is written as above in the target's own
  folder: the link stays a link. A link to nothing creates its target when the target's folder
  exists (no folder is created through a link); a loop of links is refused.
* a character device (/dev/null, a terminal) or a FIFO: the bytes are written through it; it is
  never replaced. A FIFO that no process reads is refused when the output is written, rather than
  waited on (the check cannot open it early: that would end its reader's stream).
* a folder, a socket or a block device: refused.
* one of the command's input files (by any name: the same path, a link, a hard link), or the same
  file as another output of the command: refused, so that an input is never written over. A
  device or FIFO output is never refused as an input: writing through it replaces nothing.

A refusal is an OutputPathError (exit 2) naming the flag, the path and the reason."""
from __future__ import annotations

import errno
import fcntl
import os
import stat
from dataclasses import dataclass
from pathlib import Path

from .cache import write_file_atomically
from .emit.output import name_problem
from .errors import FlexarmError, OutputPathError

NEW_FILE_MODE = 0o644     # an ordinary file, as before (not mkstemp's 0600)

_REFUSED = {stat.S_IFDIR: "is a folder; give a file name",
            stat.S_IFBLK: "is a block device; flexarm writes only files, character devices "
                          "and FIFOs",
            stat.S_IFSOCK: "is a socket; flexarm writes only files, character devices and FIFOs"}


@dataclass(frozen=True)
class Output:
    """Where a write to the path a user gave lands."""
    given: Path                       # as the user gave it
    target: Path                      # every symbolic link followed
    status: os.stat_result | None     # the target's; None while it does not exist
    where: str                        # the flag and the path, for messages

    @property
    def stream(self) -> bool:
        """A character device or a FIFO: written through, never replaced."""
        return self.status is not None and (stat.S_ISCHR(self.status.st_mode)
                                            or stat.S_ISFIFO(self.status.st_mode))

    @property
    def link(self) -> bool:
        return self.given.is_symlink()


def resolve(path, flag=None) -> Output:
    """The Output of `path`, or an OutputPathError when nothing can be written there at all (a
    loop of links, a folder, a socket, a block device, a name too long)."""
    problem = name_problem(path)
    if problem:
        raise OutputPathError(f"{flag} {problem}" if flag else problem)
    given = Path(path)
    where = f"{flag} {path}" if flag else str(path)
    try:
        status = os.stat(given)
    except (FileNotFoundError, NotADirectoryError):
        status = None         # absent, a link to nothing, or under a file (the folder check says)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise OutputPathError(f"{where}: is a loop of symbolic links; give another file") \
                from None
        raise OutputPathError(f"{where}: cannot be reached ({exc.strerror})") from None
    target = Path(os.path.realpath(given))
    if given.is_symlink():
        where += f" (a symbolic link to {target})"
    refused = status is not None and _REFUSED.get(stat.S_IFMT(status.st_mode))
    if refused:
        raise OutputPathError(f"{where}: {refused}")
    return Output(given, target, status, where)


def _writable_folder(folder: Path, where: str):
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        raise OutputPathError(f"{where}: {folder} is not a writable folder")


def writable_parent(path: Path, flag: str):
    """Refuse `path` unless the nearest of its folders that exists is a writable folder (the
    missing ones are created there)."""
    parent = path.parent
    while not parent.exists() and not parent.is_symlink():   # a link to nothing is no folder
        parent = parent.parent
    _writable_folder(parent, f"{flag} {path}")


def _check_writable(out: Output, flag: str):
    if out.stream:
        if not os.access(out.given, os.W_OK):
            raise OutputPathError(f"{out.where}: is not writable")
    elif out.status is not None:        # a regular file: replaced from a file beside it
        if not os.access(out.target, os.W_OK):
            raise OutputPathError(f"{out.where}: exists and is not writable")
        _writable_folder(out.target.parent, out.where)
    elif out.link:                      # a link to nothing: its target is made, not its folders
        if not out.target.parent.is_dir():
            raise OutputPathError(f"{out.where}: the folder {out.target.parent} does not exist "
                                  "(flexarm creates no folder through a symbolic link)")
        _writable_folder(out.target.parent, out.where)
    else:
        writable_parent(out.given, flag)


def writes_over(out: Output, path) -> bool:
    """Whether writing `out` would write over the existing or future file `path`: the same path
    once links are followed, or the same file (a hard link). Never for a device or FIFO."""
    if out.stream:
        return False
    if out.target == Path(os.path.realpath(path)):
        return True
    try:
        return out.status is not None and os.path.samefile(out.target, path)
    except OSError:                     # `path` does not exist (yet): not the same file
        return False


def check_output_file(path, flag: str, inputs=()) -> Output | None:
    """The file option `flag` will write, refused before any work when it cannot be written or
    is one of the command's `inputs` (paths; None ones are skipped): the module's rules."""
    if path is None:
        return None
    out = resolve(path, flag)
    _check_writable(out, flag)
    for source in inputs:
        if source is not None and writes_over(out, source):
            raise OutputPathError(f"{out.where}: is the command's input {source}; give another "
                                  "file")
    return out


def check_output_files(outputs: dict, inputs=()):
    """check_output_file of each {flag: path} of `outputs`, and no two of them the same file."""
    checked = []
    for flag, path in outputs.items():
        out = check_output_file(path, flag, inputs)
        if out is None:
            continue
        for earlier in checked:
            if writes_over(out, earlier.given):
                raise OutputPathError(f"{out.where}: is the same file as {earlier.where}; give "
                                      "each output its own file")
        checked.append(out)


def write_output_file(path, data: bytes, flag=None) -> Path:
    """Write `data` as the whole content of the output `path` (`flag` names it in messages), by
    the module's rules; returns `path`."""
    out = resolve(path, flag)
    if out.stream:
        _write_through(out, data)
    else:
        _replace(out, data)
    return out.given


def _replace(out: Output, data: bytes):
    """A regular file (or none yet) at the target: replaced whole, its permission bits kept."""
    if out.status is None and not out.link:
        out.given.parent.mkdir(parents=True, exist_ok=True)
    mode = NEW_FILE_MODE if out.status is None else stat.S_IMODE(out.status.st_mode) & 0o777
    write_file_atomically(out.target, data, mode=mode)


def _write_through(out: Output, data: bytes):
    """A character device or FIFO: opened as it is (no O_CREAT, no O_TRUNC) and written into."""
    try:
        # O_NONBLOCK: a FIFO no process reads fails at once (ENXIO) instead of waiting forever
        fd = os.open(out.given, os.O_WRONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
    except OSError as exc:
        if exc.errno == errno.ENXIO and stat.S_ISFIFO(out.status.st_mode):
            raise OutputPathError(f"{out.where}: is a FIFO that no process reads; start its "
                                  "reader first, or give a file") from None
        raise OutputPathError(f"{out.where}: cannot be opened ({exc.strerror})") from None
    try:
        opened = os.fstat(fd)
        if (opened.st_dev, opened.st_ino) != (out.status.st_dev, out.status.st_ino):
            raise OutputPathError(f"{out.where}: was replaced while flexarm ran; nothing written")
        # a reader is there: from now on wait for it, as an ordinary write does
        fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) & ~os.O_NONBLOCK)
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
    except BrokenPipeError:
        raise FlexarmError(f"{out.where}: its reader closed it before the whole output was "
                           "written") from None
    finally:
        os.close(fd)
