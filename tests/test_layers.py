"""The package's layers (issue 27, item 6): its import graph has no cycle, the model knows nothing
of the tuning, the simulation or the pipeline, and the command line loads the heavy libraries only
for the work that needs them.

The graph is read from the sources (every `import` and `from ... import` of flexarm's modules,
those inside functions too: a deferred import is still a dependency), not from what one run
happened to import."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import flexarm

PACKAGE = Path(flexarm.__file__).resolve().parent


def module_name(path: Path) -> str:
    parts = ["flexarm", *path.relative_to(PACKAGE).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py")}


def resolve(name: str):
    """The package module `name` is, or the module that defines it (a function's name)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def imports_of(module: str) -> set:
    """The flexarm modules `module` imports, anywhere in its source."""
    path = MODULES[module]
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = ".".join(package[:len(package) - node.level + 1]) if node.level else ""
            origin = ".".join(p for p in (base, node.module or "") if p)
            targets = [f"{origin}.{a.name}" if f"{origin}.{a.name}" in MODULES else origin
                       for a in node.names]
        else:
            continue
        found |= {resolve(t) for t in targets if t.split(".")[0] == "flexarm"} - {None, module}
    return found


GRAPH = {m: imports_of(m) for m in MODULES}


def cycles(graph) -> list:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_graph_reader_sees_cycles_and_deferred_imports():
    # the reader itself, on a known graph and on a known deferred import of the package
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []
    assert "flexarm.tuning.defaults" in GRAPH["flexarm.pipeline"]      # inside default_gains()
    assert "flexarm.model.derive" in GRAPH["flexarm.model"]
    assert len(MODULES) > 80


def test_the_package_import_graph_has_no_cycle():
    assert cycles(GRAPH) == []


def reachable(start: str) -> set:
    seen, todo = set(), [start]
    while todo:
        for m in GRAPH[todo.pop()]:
            if m not in seen:
                seen.add(m)
                todo.append(m)
    return seen


# the stages below each layer may not import it (the pipeline composes them; nothing reaches up)
FORBIDDEN = {
    "flexarm.spec": ("flexarm.model", "flexarm.lower", "flexarm.emit", "flexarm.tuning",
                     "flexarm.pipeline", "flexarm.sim", "flexarm.verify", "flexarm.cli"),
    "flexarm.model": ("flexarm.lower", "flexarm.emit", "flexarm.tuning", "flexarm.pipeline",
                      "flexarm.sim", "flexarm.verify", "flexarm.cli", "flexarm.fmu"),
    "flexarm.lower": ("flexarm.emit", "flexarm.tuning", "flexarm.pipeline", "flexarm.sim",
                      "flexarm.verify", "flexarm.cli"),
    "flexarm.emit": ("flexarm.tuning", "flexarm.pipeline", "flexarm.sim", "flexarm.verify",
                     "flexarm.cli"),
    "flexarm.pipeline": ("flexarm.sim", "flexarm.verify", "flexarm.cli", "flexarm.fmu"),
}


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_no_layer_reaches_up(layer):
    def inside(m, package):
        return m == package or m.startswith(package + ".")

    offending = {}
    for m in (m for m in MODULES if inside(m, layer)):
        bad = sorted(t for t in reachable(m) if any(inside(t, f) for f in FORBIDDEN[layer]))
        if bad:
            offending[m] = bad
    assert offending == {}


LOADED = """
import sys
{setup}
print(sorted(n for n in {names!r} if n in sys.modules))
print(sorted(n for n in sys.modules if n.startswith(("flexarm.tuning", "flexarm.sim", "flexarm.pipeline"))))
"""


def loaded_after(setup: str, names=("sympy", "scipy", "casadi")):
    out = subprocess.run([sys.executable, "-c", LOADED.format(setup=setup, names=names)],
                         capture_output=True, text=True, check=True).stdout.splitlines()
    return ast.literal_eval(out[-2]), ast.literal_eval(out[-1])    # after what setup printed


def test_importing_the_model_imports_no_tuning_simulation_or_pipeline():
    _, later_stages = loaded_after("import flexarm.model\nflexarm.model.derive")
    assert later_stages == []


@pytest.mark.parametrize("argv", [["--help"], ["generate", "--help"], ["simulate", "--help"],
                                  ["check", "--help"], ["sweep", "--help"], ["tune", "--help"],
                                  ["verify", "--help"], ["fmu", "--help"], ["identify", "--help"],
                                  ["import-urdf", "--help"], ["--version"]])
def test_help_loads_no_sympy_scipy_or_casadi(argv):
    heavy, _ = loaded_after(f"from flexarm.cli import main\nassert main({argv!r}) == 0")
    assert heavy == []


def test_a_derivation_leaves_sympy_unloaded():
    # the model is built over CasADi; the readable sympy model waits for its first use
    heavy, _ = loaded_after("import flexarm\nflexarm.derive(flexarm.load_spec("
                            f"{str(PACKAGE.parent / 'robot_specs' / 'pendulum.yaml')!r}))",
                            names=("sympy",))
    assert heavy == []
