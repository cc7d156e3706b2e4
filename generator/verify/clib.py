"""ctypes access to an emitted, compiled NAME_model.c (and NAME_verify.c): every kernel by name,
numpy in and out."""
from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

STRICT = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]


def compile_shared(outdir, sources, name, flags=(), cc="cc", out=None):
    """Compile `sources` (in outdir) into a shared library with the strict flags, written into
    `out` (default: outdir); returns its path. Built once per content (the sources, every header
    the -I folders hold, the flags and the compiler): an identical build is copied from the cache
    (flexarm.sim.backends.cache_entry, its sha256 checked before use)."""
    from ..sim.backends import LIBRARY, cache_entry, library_valid
    outdir = Path(outdir)
    lib = Path(out or outdir) / f"lib{name}.so"
    args = [*STRICT, *flags, "-shared", "-fPIC", "-I", str(outdir)]
    paths = [outdir / s for s in sources]
    key = _build_key(cc, args, paths)
    entry = cache_entry(f"so-{key}", lambda d: _compile(cc, args, paths, d / LIBRARY), library_valid)
    partial = lib.with_name(f".{lib.name}.partial")
    shutil.copyfile(entry / LIBRARY, partial)
    os.replace(partial, lib)    # a new file: one loaded before at this path stays intact
    return lib


def _compile(cc, args, paths, library: Path):
    from ..cache import file_sha256, write_file_atomically
    from ..sim.backends import LIBRARY_DIGEST
    subprocess.run([cc, *args, *map(str, paths), "-o", str(library), "-lm"], check=True,
                   capture_output=True, text=True)
    write_file_atomically(library.parent / LIBRARY_DIGEST,
                          f"{file_sha256(library)}  {library.name}\n".encode())


def _build_key(cc, args, paths) -> str:
    """sha256 of what the library is made of: compiler, flags, sources and the headers of every
    -I folder (the order of the sources kept: it is the link order)."""
    digest = hashlib.sha256()
    digest.update(_compiler_identity(cc).encode() + b"\0" + "\0".join(args).encode())
    for path in paths:
        digest.update(b"\0source\0" + path.name.encode() + b"\0" + path.read_bytes())
    folders = [Path(args[i + 1]) for i, a in enumerate(args[:-1]) if a == "-I"]
    for folder in folders:
        for header in sorted(folder.glob("*.h*")):
            digest.update(b"\0header\0" + header.name.encode() + b"\0" + header.read_bytes())
    return digest.hexdigest()[:32]


@functools.lru_cache(maxsize=None)
def _compiler_identity(cc) -> str:
    """The compiler's path and its --version banner: another compiler builds another library."""
    path = shutil.which(cc) or cc
    banner = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout
    return f"{path}\n{banner}"


class CModel:
    """ctypes access to NAME_model.c: calls by kernel name with numpy in, numpy out. The runtime
    parameters (NAME_params) are a flat vector in Model.runtime order, given in their place as the
    first input or left out (then `self.params`, default the spec's values)."""

    def __init__(self, lib_path, kernels, real="double"):
        from ..sim.cstructs import model_params_struct
        self.lib = ctypes.CDLL(str(lib_path))
        self.kernels = {k.name: k for k in kernels.kernels if k.public}
        self.prefix = kernels.name
        self.dtype = np.float64 if real == "double" else np.float32
        self.ctype = ctypes.c_double if real == "double" else ctypes.c_float
        self.nq, self.nj = kernels.nq, kernels.nj
        self.runtime = kernels.arm.runtime
        self.params = np.array([v for r in self.runtime for v in r.values], dtype=float)
        self._struct = model_params_struct(kernels.arm, real)
        self._last = None      # (the values' bytes, their NAME_params)

    def _ptr(self, array):
        # numpy's ctypes view (its _as_parameter_ is the data pointer): a third of data_as's
        # cost, which the integrations of `verify` pay a million times
        return array.ctypes

    def params_struct(self, values=None):
        """A NAME_params holding the flat runtime vector `values` (default self.params)."""
        from ..sim.cstructs import set_model_params
        values = self.params if values is None else values
        return set_model_params(self._struct(), self.runtime, np.asarray(values, dtype=float))

    def _kernel_params(self, values):
        """The NAME_params a kernel reads (never writes), built again only when the values
        change: an integration calls the kernels hundreds of thousands of times with the same."""
        values = np.asarray(self.params if values is None else values, dtype=float)
        key = values.tobytes()
        if self._last is None or self._last[0] != key:
            self._last = (key, self.params_struct(values))
        return self._last[1]

    def _arguments(self, k, inputs):
        if k.inputs and k.inputs[0].params and len(inputs) == len(k.inputs) - 1:
            inputs = (None,) + tuple(inputs)
        out, keep = [], []
        for arg, x in zip(k.inputs, inputs):
            if arg.params:
                struct = self._kernel_params(x)
                keep.append(struct)
                out.append(ctypes.byref(struct))
            else:
                array = np.ascontiguousarray(np.asarray(x, dtype=self.dtype).reshape(-1))
                keep.append(array)
                out.append(self._ptr(array))
        return out, keep

    def __call__(self, name, *inputs):
        k = self.kernels[name]
        ins, _keep = self._arguments(k, inputs)
        outs = [np.zeros(max(a.size, 1), dtype=self.dtype) for a in k.outputs]
        getattr(self.lib, f"{self.prefix}_{name}")(*ins, *[self._ptr(a) for a in outs])
        shaped = [o[:a.size].reshape(a.rows, a.cols) if a.is_matrix else o[:a.size]
                  for o, a in zip(outs, k.outputs)]
        return shaped[0] if len(shaped) == 1 else tuple(shaped)

    def forward_dynamics(self, q, qd, tau, params=None):
        ins = [np.ascontiguousarray(np.asarray(x, dtype=self.dtype).reshape(-1)) for x in (q, qd, tau)]
        qdd = np.full(self.nq, np.nan, dtype=self.dtype)
        fn = getattr(self.lib, f"{self.prefix}_forward_dynamics")
        fn.restype = ctypes.c_int
        struct = self._kernel_params(params)
        status = fn(ctypes.byref(struct), *[self._ptr(a) for a in ins + [qdd]])
        return status, qdd
