"""
The seven engine-driven auxiliaries of the paper's section 2, forward-simulated over a vehicle trace.

Each model takes a :class:`aux_common.signals.VehicleTrace` (engine speed, vehicle speed, heat flows,
braking...) and returns the power it takes from the crankshaft [W] per step, running its own
internal state forward in time where it has one:

* ``generator``: alternator, electrical output = the electrical load v4 (base consumers plus a
  cycling cab fridge), crank power = electrical power / efficiency;
* ``water_pump``: centrifugal pump (:class:`aux_truck.components.Turbomachine`), belt-driven,
  power ~ n^3 on its design operating line (constant at a constant engine speed, as the paper says);
* ``cooling_fan``: fan (``Turbomachine``) through a viscous clutch
  (:class:`aux_truck.components.ViscousClutch`) whose engagement follows the sensed coolant
  temperature with a first-order lag (state: engagement). The audit runs without the cooling
  plant, so the sensed temperature is a proxy (:func:`coolant_temperature_proxy_degc`);
* ``air_compressor``: reciprocating compressor with a governor (state: tank pressure and
  loaded/unloaded), loaded power and free-air delivery ~ n, unloaded power ~ n;
* ``ac_compressor``: cab A/C with an electromagnetic clutch cycling on the evaporator's stored cold
  (state: stored cold energy and clutch on/off);
* ``oil_pump``: positive-displacement pump at relief pressure, power ~ n;
* ``power_steering_pump``: fixed- or variable-displacement pump, VECTO's four shares
  (unloaded, friction ~ n; banking, steering constant / manoeuvring at low speed).

Parameter sets are YAML files under ``src/aux_truck/config/`` (``auxiliaries_new.yaml``,
``auxiliaries_old.yaml``, ``auxiliaries_vecto.yaml``); every value carries its source
(doc/sources.md). One truck: the cooling plant reads the ``new`` set's water pump, fan wheel,
clutch and electrical load (``aux_plant.plant_params.shared_truck_values``), so the audit and the
plant share one implementation and one parameter set. The models: doc/truck.md.
"""
from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np

from aux_common.config import package_file, read_yaml
from aux_common.signals import VehicleTrace
from aux_truck.components import RPM, Turbomachine, ViscousClutch

AUX_NAMES = ('generator', 'water_pump', 'cooling_fan', 'air_compressor', 'ac_compressor', 'oil_pump',
             'power_steering_pump')
AUX_SETS = ('new', 'old', 'vecto')
REF_SPEED_RAD_PER_S = 1400.0 * RPM  # the paper's Figure 1 engine speed


class AuxParamsError(ValueError):
    """An auxiliary parameter file or set name that cannot be used; the message names the file and key."""


# Schema of a parameter set: dotted name -> (lower bound, upper bound), inclusive. The bounds are
# plausibility limits (signs, fractions, temperatures a truck meets), not physical data; every set
# must hold exactly these names (``cooling_fan.proxy.note`` is free text and is not read).
_MACHINE = {'design_speed_rad_per_s': (1.0, 2000.0), 'design_flow_m3_per_s': (1e-5, 100.0),
            'design_pressure_rise_pa': (1.0, 1e7), 'design_power_w': (1.0, 1e6),
            'max_speed_rad_per_s': (1.0, 2000.0), 'drive_ratio': (0.1, 10.0), 'shutoff_flow_factor': (1.01, 10.0)}
