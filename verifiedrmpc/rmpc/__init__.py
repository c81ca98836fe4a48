"""RMPC layer: the offline design of Algorithm 1 (K, Q_f, Z, X0, the global sets, C_p, P_f), the
online step (reach chain, tightened constraints with nesting and capping, QP, rigorous plan
check, fallback) and the QP."""

from .controller import Controller, StepInfo
from .design import (LinearDesign, extended_state_matrices, linear_design, lqr_gain, terminal_weight,
                     transition_matrices)
from .offline import DESIGN_SET_KEYS, Design, design, margin_table
from .plan import PlanCheck, check_plan
from .qp import CondensedMPC, QPResult

__all__ = ["Controller", "StepInfo", "Design", "design", "margin_table", "DESIGN_SET_KEYS",
           "LinearDesign", "extended_state_matrices", "linear_design", "lqr_gain", "terminal_weight",
           "transition_matrices", "PlanCheck", "check_plan", "CondensedMPC", "QPResult"]
