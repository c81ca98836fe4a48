"""The rigorous claims, re-established from the certificate's numbers and the plant file.

Each check returns ``(status, detail)`` with ``status`` one of ``confirmed``, ``refuted`` (a
proven counterexample) or ``not confirmed`` (the check could not decide, or is not implemented
by the re-checker; the detail says which).  The sets are read from the certificate as exact
rationals; the given sets X, U, E are first compared with the plant file (``given_sets``).
The checks live in :mod:`.preimage` (structure and regions), :mod:`.invariance` (the linear
claims, exact) and :mod:`.bounds` (the bounds formed with Arb balls).
"""

from .bounds import e_tilde_sound, intersample, v_inner_sound, w_sound
from .context import CONFIRMED, NOT, REFUTED, Context
from .invariance import cp_invariant, initial_feasibility, pf_nonempty, tube_invariant
from .preimage import e_contains_origin, fl_derivation, given_sets, x0_sound, z_sound

CHECKS = {
    "fl_derivation": fl_derivation,
    "e_contains_origin": e_contains_origin,
    "z_sound": z_sound,
    "x0_sound": x0_sound,
    "w_sound": w_sound,
    "e_tilde_sound": e_tilde_sound,
    "v_inner_sound": v_inner_sound,
    "tube_invariant": tube_invariant,
    "cp_invariant": cp_invariant,
    "pf_nonempty": pf_nonempty,
    "initial_feasibility": initial_feasibility,
    "intersample": intersample,
}

__all__ = ["CHECKS", "Context", "given_sets", "CONFIRMED", "REFUTED", "NOT"]

