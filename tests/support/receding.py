"""Receding-horizon solves along a route, for the solver tests that compare two solvers' plans."""
import numpy as np


def receding_solves(solver, route, n_solves: int, shift: int = 10) -> list:
    """
    ``n_solves`` solves of ``solver`` (an NlpSolver, reset first) along ``route``, ``shift`` steps apart.

    From a cold coolant (60 K above ambient) and SOC 0.55, each from the state the last plan reached, with
    the fallback chain (solve_with_fallback) and the shifted warm start.
    """
    x = np.array([60.0, 0.55])
    out = []
    solver.reset()
    for i in range(n_solves):
        solver.shift_warm_start(shift)
        r = solver.solve_with_fallback(x, route.window(i * shift, solver.n))
        out.append(r)
        x = r.x[shift]
    return out