_TEMP = (-50.0, 150.0)
AUX_SPEC: dict[str, tuple[float, float]] = {
    'generator.base_load_w': (0.0, 1e5), 'generator.fridge_power_w': (0.0, 1e4), 'generator.fridge_duty': (0.0, 1.0),
    'generator.fridge_period_s': (1.0, 1e5), 'generator.efficiency': (0.05, 1.0),
    'generator.min_electrical_w': (0.0, 1e5), 'generator.max_electrical_w': (0.0, 1e5),
    **{f'water_pump.machine.{k}': v for k, v in _MACHINE.items()},
    **{f'cooling_fan.machine.{k}': v for k, v in _MACHINE.items()},
    'cooling_fan.clutch.disengaged_speed_ratio': (0.01, 1.0), 'cooling_fan.clutch.engaged_speed_ratio': (0.01, 1.0),
    'cooling_fan.clutch.engage_start_temp_degc': _TEMP, 'cooling_fan.clutch.engage_full_temp_degc': _TEMP,
    'cooling_fan.clutch.time_constant_s': (0.1, 3600.0),
    'cooling_fan.proxy.regulating_temp_degc': _TEMP, 'cooling_fan.proxy.heat_lag_s': (1.0, 1e5),
    'cooling_fan.proxy.ram_ua_w_per_k': (0.0, 1e6), 'cooling_fan.proxy.ram_ref_speed_mps': (0.1, 100.0),
    'cooling_fan.proxy.excess_w_per_k': (0.0, 1e6),
    'air_compressor.delivery_nl_per_s_at_1400rpm': (0.0, 100.0),
    'air_compressor.loaded_power_w_at_1400rpm': (0.0, 1e5), 'air_compressor.unloaded_power_w_at_1400rpm': (0.0, 1e5),
    'air_compressor.cut_in_bar': (0.0, 30.0), 'air_compressor.cut_out_bar': (0.0, 30.0),
    'air_compressor.tank_volume_l': (1.0, 5000.0), 'air_compressor.base_consumption_nl_per_s': (0.0, 100.0),
    'air_compressor.brake_application_nl': (0.0, 1e4), 'air_compressor.initial_pressure_bar': (0.0, 30.0),
    'ac_compressor.capacity_w_at_1400rpm': (0.0, 1e5), 'ac_compressor.cop': (0.1, 10.0),
    'ac_compressor.cab_setpoint_degc': _TEMP, 'ac_compressor.cab_ua_w_per_k': (0.0, 1e4),
    'ac_compressor.solar_w': (0.0, 1e5), 'ac_compressor.occupant_w': (0.0, 1e4),
    'ac_compressor.hysteresis_j': (0.0, 1e9), 'ac_compressor.clutch_drag_w': (0.0, 1e4),
    'oil_pump.displacement_m3_per_rev': (0.0, 1e-2), 'oil_pump.pressure_pa': (0.0, 1e7),
    'oil_pump.efficiency': (0.05, 1.0), 'oil_pump.drive_ratio': (0.1, 10.0),
    'power_steering_pump.unloaded_w_at_1400rpm': (0.0, 1e5), 'power_steering_pump.friction_w_at_1400rpm': (0.0, 1e5),
    'power_steering_pump.banking_w': (0.0, 1e5), 'power_steering_pump.manoeuvre_w': (0.0, 1e5),
    'power_steering_pump.manoeuvre_below_mps': (0.0, 100.0),
}
# (lower, upper): the first must be below the second
_AUX_ORDER = (('generator.min_electrical_w', 'generator.max_electrical_w'),
              ('water_pump.machine.design_speed_rad_per_s', 'water_pump.machine.max_speed_rad_per_s'),
              ('cooling_fan.machine.design_speed_rad_per_s', 'cooling_fan.machine.max_speed_rad_per_s'),
              ('cooling_fan.clutch.disengaged_speed_ratio', 'cooling_fan.clutch.engaged_speed_ratio'),
              ('cooling_fan.clutch.engage_start_temp_degc', 'cooling_fan.clutch.engage_full_temp_degc'),
              ('air_compressor.cut_in_bar', 'air_compressor.cut_out_bar'))
_AUX_ORDER_EQUAL_OK = {('generator.min_electrical_w', 'generator.max_electrical_w'),
                       ('water_pump.machine.design_speed_rad_per_s', 'water_pump.machine.max_speed_rad_per_s'),
                       ('cooling_fan.machine.design_speed_rad_per_s', 'cooling_fan.machine.max_speed_rad_per_s')}


