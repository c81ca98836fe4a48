"""Reach layer: validated integration, reach sets (eq. 12), the W audit, error sets (eq. 16) and
inner input boxes (eq. 15) — every set of Algorithm 1 that depends on the nonlinear plant.

Start with :func:`compile_plant`, which turns a plant and its linearization into interval
evaluators once; every other function takes that compiled model.
"""

from .audit import WAudit, audit_w, check_w, u_rounding_bound, w_mismatch_at
from .chain import ReachChain, reach_chain
from .error_sets import error_set, r_bar_bound
from .inputs import inner_input_box, verify_inner_box
from .integrate import ReachStep, krawczyk_contract, krawczyk_image, reach_step
from .inverse import InverseEnclosure, inverse_box
from .model import CompiledPlant, compile_plant

__all__ = ["compile_plant", "CompiledPlant", "reach_step", "ReachStep", "reach_chain", "ReachChain",
           "error_set", "r_bar_bound", "inner_input_box", "verify_inner_box", "audit_w", "check_w",
           "WAudit", "w_mismatch_at", "u_rounding_bound", "inverse_box", "InverseEnclosure",
           "krawczyk_contract", "krawczyk_image"]
