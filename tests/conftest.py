"""pytest configuration: the --update-generated switch and the bundled-spec fixture (the shared
helpers are in helpers.py)."""
from __future__ import annotations

import pytest

from helpers import SPEC_IDS


def pytest_addoption(parser):
    parser.addoption("--update-generated", action="store_true",
                     help="rewrite generated/NAME/ for every bundled spec instead of comparing")


@pytest.fixture(params=SPEC_IDS)
def spec_name(request):
    return request.param