def _flatten(tree: dict, prefix: str = '') -> dict:
    out = {}
    for k, v in tree.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f'{prefix}{k}.'))
        else:
            out[f'{prefix}{k}'] = v
    return out


def check_aux_tree(tree: dict, where: str) -> None:
    """Raise AuxParamsError unless the value tree holds exactly the AUX_SPEC names, each a finite number in range."""
    flat = _flatten(tree)
    unknown = sorted(set(flat) - set(AUX_SPEC))
    if unknown:
        raise AuxParamsError(f'{where}: unknown parameter(s) {", ".join(unknown)}')
    missing = sorted(set(AUX_SPEC) - set(flat))
    if missing:
        raise AuxParamsError(f'{where}: missing parameter(s) {", ".join(missing)}')
    for name, (lo, hi) in AUX_SPEC.items():
        x = flat[name]
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise AuxParamsError(f'{where}: {name} must be a finite number, got {x!r}')
        if not lo <= x <= hi:
            raise AuxParamsError(f'{where}: {name} = {x!r} is out of range [{lo:g}, {hi:g}]')
    for lo, hi in _AUX_ORDER:
        ok = flat[lo] <= flat[hi] if (lo, hi) in _AUX_ORDER_EQUAL_OK else flat[lo] < flat[hi]
        if not ok:
            raise AuxParamsError(f'{where}: {lo} ({flat[lo]:g}) must be below {hi} ({flat[hi]:g})')


def config_dir() -> pathlib.Path:
    """The folder of the auxiliary parameter files (config/auxiliaries_*.yaml)."""
    return package_file('aux_truck', 'config', __file__)


def _values(node, path):
    """Strip the {value, source} leaves of a parameter YAML into plain values (sources required)."""
    if isinstance(node, dict) and 'value' in node:
        if not str(node.get('source', '')).strip():
            raise AuxParamsError(f'{path}: no source given')
        return node['value']
    if isinstance(node, dict):
        return {k: _values(v, f'{path}.{k}') for k, v in node.items() if k != 'note'}
    raise AuxParamsError(f'{path}: expected a mapping with value and source, got {node!r}')


_CACHE: dict[str, dict] = {}


def load_aux_params(aux_set: str) -> dict:
    """The parameter tree of an auxiliary set (``new``, ``old``, ``vecto``) or a YAML path, values only."""
    key = str(aux_set)
    if key in _CACHE:
        return _CACHE[key]
    path = pathlib.Path(key)
    if path.suffix not in ('.yaml', '.yml'):
        if key not in AUX_SETS:
            raise AuxParamsError(f'unknown auxiliary set {key!r} (choose from {", ".join(AUX_SETS)} or a .yaml file)')
        path = config_dir() / f'auxiliaries_{key}.yaml'
    raw = read_yaml(path, 'auxiliary parameters', AuxParamsError)
    if not isinstance(raw, dict):
        raise AuxParamsError(f'{path}: not a mapping')
    tree = {k: _values(v, f'{path}: {k}') for k, v in raw.items() if k not in ('name', 'description')}
    missing = [n for n in AUX_NAMES if n not in tree]
    if missing:
        raise AuxParamsError(f'{path}: missing auxiliaries {", ".join(missing)}')
    check_aux_tree(tree, str(path))
    tree['name'] = raw.get('name', path.stem)
    _CACHE[key] = tree
    return tree


def water_pump(aux_set: str = 'new') -> Turbomachine:
    """The water pump of a set as a Turbomachine (also used by the cooling plant)."""
    return Turbomachine(name='water_pump', **load_aux_params(aux_set)['water_pump']['machine'])


def cooling_fan(aux_set: str = 'new') -> Turbomachine:
    """The cooling fan of a set as a Turbomachine (also used by the cooling plant)."""
    return Turbomachine(name='cooling_fan', **load_aux_params(aux_set)['cooling_fan']['machine'])


