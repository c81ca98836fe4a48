"""Testing support for users' own plants: the pytest plugin and hypothesis strategies.

* :mod:`.plugin` — ``pytest --vr-plant my_plant.toml`` runs the soundness property suite
  (:mod:`.suite`, checks in :mod:`.properties`) on a plant; loaded through the ``pytest11``
  entry point ``verifiedrmpc``.
* :mod:`.strategies` — hypothesis strategies for boxes, plant states, estimation errors and
  inputs (``from verifiedrmpc.testing.strategies import boxes, plant_states``).

Nothing is imported here: the plugin module is loaded at every pytest start-up, so this package
stays free of hypothesis and of the numerical stack until a plant is asked for.  See
``docs/testing.md``.
"""

__all__ = []
