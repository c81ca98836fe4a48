"""Long soundness sweep (marker ``slow``; run with ``python -m pytest -m slow``).

The same containment property as ``test_soundness.py`` with 1000 boxes per emitted function
on the fast backend and 100 on the reference backend.
"""

import pytest
from hypothesis import given, settings

from . import test_soundness as base

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("plant, index", base.CASES, ids=base.IDS)
@settings(max_examples=1000)
@given(box=base.box_strategy)
def test_fast_sweep(plant, index, box):
    """1000 boxes per emitted function."""
    base.test_fast_backend_plants.hypothesis.inner_test(plant, index, box)


@pytest.mark.parametrize("plant, index", base.CASES, ids=base.IDS)
@settings(max_examples=100)
@given(box=base.box_strategy)
def test_reference_sweep(plant, index, box):
    """100 boxes per emitted function."""
    base.test_reference_backend_plants.hypothesis.inner_test(plant, index, box)
