"""Stage 4: `emit(kernels, outdir)`. Renders the Jinja2 templates of `templates/` with a data-only
context (strings, numbers, lists), formats the C with the pinned clang-format, and writes the
output directory atomically (output.py: rendered into a temporary sibling directory, swapped with
OUTDIR in one step once complete).

Output is deterministic: no timestamps, spec order everywhere, `manifest.json` with sorted keys.
"""
from __future__ import annotations

import functools
import hashlib
import json
import subprocess
from pathlib import Path

import jinja2

from ..version import __version__
from ..cache import cache_root, read_entry, write_entry, write_file_atomically
from ..errors import FlexarmError
from ..model.arm_data import SPATIAL_TASK_NAMES
from .api import api_context
from .control import control_context
from .printer import (C_SECTION_OPERATIONS, PY_MATH_NAMES, RealType, c_arguments,
                      c_array_declaration, c_sections, c_statements, py_statements,
                      signature_comment)

PACKAGE = Path(__file__).resolve().parents[1]


def resource_dir(name: str) -> Path:
    """A data folder of flexarm: inside the installed package (a wheel), or at the top of the
    source tree (an editable install, or the checkout itself)."""
    for candidate in (PACKAGE / name, PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FlexarmError(f"flexarm's {name}/ is missing (looked in {PACKAGE} and {PACKAGE.parent}): "
                       "the installation is incomplete; reinstall flexarm")


# template -> output file ({name} is the spec's name)
TEMPLATES = {
    "model.h.jinja": "{name}_model.h",
    "model.c.jinja": "{name}_model.c",
    "verify.h.jinja": "{name}_verify.h",
    "verify.c.jinja": "{name}_verify.c",
    "model.py.jinja": "{name}_model.py",
    "model.hpp.jinja": "{name}_model.hpp",
    "control.h.jinja": "{name}_control.h",
    "control.c.jinja": "{name}_control.c",
    "control.py.jinja": "{name}_control.py",
    "CMakeLists.txt.jinja": "CMakeLists.txt",
    "example_main.c.jinja": "example_main.c",
    "README.md.jinja": "README.md",
}
MODEL_TEMPLATES = ("model.h.jinja", "model.c.jinja", "model.py.jinja", "model.hpp.jinja")
# runtime_c/ files the emitted code needs, copied verbatim
RUNTIME_FILES = ("flexarm_real.h", "flexarm_linalg.h", "flexarm_rk4.h", "flexarm_filter.h",
                 "flexarm_trajectory.h", "flexarm_so3.h", "flexarm_control.h", "flexarm_control.c")
# the package's Python controller library, copied verbatim beside NAME_control.py, and the
# status table it reads
PYTHON_CONTROLLER = ("controller.py", "flexarm_controller.py")
PYTHON_STATUS = ("status.py", "flexarm_status.py")
C_SUFFIXES = (".c", ".h", ".hpp")


class _TemplateCache(jinja2.FileSystemBytecodeCache):
    """Compiled templates in the cache directory, keyed by each template's source checksum:
    compiling the templates was two thirds of the time of generating a small arm (0.10 of
    0.15 s). Nothing read back is trusted: each file is the sha256 of jinja's bucket bytes, then
    those bytes; a file that does not match or does not load (truncated, corrupted, another
    jinja's) is ignored, so the template is compiled again and the file rewritten (atomically).
    A cache that cannot be read or written costs only the compile time."""

    def __init__(self, directory):
        super().__init__(directory, pattern="flexarm-%s.jinja2")

    def load_bytecode(self, bucket):
        import hashlib
        import types
        try:
            with open(self._get_cache_filename(bucket), "rb") as f:
                data = f.read()
        except OSError:
            return
        if len(data) <= 32 or hashlib.sha256(data[32:]).digest() != data[:32]:
            return
        try:
            bucket.bytecode_from_string(data[32:])
        except Exception:         # anything jinja's unpickling or unmarshalling may raise
            bucket.reset()
        if not isinstance(bucket.code, (types.CodeType, type(None))):
            bucket.reset()

    def dump_bytecode(self, bucket):
        payload = bucket.bytecode_to_string()
        try:     # a cache that cannot be written costs only the compile
            write_file_atomically(self._get_cache_filename(bucket),
                                  hashlib.sha256(payload).digest() + payload)
        except OSError:
            pass


def _template_cache():
    directory = cache_root() / "templates"
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return _TemplateCache(str(directory))


def environment() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(resource_dir("templates"))),
                              undefined=jinja2.StrictUndefined, trim_blocks=True,
                              lstrip_blocks=True, keep_trailing_newline=True, autoescape=False,
                              bytecode_cache=_template_cache())


