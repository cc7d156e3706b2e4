"""generated/NAME/ holds the emitted code of every robot_specs/NAME.yaml, byte for byte what
`flexarm generate` writes now. After changing the generator, run
`python -m pytest tests/test_generated_dir.py --update-generated` and commit the result."""
from __future__ import annotations

import difflib

import pytest

from conftest import ROOT, SPEC_IDS, model_of
from flexarm.emit import render, write_atomically
from flexarm.lower import lower

GENERATED = ROOT / "generated"


def test_every_bundled_spec_has_a_generated_directory():
    assert sorted(p.name for p in GENERATED.iterdir() if p.is_dir()) == sorted(SPEC_IDS)


@pytest.mark.parametrize("name", SPEC_IDS)
def test_generated_code_is_current(name, request):
    files = render(lower(model_of(name)))
    target = GENERATED / name
    if request.config.getoption("--update-generated"):
        write_atomically(target, files)
    assert target.is_dir(), f"generated/{name} is missing: run with --update-generated"
    on_disk = {p.name: p.read_bytes() for p in target.iterdir()}
    assert sorted(on_disk) == sorted(files), "file set differs: run with --update-generated"
    for fname, data in files.items():
        if on_disk[fname] != data:
            diff = "".join(list(difflib.unified_diff(
                on_disk[fname].decode().splitlines(True), data.decode().splitlines(True),
                f"generated/{name}/{fname}", "now"))[:40])
            pytest.fail(f"generated/{name}/{fname} is stale (run with --update-generated):\n{diff}")
