"""
The operating points of a results bag (``run_graph --output`` or ``run_route --output``) against the limits.

    python bench/bag_operating_points.py --results DIR [--variant electric|mechanical] [--electrical 48v_bsg_li_ion]
        [--initial-soc 0.55]

From its plant/state messages (doc/predictor.md, section 8): the least coolant flow against the floor, the largest
rise across the engine against its limit and the seconds above it, the generator power against its rating at the
engine speed of the vehicle/state messages, the buffer power against its charge / discharge limits, the SOC at the
end and the SOC-corrected energy of the plant's energy_from_engine_j (the paper's ledger: the engine energy that
brings the buffer back to its initial charge through the generator at the variant's efficiency added, as
``run_closed_loop``'s ``energy_from_engine_paper_soc_corrected_kwh``). One JSON object on stdout.
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def generator_efficiency(electrical: str) -> float:
    """[-] The generator efficiency run_closed_loop's SOC correction uses for this electrical variant."""
    from aux_controller.factory import apply_electrical, fitted_model, load_settings
    settings, _ = apply_electrical(load_settings(None), fitted_model(), electrical)
    return float(settings.problem.generator_efficiency)


def operating_points(path, electrical: str = '48v_bsg_li_ion', initial_soc: float = 0.55,
                     variant: str = 'electric') -> dict:
    from aux_common import bagio
    from aux_plant.plant import Plant
    from aux_plant.plant_params import load_plant_params
    names = ('coolant_flow_kg_per_s', 'coolant_flow_floor_kg_per_s', 'engine_coolant_rise_k', 'generator_power_w',
             'buffer_power_w', 'soc', 'energy_from_engine_j', 'coolant_temp_degc')
    plant = {n: [] for n in names + ('t_s',)}
    speed = {'t_s': [], 'engine_speed_rad_per_s': []}
    for topic, t_ns, msg in bagio.read_messages(path):
        topic = topic.lstrip('/')
        if topic == 'plant/state':
            plant['t_s'].append(bagio.stamp_ns(msg) / 1e9)
            for n in names:
                plant[n].append(float(getattr(msg, n)))
        elif topic == 'vehicle/state':
            speed['t_s'].append(bagio.stamp_ns(msg) / 1e9)
            speed['engine_speed_rad_per_s'].append(float(msg.engine_speed_rad_per_s))
    if not plant['t_s']:
        raise ValueError(f'{path}: no plant/state messages')
    p = {k: np.asarray(v) for k, v in plant.items()}
    pl = Plant(load_plant_params(variant, electrical=electrical))
    w = np.interp(p['t_s'], np.asarray(speed['t_s']), np.asarray(speed['engine_speed_rad_per_s']))
    rated = np.asarray(pl.electrical.generator.available_power_w(w), dtype=float)
    limit_k = float(pl.params['engine.max_coolant_rise_k'])
    running = p['coolant_flow_floor_kg_per_s'] > 0.0
    soc_end = float(p['soc'][-1])
    energy_kwh = float(p['energy_from_engine_j'][-1]) / 3.6e6
    efficiency = generator_efficiency(electrical)
    from aux_bringup.results import soc_correction   # the run summaries' own correction
    corrected = soc_correction({'energy_from_engine_kwh': energy_kwh, 'energy_from_engine_paper_kwh': energy_kwh},
                               initial_soc, soc_end, pl.buffer_capacity_j, efficiency)
    return {
        'messages': int(len(p['t_s'])),
        'flow_min_kg_per_s': float(np.min(p['coolant_flow_kg_per_s'][running])) if running.any() else None,
        'flow_below_floor_s': int(np.sum(p['coolant_flow_kg_per_s'] < p['coolant_flow_floor_kg_per_s'] - 1e-6)),
        'rise_max_k': float(np.nanmax(p['engine_coolant_rise_k'])), 'rise_limit_k': limit_k,
        'rise_above_limit_s': int(np.sum(p['engine_coolant_rise_k'] > limit_k + 1e-9)),
        'samples_without_power': int(np.sum(~np.isfinite(p['generator_power_w']) | ~np.isfinite(p['buffer_power_w']))),
        'generator_max_w': float(np.nanmax(p['generator_power_w'])),
        'generator_max_power_w': float(pl.generator_max_power_w),
        'generator_at_rating_s': int(np.sum(p['generator_power_w'] >= rated - 1.0)),
        'buffer_power_w': {'min': float(np.nanmin(p['buffer_power_w'])), 'max': float(np.nanmax(p['buffer_power_w']))},
        'buffer_power_limits_w': {'discharge': -float(pl.params['buffer.discharge_power_max_w']),
                                  'charge': float(pl.params['buffer.charge_power_max_w'])},
        'coolant_degc': {'min': float(np.min(p['coolant_temp_degc'])), 'max': float(np.max(p['coolant_temp_degc']))},
        'soc_end': soc_end, 'generator_efficiency': efficiency, 'energy_from_engine_paper_kwh': energy_kwh,
        'energy_from_engine_paper_soc_corrected_kwh': corrected['energy_from_engine_paper_soc_corrected_kwh'],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--results', required=True, help='a results bag directory')
    ap.add_argument('--variant', choices=['electric', 'mechanical'], default='electric',
                    help="the plant the run drove (mechanical: the traditional truck's)")
    ap.add_argument('--electrical', default='48v_bsg_li_ion', help='the electrical variant the run drove')
    ap.add_argument('--initial-soc', type=float, default=0.55, help='the SOC the run started at')
    args = ap.parse_args(argv)
    try:
        print(json.dumps(operating_points(args.results, args.electrical, args.initial_soc, args.variant), indent=2))
    except (ValueError, OSError) as exc:
        print(f'bag_operating_points: error: {exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