def _eigen_name(arg) -> str:
    names = {("NQ",): "VectorQ", ("NQ", "NQ"): "MatrixQ", ("3",): "Vector3", ("3", "NJ"): "Matrix3J",
             ("3", "NE"): "Matrix3E", ("NJ",): "VectorJ", ("NJ", "NP"): "MatrixJP",
             ("2*NB",): "VectorTips", ("5*NB",): "VectorTips", ("2*NQ",): "VectorX", ("1",): "Vector1",
             ("NP",): "VectorP", ("4", "4"): "Matrix4", ("6", "NJ"): "Matrix6J",
             ("6", "NE"): "Matrix6E"}
    return names[tuple(arg.dims)]


def _eigen_types(kernels):
    seen = {}
    for k in kernels:
        for arg in k.inputs + k.outputs:
            if not arg.params:
                seen.setdefault(_eigen_name(arg), arg)
    out = []
    for name, arg in seen.items():
        # Eigen requires column-major storage for compile-time column vectors
        out.append({"name": name, "rows": arg.rows, "cols": arg.cols,
                    "options": ", Eigen::RowMajor" if arg.cols != 1 or arg.rows == 1 else ""})
    return out


def _function_context(kernel, prefix, real: RealType, section_operations):
    head = f"void {prefix}_{kernel.name}({', '.join(c_arguments(kernel, prefix, real)) or 'void'})"
    py_prelude = [f"{a.name} = _params_vector({a.name})" if a.params else
                  f'{a.name} = _vector({a.name}, {a.size}, "{a.name}")' for a in kernel.inputs]
    returns = [f"_matrix({a.name}, {a.rows}, {a.cols})" if a.is_matrix else f"np.array({a.name})"
               for a in kernel.outputs]
    py_return = returns[0] if len(returns) == 1 else "(" + ", ".join(returns) + ")"
    cpp_args = [f"const Params &{a.name}" if a.params else f"const {_eigen_name(a)} &{a.name}"
                for a in kernel.inputs]
    call_args = [f"&{a.name}" if a.params else f"{a.name}.data()" for a in kernel.inputs]
    if len(kernel.outputs) == 1:
        out = kernel.outputs[0]
        cpp_return = _eigen_name(out)
        cpp_body = [f"{cpp_return} {out.name};",
                    f"{prefix}_{kernel.name}({', '.join(call_args + [out.name + '.data()'])});",
                    f"return {out.name};"]
    else:
        cpp_return = "void"
        cpp_args += [f"{_eigen_name(a)} &{a.name}" for a in kernel.outputs]
        cpp_body = [f"{prefix}_{kernel.name}({', '.join(call_args + [a.name + '.data()' for a in kernel.outputs])});"]
    sectioned = c_sections(kernel, real, prefix, section_operations)
    sections = [{"comment": f"{kernel.name}, section {k + 1} of {len(sectioned[0])}",
                 "c_definition_head": section_head, "c_body": section_body}
                for k, (section_head, section_body) in enumerate(sectioned[0])] if sectioned else []
    comment = signature_comment(kernel)
    return {
        "name": kernel.name,
        "comment": comment,
        "c_comment": f"{comment} {kernel.n_operations} arithmetic operations.",
        "c_sections": sections,
        "c_prototype": head,
        "c_definition_head": head if kernel.public else "static " + head,
        "c_body": sectioned[1] if sectioned else c_statements(kernel, real),
        "py_name": kernel.name if kernel.public else "_" + kernel.name,
        "py_args": ", ".join(a.name for a in kernel.inputs),
        "py_prelude": py_prelude,
        "py_body": py_statements(kernel),
        "py_failed": [f"{a.name} = [_NAN] * {a.size}" for a in kernel.outputs],
        "py_return": py_return,
        "cpp_return": cpp_return,
        "cpp_args": ", ".join(cpp_args),
        "cpp_body": cpp_body,
    }


