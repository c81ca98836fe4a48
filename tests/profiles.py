"""The suite's hypothesis profiles and the example count of each property test.

``default``: derandomized (every run draws the same examples), no deadline; a property test runs
the number of examples it states, ``@settings(max_examples=examples(40))``.

``long`` (environment ``VERIFIEDRMPC_HYPOTHESIS=long``): fresh random draws, and every property
test runs its long count: the ``long=`` count it states (``examples(4, long=40)``, where one
example is costly), else :data:`LONG_FACTOR` times its stated count.  Settings a test states
explicitly override a profile, so the counts go through :func:`examples` and the tests set
nothing the profiles set.
"""

import os

from hypothesis import HealthCheck, settings

__all__ = ["PROFILE", "LONG_FACTOR", "examples", "load"]

#: The profile of this run (``default`` or ``long``).
PROFILE = os.environ.get("VERIFIEDRMPC_HYPOTHESIS", "default")
#: Factor on a test's stated example count under the long profile (unless it states its own).
LONG_FACTOR = 10


def examples(stated, long=None):
    """The examples a property test runs: ``stated`` by default; under the long profile
    ``long``, or :data:`LONG_FACTOR` times ``stated`` when the test gives no long count."""
    if PROFILE == "long":
        return LONG_FACTOR * stated if long is None else long
    return stated


def load():
    """Register both profiles and load the one :data:`PROFILE` names."""
    common = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow])
    settings.register_profile("default", derandomize=True, **common)
    settings.register_profile("long", derandomize=False, **common)
    if PROFILE not in ("default", "long"):
        raise ValueError(f"VERIFIEDRMPC_HYPOTHESIS: expected 'default' or 'long', got {PROFILE!r}")
    settings.load_profile(PROFILE)
