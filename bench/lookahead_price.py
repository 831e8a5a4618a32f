"""
The charge's terminal price under ``terminal_soc_value: lookahead`` along each bundled route (doc/controller.md 11).

The price over the SOC correction's at every control horizon (100 s), from the oracle's tail past the horizon (the
road itself, fuel injected past its end), as the optimal controller computes it at a solve with a fresh prediction; no
solve is run. Per route and electrical variant: the share of the solves at the full price, at 0, and the quartiles.
``--hold``: the same share with the buffer held while fuel is injected (the loads bought, only the fuel cuts
count; ``lookahead.free_charge_path(draw=False)``), a diagnostic, not an option of the controller. Also the SOC the
buy-nothing path changes by over the window (median).

    python bench/lookahead_price.py [--electrical 48v_bsg_li_ion 24v_lundell_lfp] [--bags bags] [--hold]
"""
from __future__ import annotations

import argparse
import pathlib

import numpy as np

ROUTES = ('vecto_regional_delivery', 'vecto_urban_delivery', 'vecto339_long_haul', 'vecto_long_haul',
          'sodertalje_norrkoping', 'koblenz_trier', 'sodertalje_gothenburg')


def prices(bag: pathlib.Path, electrical: str, draw: bool = True) -> tuple[np.ndarray, np.ndarray]:
    from aux_bringup.closed_loop import read_road
    from aux_controller.factory import apply_electrical, fitted_model, load_settings
    from aux_controller.lookahead import free_charge_path, overflow_share
    from aux_controller.problem import generator_rating, state_bounds
    settings, params = apply_electrical(load_settings(None, terminal_soc_value='lookahead'), fitted_model(), electrical)
    settings = settings.replace(electrical=electrical)
    p, v = settings.problem, settings.supervision
    road = read_road(bag, p.step_s)
    rating = generator_rating(settings)
    b = state_bounds(settings, road.external.ambient_degc)
    every = int(round(v.control_horizon_s / p.step_s))
    out, net = [], []
    for k in range(0, len(road), every):
        tail = road.external.window(k + p.n_steps, p.lookahead_steps, pad_delta=1.0)
        path = free_charge_path(settings, params, rating, tail, p.step_s, draw=draw)
        out.append(1.0 - overflow_share(path, b.x2_min, b.x2_max))
        net.append(path[-1])
    return np.array(out), np.array(net)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--electrical', nargs='+', default=['24v_lundell_lfp', '48v_bsg_li_ion'])
    parser.add_argument('--bags', default='bags', help='directory of the bundled road bags')
    parser.add_argument('--hold', action='store_true', help='the buffer held while fuel is injected (a diagnostic)')
    args = parser.parse_args(argv)
    print('| variant | route | solves | at 1 | at 0 | quartiles | mean | SOC change over the window, median |')
    print('|---|---|---|---|---|---|---|---|')
    for electrical in args.electrical:
        for route in ROUTES:
            x, net = prices(pathlib.Path(args.bags) / route, electrical, draw=not args.hold)
            q = np.percentile(x, [25, 50, 75])
            print(f'| {electrical} | {route} | {len(x)} | {np.mean(x == 1.0):.0%} | {np.mean(x == 0.0):.0%} | '
                  f'{q[0]:.3f} / {q[1]:.3f} / {q[2]:.3f} | {x.mean():.3f} | {np.median(net):+.3f} |')


if __name__ == '__main__':
    main()