# Characters a file name keeps in the banner; every other one is percent-encoded (UTF-8), so the
# name can close no comment, docstring or string and start no line in any emitted language (C,
# C++, Python, CMake, JSON, XML): no quote, backslash, '*', '#', '$', '<', '&' or control character.
_COMMENT_SAFE = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789._-+=,@")


def comment_safe(text: str) -> str:
    """`text` for a comment or docstring of any emitted language: 'a b"c.yaml' -> 'a%20b%22c.yaml'."""
    return "".join(ch if ch in _COMMENT_SAFE else "".join(f"%{b:02X}" for b in ch.encode("utf-8"))
                   for ch in text)


def _c_file_functions(functions):
    # C defines a long kernel's sections (printer.c_sections) before the kernel itself
    return [c for f in functions for c in f["c_sections"] + [f]]


def build_context(ks, real: RealType, section_operations=C_SECTION_OPERATIONS, defaults=None) -> dict:
    arm, prefix = ks.arm, ks.name
    model_kernels, verify_kernels = ks.group("model"), ks.group("verify")
    functions = [_function_context(k, prefix, real, section_operations) for k in model_kernels]
    verify_functions = [_function_context(k, prefix, real, section_operations) for k in verify_kernels]
    c_functions = _c_file_functions(functions)
    c_verify_functions = _c_file_functions(verify_functions)
    fd = ks.kernel("forward_dynamics_kernel")
    fd_args = [c_array_declaration(a, prefix, real, True) for a in fd.inputs] + \
        [c_array_declaration(fd.outputs[0], prefix, real, False)]
    context = control_context(arm, real, defaults)
    context.update(api_context(prefix, real))
    context.update({
        "name": ks.name,
        "prefix": prefix,
        "fd_route": ks.forward_dynamics.description,
        "kernel_routes": {name: r.description for name, r in (
            ("mass_matrix", ks.mass_matrix), ("bias", ks.bias), ("gravity", ks.gravity)) if r},
        "P": prefix.upper(),
        "guard": f"{prefix.upper()}_MODEL_H",
        "banner": f"Generated by flexarm {__version__} from {comment_safe(arm.source)} (spec sha256 "
                  f"{arm.spec_sha256[:16]}). Do not edit: regenerate with `flexarm generate`.",
        "real": real.name,
        "nq": arm.nq, "nj": arm.nj, "ne": arm.ne, "np": arm.np, "nb": arm.nb,
        "nr": sum(r.size for r in arm.runtime),
        "py_params_items": ", ".join(
            f'*_vector(p.{r.field}, {r.size}, "p.{r.field}")' if r.components else
            f"float(p.{r.field})" for r in arm.runtime),
        "runtime": [{"key": r.key, "field": r.field, "size": r.size, "doc": r.doc,
                     "components": list(r.components),
                     "c_values": [real.literal(v) for v in r.values],
                     "py_values": [repr(float(v)) for v in r.values]} for r in arm.runtime],
        "coordinate_macros": list(arm.coordinate_macros),
        "parameter_macros": [("P_" + n.upper().replace(".", "_"), i)
                             for i, n in enumerate(arm.parameter_names)],
        "parameter_names": list(arm.parameter_names),
        "functions": [f for f, k in zip(functions, model_kernels) if k.public],
        "all_functions": functions,
        "c_functions": c_functions,
        "c_sectioned": len(c_functions) > len(functions),
        "verify_functions": verify_functions,
        "c_verify_functions": c_verify_functions,
        "c_verify_sectioned": len(c_verify_functions) > len(verify_functions),
        "fd_args": ", ".join(fd_args),
        "math_names": ", ".join(PY_MATH_NAMES),
        "eigen_types": _eigen_types([k for k in model_kernels if k.public]),
        "c_headers": [f"{prefix}_model.h", f"{prefix}_control.h", f"{prefix}_verify.h",
                      f"{prefix}_model.hpp", *(f for f in RUNTIME_FILES if f.endswith(".h"))],
        "redundant": arm.task.redundant,
        "task_names": list(arm.task.names), "task_rows_list": list(arm.task.rows),
        "planar": arm.planar,
        "rigid_pose_function": "rigid_tip_pose" if arm.planar else "rigid_tip_transform",
        "twist_rows": [(name.upper(), k) for k, name in enumerate(SPATIAL_TASK_NAMES)],
    })
    if arm.example is not None:      # example_main.c: its move and gains (ArmData.example)
        ex = arm.example
        context.update({
            "example_start": ", ".join(real.literal(v) for v in ex.start),
            "example_end": ", ".join(real.literal(v) for v in ex.end),
            "example_move": real.literal(ex.move_time),
            "example_substeps": ex.substeps,
            "example_duration": real.literal(ex.move_time + 1.0),
            "example_Kp": ", ".join(real.literal(v) for row in ex.Kp for v in row),
            "example_Kd": ", ".join(real.literal(v) for row in ex.Kd for v in row),
        })
    return context