def fan_clutch(aux_set: str = 'new') -> ViscousClutch:
    """The fan's viscous clutch of a set (also used by the cooling plant)."""
    return ViscousClutch(**load_aux_params(aux_set)['cooling_fan']['clutch'])


# ----------------------------------------------------------------------------------------------
# The models. Each returns crank power [W] per step of the trace.

def electrical_load_w(time_s, params: dict) -> np.ndarray:
    """Electrical consumers other than pump and fan [W]: base load plus a cab fridge cycling on/off."""
    t = np.asarray(time_s, dtype=float)
    period = params['fridge_period_s']
    on = (np.mod(t, period) < params['fridge_duty'] * period).astype(float)
    return params['base_load_w'] + params['fridge_power_w'] * on


def default_electrical_load_w(time_s, ambient_temp_degc=None) -> np.ndarray:
    """The electrical load v4 the vehicle trace carries: the 'new' set's generator load model."""
    return electrical_load_w(time_s, load_aux_params('new')['generator'])


def generator_power_w(trace: VehicleTrace, params: dict) -> np.ndarray:
    p_el = electrical_load_w(trace.time_s, params)
    return p_el / params['efficiency']


def water_pump_power_w(trace: VehicleTrace, params: dict) -> np.ndarray:
    pump = Turbomachine(name='water_pump', **params['machine'])
    return pump.shaft_power_w(trace.engine_speed_rad_per_s * pump.drive_ratio)


def oil_pump_power_w(trace: VehicleTrace, params: dict) -> np.ndarray:
    """Positive displacement at relief pressure: P = dp V_rev n_pump / eta (~ n)."""
    n_rev_per_s = trace.engine_speed_rad_per_s * params['drive_ratio'] / (2.0 * math.pi)
    return params['pressure_pa'] * params['displacement_m3_per_rev'] * n_rev_per_s / params['efficiency']


def coolant_temperature_proxy_degc(trace: VehicleTrace, proxy: dict) -> np.ndarray:
    """
    Sensed coolant temperature for the fan clutch when no cooling plant runs (audit only).

    The thermostat holds the coolant at ``regulating_temp_degc`` as long as the radiator with ram
    air alone can reject the heat; beyond that the excess heat raises the temperature in proportion.
    Heat into the coolant (engine + retarder) passes a first-order lag (``heat_lag_s``, the thermal
    mass of coolant and block; scipy.signal.lfilter with the exact discrete pole). Ram-air capacity:
    UA_ram(v) (T_reg - T_amb) with UA_ram = ua_ref (v / v_ref)^0.8 (air-side convection, Colburn
    exponent), minus the charge-air-cooler heat that pre-heats the radiator air.
    T = T_reg + max(0, Q_lagged - Q_ram) / excess_w_per_k.
    """
    from scipy.signal import lfilter   # here, not at the top: the plant node imports this module (1 s of CPU)
    q_in = trace.engine_heat_to_coolant_w + trace.retarder_heat_w
    a = math.exp(-trace.dt_s / proxy['heat_lag_s'])
    q_lag = lfilter([1.0 - a], [1.0, -a], q_in, zi=[a * q_in[0]])[0]
    ua = proxy['ram_ua_w_per_k'] * (np.maximum(trace.speed_mps, 0.0) / proxy['ram_ref_speed_mps']) ** 0.8
    q_ram = ua * (proxy['regulating_temp_degc'] - trace.ambient_temp_degc) - trace.charge_air_heat_w
    return proxy['regulating_temp_degc'] + np.maximum(q_lag - q_ram, 0.0) / proxy['excess_w_per_k']


