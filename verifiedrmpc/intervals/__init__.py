"""Interval layer: two rigorous backends (fast, mpmath), code emission from SymPy, derivative
programs, evaluators with domain checks (DomainError), range bounding."""

from .evaluator import BACKENDS, FORMS, IntervalFunction, interval_function
from .ranges import bound_range, enclose
from .tape import Tape, compile_tape

__all__ = ["BACKENDS", "FORMS", "IntervalFunction", "bound_range", "enclose", "interval_function",
           "Tape", "compile_tape"]
