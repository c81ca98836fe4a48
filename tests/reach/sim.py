"""High-accuracy simulation of a plant for the reach tests (SciPy DOP853, two tolerances).

``simulate`` integrates ``x' = f(x) + G(x) u + d`` under piecewise-constant ``u`` and ``d`` at
``rtol = 1e-12`` and again at ``rtol = 1e-10``; the difference of the two (times 10, plus a
floor) is returned as the error bound the containment checks subtract, so a check can only
pass when the simulated point is inside the enclosure by more than its own error.
"""

import numpy as np
import sympy
from scipy.integrate import solve_ivp

RTOL, RTOL_CHECK = 1e-12, 1e-10


class Simulator:
    def __init__(self, plant):
        self.plant = plant
        u = sympy.Matrix(plant.inputs)
        F = plant.f + plant.G * u
        self._F = sympy.lambdify((list(plant.states), list(plant.inputs)), list(F), "numpy")
        self.n, self.m = plant.n, plant.m

    def field(self, u, d=None):
        d = np.zeros(self.n) if d is None else np.asarray(d, dtype=float)
        return lambda t, x: np.asarray(self._F(x, u), dtype=float) + d

    def run(self, x0, inputs, tau, disturbances=None, dense_points=0):
        """States at the sample times for a list of per-period inputs (and per-period, possibly
        piecewise lists of disturbances); returns (samples, error bounds, intermediate points)."""
        x = np.asarray(x0, dtype=float)
        x_chk = x.copy()
        samples, errors, between = [x.copy()], [np.zeros(self.n)], []
        for k, u in enumerate(inputs):
            pieces = [None] if disturbances is None else disturbances[k]
            for p, d in enumerate(pieces):
                t0, t1 = tau * p / len(pieces), tau * (p + 1) / len(pieces)
                sol = solve_ivp(self.field(u, d), (t0, t1), x, method="DOP853", rtol=RTOL, atol=1e-15,
                                dense_output=dense_points > 0)
                chk = solve_ivp(self.field(u, d), (t0, t1), x_chk, method="DOP853", rtol=RTOL_CHECK, atol=1e-13)
                if dense_points:
                    for t in np.linspace(t0, t1, dense_points + 1)[1:]:
                        between.append((k, sol.sol(t)))
                x, x_chk = sol.y[:, -1], chk.y[:, -1]
            samples.append(x.copy())
            errors.append(10 * np.abs(x - x_chk) + 1e-13 * (1 + np.abs(x)))
        return samples, errors, between


def inside(box, x, err):
    """``x ± err`` inside the Box (with the error margin against us)."""
    return bool(np.all(np.asarray(box.lower) <= x - err) and np.all(x + err <= np.asarray(box.upper)))
