import functools

import pytest

import verifiedrmpc as vr
from verifiedrmpc.reach import compile_plant


@functools.lru_cache(maxsize=None)
def compiled(name, backend="fast"):
    plant = vr.load_plant(name)
    return compile_plant(plant, vr.linearize(plant), backend=backend)


@pytest.fixture(scope="session")
def get_model():
    return compiled
