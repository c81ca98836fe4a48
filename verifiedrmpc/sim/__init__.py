"""Simulation layer: the true plant under zero-order hold, estimation-error strategies, closed-loop runs."""

from .noise import STRATEGIES, NoiseStrategy
from .plant import TruePlant
from .simulate import initial_state, run_closed_loop, simulate, trace_json

__all__ = ["STRATEGIES", "NoiseStrategy", "TruePlant", "initial_state", "run_closed_loop", "simulate", "trace_json"]
