"""Long soundness sweep (marker ``slow``; run with ``python -m pytest -m slow``).

The same decorated-enclosure property as ``test_soundness.py`` (containment of the 200-bit
value, or a justified DomainError) with 1000 boxes per emitted function on the fast backend
and 100 on the reference backend, and 400 per hard or domain-crossing expression.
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


@pytest.mark.parametrize("label, expr, region_lo, region_hi", base.HARD + base.DOMAIN,
                         ids=[h[0] for h in base.HARD + base.DOMAIN])
@settings(max_examples=400)
@given(box=base.box_strategy)
def test_hard_and_domain_sweep(label, expr, region_lo, region_hi, box):
    """400 boxes per hard or domain-crossing expression, both backends."""
    base.test_hard_and_domain_expressions_both_backends.hypothesis.inner_test(label, expr, region_lo, region_hi, box)
