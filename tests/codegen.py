"""Test helpers for emitted code: generate, compile with strict flags, load with ctypes or import."""
from __future__ import annotations

import ctypes
import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np

from flexarm.emit import emit
from flexarm.lower import lower

STRICT = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]


def eigen_include() -> str:
    """Eigen headers from the pip cmeel-eigen wheel (or Debian's libeigen3-dev)."""
    for candidate in [Path(sys.prefix) / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
                      / "site-packages" / "cmeel.prefix" / "include" / "eigen3",
                      Path("/usr/include/eigen3")]:
        if (candidate / "Eigen" / "Core").is_file():
            return str(candidate)
    import cmeel  # noqa: F401  (installed with cmeel-eigen)
    root = Path(cmeel.__file__).resolve().parents[1] / "cmeel.prefix" / "include" / "eigen3"
    return str(root)


def generate(model, outdir, real="double"):
    emit(lower(model), outdir, real=real)
    return Path(outdir)


def compile_shared(outdir, sources, name, flags=(), cc="cc"):
    """Compile `sources` (in outdir) into a shared library with the strict flags; returns its path."""
    outdir = Path(outdir)
    lib = outdir / f"lib{name}.so"
    cmd = [cc, *STRICT, *flags, "-shared", "-fPIC", "-I", str(outdir),
           *[str(outdir / s) for s in sources], "-o", str(lib), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return lib


def import_module(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class CModel:
    """ctypes access to NAME_model.c: calls by kernel name with numpy in, numpy out."""

    def __init__(self, lib_path, kernels, real="double"):
        self.lib = ctypes.CDLL(str(lib_path))
        self.kernels = {k.name: k for k in kernels.kernels if k.public}
        self.prefix = kernels.name
        self.dtype = np.float64 if real == "double" else np.float32
        self.ctype = ctypes.c_double if real == "double" else ctypes.c_float
        self.nq, self.nj = kernels.nq, kernels.nj

    def _ptr(self, array):
        return array.ctypes.data_as(ctypes.POINTER(self.ctype))

    def __call__(self, name, *inputs):
        k = self.kernels[name]
        ins = [np.ascontiguousarray(np.asarray(x, dtype=self.dtype).reshape(-1)) for x in inputs]
        outs = [np.zeros(max(a.size, 1), dtype=self.dtype) for a in k.outputs]
        getattr(self.lib, f"{self.prefix}_{name}")(*[self._ptr(a) for a in ins + outs])
        shaped = [o[:a.size].reshape(a.rows, a.cols) if a.is_matrix else o[:a.size]
                  for o, a in zip(outs, k.outputs)]
        return shaped[0] if len(shaped) == 1 else tuple(shaped)

    def forward_dynamics(self, q, qd, tau):
        ins = [np.ascontiguousarray(np.asarray(x, dtype=self.dtype).reshape(-1)) for x in (q, qd, tau)]
        qdd = np.full(self.nq, np.nan, dtype=self.dtype)
        fn = getattr(self.lib, f"{self.prefix}_forward_dynamics")
        fn.restype = ctypes.c_int
        status = fn(*[self._ptr(a) for a in ins + [qdd]])
        return status, qdd