def clang_format_executable() -> str:
    import clang_format
    return clang_format.get_executable("clang-format")


def format_c(files: dict) -> dict:
    """Every C, C++ and header file of `files` through clang-format with flexarm's style
    (templates/flexarm.clang-format): one formatter, one checked-in style, one pinned version.
    A file formatted before (the same text, name suffix, style and formatter) is read back from
    the cache; the others go through one clang-format process, in place in a private folder (a
    process per file was half the time of generating a small arm)."""
    import tempfile
    style = resource_dir("templates") / "flexarm.clang-format"
    style_text = style.read_bytes()
    keys = {name: _format_key(name, data, style_text) for name, data in files.items()
            if name.endswith(C_SUFFIXES)}
    out = dict(files)
    todo = []
    for name, key in keys.items():
        stored = read_entry(FORMAT_CACHE_KIND, key)
        if isinstance(stored, str):
            out[name] = stored.encode()
        else:
            todo.append(name)
    if not todo:
        return out
    with tempfile.TemporaryDirectory(prefix="flexarm-format-") as folder:
        for name in todo:
            (Path(folder) / name).write_bytes(files[name])
        result = subprocess.run([clang_format_executable(), f"--style=file:{style}", "-i", *todo],
                                cwd=folder, capture_output=True)
        if result.returncode != 0:
            raise FlexarmError(f"clang-format failed: {result.stderr.decode()[-2000:]}")
        for name in todo:
            out[name] = (Path(folder) / name).read_bytes()
            write_entry(FORMAT_CACHE_KIND, keys[name], out[name].decode())
    return out


FORMAT_CACHE_KIND = "formatted"


@functools.lru_cache(maxsize=1)
def _formatter_version() -> str:
    from importlib.metadata import version
    return version("clang-format")


def _format_key(name, data: bytes, style: bytes) -> str:
    """What clang-format's output depends on: the text, the language (from the name's suffix),
    the style file's text and the formatter's version (pinned in pyproject.toml)."""
    digest = hashlib.sha256()
    for part in (Path(name).suffix.encode(), style, _formatter_version().encode(), data):
        digest.update(hashlib.sha256(part).digest())
    return digest.hexdigest()


def render(ks, real: str = "double", section_operations: int = C_SECTION_OPERATIONS,
           defaults=None, model_only: bool = False) -> dict:
    """{file name: bytes} of every output file, manifest included. C kernels longer than
    `section_operations` are emitted in sections (printer.c_sections). `defaults` are the
    controller's (flexarm.tuning.defaults.ControllerDefaults); model_only renders the model's
    files alone (a simulated plant needs no controller, and so no defaults)."""
    real_type = RealType(real)
    context = build_context(ks, real_type, section_operations, None if model_only else defaults)
    env = environment()
    files = {}
    for template, pattern in TEMPLATES.items():
        if model_only and template not in MODEL_TEMPLATES:
            continue
        files[pattern.format(name=ks.name)] = env.get_template(template).render(context).encode()
    runtime = resource_dir("runtime_c")
    for name in RUNTIME_FILES:
        files[name] = (runtime / name).read_bytes()
    files[PYTHON_CONTROLLER[1]] = (PACKAGE / PYTHON_CONTROLLER[0]).read_bytes()
    files[PYTHON_STATUS[1]] = (PACKAGE / PYTHON_STATUS[0]).read_bytes()
    files = format_c(files)
    manifest = {
        "generator": "flexarm",
        "version": __version__,
        "spec": {"name": ks.name, "source": ks.arm.source, "sha256": ks.arm.spec_sha256},
        # the runtime parameters: their spec key, NAME_params member, components and defaults
        "runtime": [r.to_json() for r in ks.arm.runtime],
        "real": real,
        "files": {name: hashlib.sha256(data).hexdigest() for name, data in sorted(files.items())},
    }
    files["manifest.json"] = (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode()
    return files

