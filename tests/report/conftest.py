import pytest


@pytest.fixture(scope="session")
def small_certificate():
    """A real certificate of the default plant with a small campaign (in-process)."""
    from proofs_checks import certify

    from ..conftest import design_of
    d = design_of("manipulator")
    return certify(d.plant, runs=3, steps=12, seed=0, workers=1, design=d, campaign_progress=False)
