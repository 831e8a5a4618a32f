"""Benchmarks of aux_predictor: ``bench_predictor()`` returns a flat dict of figures."""
from __future__ import annotations

from aux_predictor.evaluation import DEFAULT_ROUTES, evaluate_route


def load_route_and_trace(name: str):
    """The bundled route and its trace from the road bags' vehicle simulation (what the bags hold)."""
    from aux_plant.routes import load_route
    from aux_plant.vehicle import simulate_route
    route = load_route(name)
    return route, simulate_route(route)


def bench_predictor(routes=DEFAULT_ROUTES, seed: int = 0, every_s: float = 60.0) -> dict[str, float]:
    """Map-matching error and forecast error per horizon on the bundled routes (seeded)."""
    figures: dict[str, float] = {}
    for name in routes:
        route, trace = load_route_and_trace(name)
        res = evaluate_route(route, trace, seed=seed, every_s=every_s)
        for run, fig in res['matching'].items():
            for key, value in fig.items():
                figures[f'{name}.matching.{run}.{key}'] = float(value)
        for h, fig in res['forecast'].items():
            for key, value in fig.items():
                figures[f'{name}.forecast.{h:.0f}s.{key}'] = float(value)
    return figures