def fan_engagement(trace: VehicleTrace, clutch: ViscousClutch, sensed_temp_degc: np.ndarray) -> np.ndarray:
    """Clutch engagement per step from the sensed temperature (exact first-order lag per step)."""
    from scipy.signal import lfilter
    target = clutch.target_engagement(sensed_temp_degc)
    a = math.exp(-trace.dt_s / clutch.time_constant_s)
    # e[k+1] = target[k] + (e[k] - target[k]) a  ->  linear filter on the target, started at target[0].
    e_next = lfilter([1.0 - a], [1.0, -a], target, zi=[a * target[0]])[0]
    return np.concatenate([[target[0]], e_next[:-1]])


def cooling_fan_power_w(trace: VehicleTrace, params: dict) -> np.ndarray:
    fan = Turbomachine(name='cooling_fan', **params['machine'])
    clutch = ViscousClutch(**params['clutch'])
    temp = coolant_temperature_proxy_degc(trace, params['proxy'])
    engagement = fan_engagement(trace, clutch, temp)
    input_speed = trace.engine_speed_rad_per_s * fan.drive_ratio
    return clutch.input_power_w(fan.shaft_power_w(input_speed * clutch.speed_ratio(engagement)), engagement)


@dataclasses.dataclass
class CompressorResult:
    power_w: np.ndarray
    tank_pressure_bar: np.ndarray
    loaded: np.ndarray

    @property
    def duty_cycle(self) -> float:
        return float(np.mean(self.loaded))


def simulate_air_compressor(trace: VehicleTrace, params: dict) -> CompressorResult:
    """
    Governor and tank: loaded below cut-in until cut-out; tank pressure from delivery - consumption.

    Tank: p' = (Q_deliv loaded - Q_use) p_atm / V (free-air litres, isothermal). Consumption: a
    base flow (leaks, air suspension, gearbox and clutch actuators) plus a volume per service-brake
    application (a step where the service brakes come on).
    """
    n_ratio = trace.engine_speed_rad_per_s / REF_SPEED_RAD_PER_S
    deliv = params['delivery_nl_per_s_at_1400rpm'] * n_ratio
    braking = trace.brake_power_w > 1.0
    starts = braking & ~np.concatenate([[False], braking[:-1]])
    use = params['base_consumption_nl_per_s'] + starts * params['brake_application_nl'] / trace.dt_s
    gain = 1.01325 / params['tank_volume_l'] * trace.dt_s  # [bar per free-air litre]
    cut_in, cut_out = params['cut_in_bar'], params['cut_out_bar']
    p = params['initial_pressure_bar']
    loaded = False
    n = len(trace)
    p_out = np.empty(n)
    l_out = np.zeros(n, dtype=bool)
    deliv_l, use_l = deliv.tolist(), use.tolist()
    for k in range(n):
        if p <= cut_in:
            loaded = True
        elif p >= cut_out:
            loaded = False
        p_out[k] = p
        l_out[k] = loaded
        p = p + ((deliv_l[k] if loaded else 0.0) - use_l[k]) * gain
        p = max(p, 0.0)
    power = np.where(l_out, params['loaded_power_w_at_1400rpm'], params['unloaded_power_w_at_1400rpm']) * n_ratio
    return CompressorResult(power, p_out, l_out)


def air_compressor_power_w(trace: VehicleTrace, params: dict) -> np.ndarray:
    return simulate_air_compressor(trace, params).power_w


def simulate_ac_compressor(trace: VehicleTrace, params: dict) -> tuple[np.ndarray, np.ndarray]:
    """
    A/C: cab heat load vs compressor capacity, clutch cycling on the evaporator's stored cold.

    Cab load Q = UA (T_amb - T_set) + solar + occupants (>= 0). Capacity ~ compressor speed;
    shaft power when on = capacity / COP. The evaporator stores cold between two limits
    (``hysteresis_j``): the clutch closes when the store is empty and opens when full.
    Returns (power [W], clutch on [bool]).
    """
    n_ratio = trace.engine_speed_rad_per_s / REF_SPEED_RAD_PER_S
    cap = params['capacity_w_at_1400rpm'] * n_ratio
    load = np.maximum(params['cab_ua_w_per_k'] * (trace.ambient_temp_degc - params['cab_setpoint_degc'])
                      + params['solar_w'] + params['occupant_w'], 0.0)
    store, on = 0.0, False
    band = params['hysteresis_j']
    dt = trace.dt_s
    on_out = np.zeros(len(trace), dtype=bool)
    cap_l, load_l = cap.tolist(), load.tolist()
    for k in range(len(trace)):
        if store <= 0.0:
            on = True
        elif store >= band:
            on = False
        on_out[k] = on
        store += ((cap_l[k] if on else 0.0) - load_l[k]) * dt
    power = np.where(on_out, cap / params['cop'], params['clutch_drag_w'])
    return power, on_out


