"""Symbolic layer: Lie derivatives, relative degree, T, M, Hessians, b, R, u(x, v), T^-1; exact A, B."""

from .linearization import (BranchCondition, Linearization, brunovsky_matrices, closed_form_inverse,
                            discretize_brunovsky, invert_for, is_identically_zero, lie_derivative, linearize,
                            quadratic_inverses, region_samples, relative_degree)
from .printed import compare_printed

__all__ = ["compare_printed", "BranchCondition", "Linearization", "brunovsky_matrices", "closed_form_inverse",
           "discretize_brunovsky", "invert_for", "is_identically_zero", "lie_derivative", "linearize",
           "quadratic_inverses", "region_samples", "relative_degree"]
