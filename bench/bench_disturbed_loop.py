"""
The closed loop on disturbed drives: the map predictor's variants against the oracle (doc/predictor.md, section 8).

    python bench/bench_disturbed_loop.py --bag bags/sodertalje_norrkoping_jam --variant map_no_trust [--json F]

Variants: ``oracle`` (the recorded future), ``map`` (traffic factor and trusted horizon, the
defaults), ``map_no_trust`` (traffic factor, every forecast trusted all the way), ``map_no_traffic``
(neither: the map forecast as before issue #18). The optimal controller with its default settings on
the truth plant, as ``run_route --controller optimal``. Prints one Markdown row: energy, fuel, the
time outside the limits, the fallback time, the coolant and SOC ranges and the final SOC.
"""
from __future__ import annotations

import argparse
import json
import sys

VARIANTS = ('oracle', 'map', 'map_no_trust', 'map_no_traffic')


def run(bag: str, variant: str) -> dict:
    from aux_bringup.closed_loop import read_road, run_closed_loop
    from aux_common.road_bag import read_road_bag
    from aux_controller.factory import load_settings
    from aux_predictor.forecast import MapForecaster
    settings = load_settings(None)
    road = read_road(bag, settings.problem.step_s)
    forecaster, route = None, None
    if variant != 'oracle':
        route = read_road_bag(bag, require_route=True).route
        options = {'map': {}, 'map_no_trust': {'trust': None},
                   'map_no_traffic': {'trust': None, 'traffic': None}}[variant]
        forecaster = MapForecaster(route, dt_s=settings.problem.step_s, **options)
    out = run_closed_loop(road, 'optimal', settings, predictor='oracle' if variant == 'oracle' else 'map',
                          plant='truth', map_route=route, forecaster=forecaster)
    summary = out['summary']
    summary['final_soc'] = float(out['series']['soc'][-1])
    return summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--bag', required=True)
    ap.add_argument('--variant', choices=VARIANTS, required=True)
    ap.add_argument('--json', default=None)
    args = ap.parse_args(argv)
    s = run(args.bag, args.variant)
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(s, f, indent=2, default=float)
    print(f"| {args.bag.rstrip('/').split('/')[-1]} | {args.variant} | {s['energy_from_engine_kwh']:.3f} | "
          f"{s['fuel_l']:.2f} | {s['constraint_violation_s']:.0f} | {s['fallback_s']:.0f} | "
          f"{s['coolant_temp_c']['min']:.1f}-{s['coolant_temp_c']['max']:.1f} | "
          f"{s['soc']['min']:.2f}-{s['soc']['max']:.2f} | {s['final_soc']:.2f} |")
    return 0


if __name__ == '__main__':
    sys.exit(main())
