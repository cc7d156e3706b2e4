"""ctypes access to an emitted, compiled NAME_model.c (and NAME_verify.c): every kernel by name,
numpy in and out."""
from __future__ import annotations

import ctypes
import subprocess
from pathlib import Path

import numpy as np

STRICT = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]


def compile_shared(outdir, sources, name, flags=(), cc="cc", out=None):
    """Compile `sources` (in outdir) into a shared library with the strict flags, written into
    `out` (default: outdir); returns its path."""
    outdir = Path(outdir)
    lib = Path(out or outdir) / f"lib{name}.so"
    cmd = [cc, *STRICT, *flags, "-shared", "-fPIC", "-I", str(outdir),
           *[str(outdir / s) for s in sources], "-o", str(lib), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return lib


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

    def _ptr(self, array):
        return array.ctypes.data_as(ctypes.POINTER(self.ctype))

    def params_struct(self, values=None):
        """A NAME_params holding the flat runtime vector `values` (default self.params)."""
        from ..sim.cstructs import set_model_params
        values = self.params if values is None else values
        return set_model_params(self._struct(), self.runtime, np.asarray(values, dtype=float))

    def _arguments(self, k, inputs):
        if k.inputs and k.inputs[0].params and len(inputs) == len(k.inputs) - 1:
            inputs = (None,) + tuple(inputs)
        out, keep = [], []
        for arg, x in zip(k.inputs, inputs):
            if arg.params:
                struct = self.params_struct(x)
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
        struct = self.params_struct(params)
        status = fn(ctypes.byref(struct), *[self._ptr(a) for a in ins + [qdd]])
        return status, qdd
