"""Shared fixtures: every bundled spec, its derived model and its independent reference model,
each built once per test session."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

import flexarm

ROOT = Path(__file__).resolve().parents[1]
SPEC_DIR = ROOT / "robot_specs"
SPECS = sorted(SPEC_DIR.glob("*.yaml"))
SPEC_IDS = [p.stem for p in SPECS]


@lru_cache(maxsize=None)
def model_of(name: str):
    return flexarm.derive(flexarm.load_spec(SPEC_DIR / f"{name}.yaml"))


@lru_cache(maxsize=None)
def reference_of(name: str):
    from flexarm.verify.reference import ReferenceModel
    return ReferenceModel(model_of(name).spec)


def pytest_addoption(parser):
    parser.addoption("--update-generated", action="store_true",
                     help="rewrite generated/NAME/ for every bundled spec instead of comparing")


@pytest.fixture(params=SPEC_IDS)
def spec_name(request):
    return request.param


def random_states(model, count=50, seed=0):
    """Seeded (q, qd) pairs: joint angles over the whole circle, elastic coordinates scaled so
    tip deflections stay a few per cent of the beam length, rates of order one."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = np.concatenate([rng.uniform(-np.pi, np.pi, model.nj), 0.02 * rng.standard_normal(model.ne)])
        qd = rng.standard_normal(model.n)
        yield q, qd


def relative_error(actual, expected):
    """||actual - expected|| / ||expected|| (Frobenius); absolute where expected is zero."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    scale = np.linalg.norm(expected)
    return np.linalg.norm(actual - expected) / (scale if scale > 0 else 1.0)