def ac_compressor_power_w(trace: VehicleTrace, params: dict) -> np.ndarray:
    return simulate_ac_compressor(trace, params)[0]


def power_steering_pump_power_w(trace: VehicleTrace, params: dict) -> np.ndarray:
    """Steering pump power by VECTO's shares: unloaded and friction ~ engine speed, banking, steering."""
    n_ratio = trace.engine_speed_rad_per_s / REF_SPEED_RAD_PER_S
    moving_slowly = (trace.speed_mps > 0.1) & (trace.speed_mps < params['manoeuvre_below_mps'])
    return ((params['unloaded_w_at_1400rpm'] + params['friction_w_at_1400rpm']) * n_ratio
            + params['banking_w'] * (trace.speed_mps > 0.1) + params['manoeuvre_w'] * moving_slowly)


MODELS = {
    'generator': generator_power_w,
    'water_pump': water_pump_power_w,
    'cooling_fan': cooling_fan_power_w,
    'air_compressor': air_compressor_power_w,
    'ac_compressor': ac_compressor_power_w,
    'oil_pump': oil_pump_power_w,
    'power_steering_pump': power_steering_pump_power_w,
}


def auxiliary_powers_w(trace: VehicleTrace, aux_set: str = 'new') -> dict[str, np.ndarray]:
    """Crank power [W] of each of the seven auxiliaries over a trace, keyed by AUX_NAMES."""
    params = load_aux_params(aux_set)
    return {name: np.asarray(MODELS[name](trace, params[name]), dtype=float) for name in AUX_NAMES}


def aux_min_max_power_at_1400rpm(aux_set: str = 'new') -> dict[str, tuple[float, float]]:
    """Each auxiliary's (minimum, maximum) crank power [W] at 1400 rpm over its operating range (Figure 1)."""
    p = load_aux_params(aux_set)
    w = REF_SPEED_RAD_PER_S
    g = p['generator']
    out = {'generator': (g['min_electrical_w'] / g['efficiency'], g['max_electrical_w'] / g['efficiency'])}
    pump = water_pump(aux_set)
    wp = float(pump.shaft_power_w(w * pump.drive_ratio))
    out['water_pump'] = (wp, wp)
    fan, clutch = cooling_fan(aux_set), fan_clutch(aux_set)
    lo, hi = (float(clutch.input_power_w(fan.shaft_power_w(w * fan.drive_ratio * clutch.speed_ratio(e)), e))
              for e in (0.0, 1.0))
    out['cooling_fan'] = (lo, hi)
    c = p['air_compressor']
    out['air_compressor'] = (c['unloaded_power_w_at_1400rpm'], c['loaded_power_w_at_1400rpm'])
    a = p['ac_compressor']
    out['ac_compressor'] = (a['clutch_drag_w'], a['capacity_w_at_1400rpm'] / a['cop'])
    o = p['oil_pump']
    op = o['pressure_pa'] * o['displacement_m3_per_rev'] * w * o['drive_ratio'] / (2 * math.pi) / o['efficiency']
    out['oil_pump'] = (op, op)
    s = p['power_steering_pump']
    base = s['unloaded_w_at_1400rpm'] + s['friction_w_at_1400rpm']
    out['power_steering_pump'] = (base, base + s['banking_w'] + s['manoeuvre_w'])
    return out
