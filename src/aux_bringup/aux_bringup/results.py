"""Reading results bags into arrays (pure: rosbags, no rclpy)."""
from __future__ import annotations

import numpy as np

from aux_plant import bagio

PLANT_FIELDS = ('coolant_temp_degc', 'soc', 'pump_speed', 'fan_speed', 'generator_power_w', 'pump_power_w',
                'fan_power_w', 'aux_power_from_engine_w', 'energy_from_engine_j', 'fallback_active',
                'heat_to_coolant_w', 'radiator_heat_w', 'fan_clutch_engagement', 'thermostat_opening')


def load_results(path) -> dict:
    """Arrays of a results bag: plant state, commands, controller status, external variables, vehicle."""
    out = {'plant': {f: [] for f in PLANT_FIELDS + ('t_s',)}, 'command': {'t_s': [], 'pump_speed': [], 'fan_speed': [],
           'generator_power': [], 'mode': []}, 'status': {'t_s': [], 'solve_time_s': [], 'success': [],
           'fallback_active': [], 'fallback_reason': [], 'predicted_cost_j': [], 'solver': [], 'controller': []},
           'external': {'t_s': [], 'fuel_injected': [], 'v1_heat_to_coolant_w': [], 'v3_vehicle_speed_mps': []},
           'vehicle': {'t_s': [], 'distance_m': [], 'altitude_m': [], 'speed_mps': []}}
    for topic, t_ns, msg in bagio.read_messages(path):
        topic = topic.lstrip('/')
        t = bagio.stamp_ns(msg) / 1e9 if hasattr(msg, 'header') else t_ns / 1e9
        if topic == 'plant/state':
            rec = out['plant']
        elif topic == 'controller/command':
            rec = out['command']
        elif topic == 'controller/status':
            rec = out['status']
        elif topic == 'plant/external_variables':
            rec = out['external']
        elif topic == 'vehicle/state':
            rec = out['vehicle']
        else:
            continue
        rec['t_s'].append(t)
        for key in rec:
            if key != 't_s':
                rec[key].append(getattr(msg, key))
    for group in out.values():
        for key, values in group.items():
            if values and not isinstance(values[0], str):
                group[key] = np.asarray(values)
    return out
