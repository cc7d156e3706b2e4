"""generated/NAME/ holds the emitted code of every robot_specs/NAME.yaml as `flexarm generate`
writes it now. Golden text is compared only where the text is the contract: the headers (the C
and C++ API), the CMake project and the manifest's structure. The kernel bodies (.c, .py) are
compared numerically: generated/'s own files, compiled and imported, must compute what a fresh
generation computes (a CasADi release that reorders operations changes their text, not their
values). After changing the generator, run
`python -m pytest tests/test_generated_dir.py --update-generated` and commit the result."""
from __future__ import annotations

import difflib
import json

import numpy as np
import pytest

from helpers import ALL_SPEC_IDS, CModel, ROOT, compile_shared, import_module, model_of, random_states
from helpers import relative_error
from flexarm.emit import write_atomically
from flexarm.pipeline import render

GENERATED = ROOT / "generated"
GOLDEN_SUFFIXES = (".h", ".hpp", ".txt", ".md")
NUMERIC_AGREEMENT = 1e-12


def _fresh(name):
    return render(model_of(name))


def test_every_bundled_spec_has_a_generated_directory():
    assert sorted(p.name for p in GENERATED.iterdir() if p.is_dir()) == sorted(ALL_SPEC_IDS)


@pytest.mark.parametrize("name", ALL_SPEC_IDS)
def test_generated_contract_text_is_current(name, request):
    files = _fresh(name).files
    target = GENERATED / name
    if request.config.getoption("--update-generated"):
        write_atomically(target, files)
    assert target.is_dir(), f"generated/{name} is missing: run with --update-generated"
    on_disk = {p.name: p.read_bytes() for p in target.iterdir()}
    assert sorted(on_disk) == sorted(files), "file set differs: run with --update-generated"
    for fname, data in files.items():
        if fname.endswith(GOLDEN_SUFFIXES) and on_disk[fname] != data:
            diff = "".join(list(difflib.unified_diff(
                on_disk[fname].decode().splitlines(True), data.decode().splitlines(True),
                f"generated/{name}/{fname}", "now"))[:40])
            pytest.fail(f"generated/{name}/{fname} is stale (run with --update-generated):\n{diff}")
    manifest, fresh = json.loads(on_disk["manifest.json"]), json.loads(files["manifest.json"])
    for key in ("generator", "version", "spec", "real"):
        assert manifest[key] == fresh[key], key
    assert sorted(manifest["files"]) == sorted(fresh["files"])


@pytest.mark.parametrize("name", ALL_SPEC_IDS)
def test_generated_kernels_compute_what_a_fresh_generation_computes(name, tmp_path):
    """generated/NAME's C and Python model, compiled and imported as they are, against the fresh
    generation's Python model, every public kernel at seeded random states."""
    made = _fresh(name)
    for fname, data in made.files.items():
        (tmp_path / fname).write_bytes(data)
    m, target = made.model, GENERATED / name
    c = CModel(compile_shared(target, [f"{name}_model.c"], f"golden_{name}", out=tmp_path), made.kernels)
    old_py = import_module(target / f"{name}_model.py", f"golden_{name}_model")
    new_py = import_module(tmp_path / f"{name}_model.py", f"fresh_{name}_model")
    rng = np.random.default_rng(5)
    for kernel in made.kernels.group("model"):
        if not kernel.public:
            continue
        for q, qd in random_states(m, 5, seed=6):
            args = [m.runtime_defaults if a.params else q if a.name == "q" else
                    qd if a.name == "qd" else rng.standard_normal(a.size) for a in kernel.inputs]
            want = getattr(new_py, kernel.name)(*args)
            for got in (c(kernel.name, *args), getattr(old_py, kernel.name)(*args)):
                for a, b in zip(*(x if isinstance(x, tuple) else (x,) for x in (got, want))):
                    assert relative_error(a, b) < NUMERIC_AGREEMENT, (name, kernel.name)
