"""
How fast this machine is, on work that does not depend on the project's code (wired into ``make bench``).

The benchmarks' absolute figures (a solve in ms, a run's real-time factor) move with the machine: the same
commit's bench solve took 16.0 ms on the machine of 15 December 2026 and 66 ms on that of 17 December
(doc/controller.md, section 16). These reference figures are printed beside them so that two `make bench`
outputs can be put on one scale: a figure divided by the ratio of the references.
"""
from __future__ import annotations

import os
import statistics
import time

import casadi as ca
import numpy as np


def _median_s(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_machine(repeats: int = 7) -> dict:
    a = np.random.default_rng(0).standard_normal((256, 256))
    x = ca.SX.sym('x', 2)
    u = ca.SX.sym('u', 3)
    expr = x
    for _ in range(50):   # a fixed expression of about the size of one stage's RK4 step
        expr = expr + 0.01 * ca.vertcat(ca.exp(-expr[0]) * u[0] ** 3 - u[1] * expr[1], u[2] - expr[1] ** 2)
    f = ca.Function('f', [x, u], [expr]).map(600)
    xv, uv = np.full((2, 600), 0.5), np.full((3, 600), 0.5)
    return {
        'python_loop_1e7_ms': 1e3 * _median_s(lambda: sum(range(10 ** 7)), repeats),
        'numpy_matmul_256_ms': 1e3 * _median_s(lambda: [a @ a for _ in range(20)], repeats) / 20,
        'casadi_sx_map600_ms': 1e3 * _median_s(lambda: [f(xv, uv) for _ in range(20)], repeats) / 20,
        'cpu_count': os.cpu_count(),
        'load_average_1min': os.getloadavg()[0],
    }


if __name__ == '__main__':
    for key, value in bench_machine().items():
        print(f'{key}: {value}')
