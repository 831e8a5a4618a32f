"""
The plant API: cooling system + electrical system, stepped per sample or run over a route.

* :class:`Plant` is what the ROS plant node wraps: ``reset(...)``, then ``step(dt_s, sample,
  command)`` per vehicle sample, returning a :class:`PlantOutput` that carries every field of
  ``aux_msgs/msg/PlantState``.
* :func:`simulate_plant` runs a whole :class:`~aux_common.signals.VehicleTrace` (reference behaviour,
  or an open-loop command array: a recording replayed) and returns a dict of arrays.
* :func:`cooling_energy_balance` closes the cooling system's books over a run.

The "coolant temperature" (``coolant_temp_degc``) is the coolant at the engine outlet, the
thermostat's and clutch's sensed temperature; the paper's x1 is it minus ambient.

Commands are the paper's normalised (u1 pump speed, u2 fan speed, u3 generator power), each 0..1.
``command=None`` means the mechanical reference behaviour: in the mechanical variant that is normal
operation (pump on the crankshaft, fan through the viscous clutch, voltage regulator); in the
electric variant it is the fallback (pump and fan run at the speeds the crankshaft and clutch would
give them, the generator on the voltage regulator) and is reported as ``fallback_active``. In the
mechanical variant only u3 of a command is used (pump and fan cannot be commanded).

``energy_from_engine_j`` accumulates the power the auxiliaries take from the engine -- pump and fan
(mechanical variant, fan clutch slip included) and the generator's mechanical input -- over the
steps with fuel injected (the paper's delta = 1), as the paper's Figures 14/15 count it.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from aux_common.interfaces import (ARRAY_FIELDS, check_command, PLANT_STATE_FIELDS,  # noqa: F401 - re-exported
                                   plant_state_fields, PlantInputError, PlantOutput, SAMPLE_FIELDS, SAMPLE_LIMITS,
                                   VehicleSample)
from aux_common.signals import VehicleTrace
from aux_plant import cooling
from aux_plant.cooling import CoolingModel, IDX, IN, OUT
from aux_plant.electrical import ElectricalSystem
from aux_plant.plant_params import load_plant_params, PlantParams

# Cooling-model outputs passed through as PlantOutput fields of the same name.
COOLANT_SIDE_OUTPUTS = ('engine_coolant_rise_k', 'coolant_flow_floor_kg_per_s', 'retarder_heat_accepted_w',
                        'retarder_derating', 'retarder_oil_derating', 'service_brake_power_w')
# Outputs a route run also keeps at the start of each step (suffix _start), for the conservation check.
BALANCE_OUTPUTS = ('radiator_coolant_flow_kg_per_s', 'air_flow_kg_per_s', 'retarder_heat_accepted_w')


def command_for_step(age_s: float, timeout_s: float, command, plan=None):
    """
    The command a plant applies over a step that starts age_s after the latest command it holds.

    Returns (command, reason, bridged): past timeout_s, (None, why, False): the reference fallback.
    Otherwise the latest command, or, where it came with a plan (step_s, [u, ...]) and is at least
    one plan step old (the newer commands were lost or are late), the plan's entry for this time:
    what the controller meant for it rather than a held value.
    """
    if age_s > timeout_s:
        return None, f'command stale: age {age_s:.1f} s > timeout {timeout_s:.1f} s', False
    if plan is not None and age_s > 0:
        step_s, values = plan
        k = int(math.floor(age_s / step_s + 1e-9))
        if 0 < k < len(values):
            return values[k], '', True
    return command, '', False


def drive_split(params: PlantParams, pump_w, fan_w):
    """
    (power on the electrical bus, power on the crankshaft) of pump and fan.
    Mechanical variant: both on the crankshaft; electric: both on the bus, except a fan kept on its
    viscous clutch (``fan.electric`` false, the 24 V variants).
    """
    if params.variant == 'mechanical':
        return 0.0 * pump_w, pump_w + fan_w
    if params['fan.electric']:
        return pump_w + fan_w, 0.0 * pump_w
    return pump_w + 0.0 * fan_w, fan_w + 0.0 * pump_w


class Plant:
    """The cooling + electrical truth model of one parameter set, stepped in time."""

    def __init__(self, params: PlantParams | str = 'mechanical'):
        if isinstance(params, str):
            params = load_plant_params(params)
        self.params = params
        self.variant = params.variant
        self.cooling = CoolingModel(params)
        self.electrical = ElectricalSystem(params)
        self.generator_max_power_w = float(params['generator.max_power_w'])
        self.buffer_capacity_j = float(params['buffer.capacity_j'])
        self.reset()

    def reset(self, coolant_temp_degc: float | None = None, soc: float | None = None,
              ambient_temp_degc: float = 20.0, time_s: float = 0.0) -> None:
        """Start again: all thermal masses at the coolant temperature, thermostat/clutch settled."""
        for name, value in (('coolant_temp_degc', coolant_temp_degc), ('ambient_temp_degc', ambient_temp_degc),
                            ('time_s', time_s)):
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float, np.floating,
                                                                                        np.integer))
                                      or not math.isfinite(value)):
                raise PlantInputError(f'initial {name} must be a finite number, got {value!r}')
        t = self.params['initial.coolant_temp_degc'] if coolant_temp_degc is None else float(coolant_temp_degc)
        s = self.params['buffer.initial_soc'] if soc is None else float(soc)
        b = self.electrical.buffer
        if not b.soc_min <= s <= b.soc_max:
            raise PlantInputError(f'initial soc {s!r} outside [{b.soc_min}, {b.soc_max}]')
        self.x = self.cooling.initial_state(t, ambient_temp_degc)
        self.soc = s
        self.time_s = float(time_s)
        self.energy_from_engine_j = 0.0
        self._stored0 = float(self.cooling.stored_heat_j(self.x)[0])

    def cooling_inputs(self, sample: VehicleSample, command) -> np.ndarray:
        u = np.zeros(cooling.N_INPUT)
        u[IN['speed_mps']] = sample.speed_mps
        u[IN['engine_speed_rad_per_s']] = sample.engine_speed_rad_per_s
        u[IN['engine_heat_w']] = sample.engine_heat_to_coolant_w
        u[IN['retarder_heat_w']] = sample.retarder_heat_w
        u[IN['charge_air_heat_w']] = sample.charge_air_heat_w
        u[IN['ambient_temp_degc']] = sample.ambient_temp_degc
        if command is not None and self.variant == 'electric':
            u[IN['pump_command']], u[IN['fan_command']] = command[0], command[1]
            u[IN['commanded']] = 1.0
        return u

    def other_load_w(self, sample: VehicleSample) -> float:
        load = sample.electrical_load_w
        return self.params['electrical.default_load_w'] if not math.isfinite(load) else float(load)

    def step(self, dt_s: float, sample: VehicleSample, command=None, fallback_reason: str = '') -> PlantOutput:
        """Advance dt_s [s] with the sample and command held; returns the state at the end."""
        if not (isinstance(dt_s, (int, float, np.floating, np.integer)) and not isinstance(dt_s, bool)
                and math.isfinite(dt_s) and dt_s > 0):
            raise PlantInputError(f'dt_s must be a finite number > 0, got {dt_s!r}')
        if not isinstance(sample, VehicleSample):
            sample = VehicleSample.from_mapping(sample)
        command = check_command(command)
        u = self.cooling_inputs(sample, command)
        x_new, out = self.cooling.step_with_outputs(self.x, u, float(dt_s))
        # as floats: the same subtractions and divisions as on the arrays, without NumPy scalars
        d_energy = [b - a for a, b in zip(self.x[6:].tolist(), x_new[6:].tolist())]
        pump_w = d_energy[2] / dt_s
        fan_w = d_energy[3] / dt_s
        v4 = self.other_load_w(sample)
        on_bus, on_shaft = drive_split(self.params, pump_w, fan_w)
        bus_load = v4 + on_bus
        gen_cmd = None if command is None else command[2]
        bus = self.electrical.step(self.soc, float(dt_s), bus_load, sample.engine_speed_rad_per_s, gen_cmd)
        aux_w = bus.generator_input_power_w + on_shaft
        if sample.fuel_injected:
            self.energy_from_engine_j += aux_w * dt_s
        self.x = x_new
        self.soc = bus.soc
        self.time_s += float(dt_s)
        fallback = self.variant == 'electric' and command is None
        return self._output(self.x, out, sample, pump_w, fan_w, d_energy[1] / dt_s, d_energy[0] / dt_s, v4, bus, aux_w,
                            fallback, (fallback_reason or 'no command: mechanical reference behaviour')
                            if fallback else '')

    def _output(self, x_array, out_array, sample, pump_w, fan_w, rad_w, heat_in_w, v4, bus, aux_w, fallback,
                reason) -> PlantOutput:
        x, out = x_array.tolist(), out_array.tolist()     # Python floats: float() of each element
        stored_heat_j = float((x_array[None, :4] @ self.cooling.capacities_j_per_k)[0])   # stored_heat_j(x)[0]
        return PlantOutput(
            time_s=self.time_s, drive_variant=self.variant,
            coolant_temp_degc=float(x[0]), soc=self.soc, engine_block_temp_degc=float(x[1]),
            retarder_temp_degc=float(x[2]), radiator_temp_degc=float(x[3]),
            thermostat_opening=float(x[4]) if not self.params['thermostat.locked_open'] else 1.0,
            coolant_flow_kg_per_s=float(out[OUT['coolant_flow_kg_per_s']]),
            radiator_coolant_flow_kg_per_s=float(out[OUT['radiator_coolant_flow_kg_per_s']]),
            air_flow_kg_per_s=float(out[OUT['air_flow_kg_per_s']]),
            heat_to_coolant_w=float(out[OUT['heat_to_coolant_w']]), radiator_heat_w=float(rad_w),
            pump_speed=float(out[OUT['pump_speed']]), fan_speed=float(out[OUT['fan_speed']]),
            fan_clutch_engagement=(float(x[5]) if self.variant == 'mechanical' or not self.params['fan.electric']
                                   else math.nan),
            pump_power_w=float(pump_w), fan_power_w=float(fan_w),
            generator_power_w=bus.generator_power_w, generator_input_power_w=bus.generator_input_power_w,
            electrical_load_w=v4, buffer_power_w=bus.buffer_power_w, aux_power_from_engine_w=float(aux_w),
            energy_from_engine_j=self.energy_from_engine_j, fallback_active=fallback, fallback_reason=reason,
            ambient_temp_degc=sample.ambient_temp_degc, x1_k=float(x[0]) - sample.ambient_temp_degc,
            heat_input_w=heat_in_w,
            unserved_power_w=bus.unserved_power_w, buffer_loss_w=bus.buffer_loss_w,
            heat_in_j=float(x[IDX['heat_in_j']]), heat_rejected_j=float(x[IDX['heat_rejected_j']]),
            stored_heat_change_j=stored_heat_j - self._stored0,
            generator_overridden=bus.generator_overridden,
            generator_command=bus.generator_power_w / self.generator_max_power_w,
            **{name: float(out[OUT[name]]) for name in COOLANT_SIDE_OUTPUTS})


# ------------------------------------------------------------------------------------------------
def trace_inputs(trace: VehicleTrace, ambient_temp_degc: float | None = None) -> dict[str, np.ndarray]:
    """The trace's plant inputs as arrays (ambient optionally overridden by a constant)."""
    amb = (np.full(len(trace), float(ambient_temp_degc)) if ambient_temp_degc is not None
           else np.asarray(trace.ambient_temp_degc, dtype=float))
    return {'speed_mps': np.asarray(trace.speed_mps, float),
            'engine_speed_rad_per_s': np.asarray(trace.engine_speed_rad_per_s, float),
            'engine_heat_to_coolant_w': np.asarray(trace.engine_heat_to_coolant_w, float),
            'retarder_heat_w': np.asarray(trace.retarder_heat_w, float),
            'charge_air_heat_w': np.asarray(trace.charge_air_heat_w, float),
            'fuel_injected': np.asarray(trace.fuel_injected, float) > 0.5,
            'ambient_temp_degc': amb,
            'electrical_load_w': np.asarray(trace.electrical_load_w, float)}


def simulate_plant(trace: VehicleTrace, params: PlantParams | str = 'mechanical',
                   commands: np.ndarray | None = None, coolant_temp_degc: float | None = None,
                   soc: float | None = None, ambient_temp_degc: float | None = None,
                   plant: Plant | None = None) -> dict[str, np.ndarray]:
    """
    Run the plant over a whole trace; row k of every array is the state at the end of sample k.

    * without commands: the reference behaviour (thermostat, clutch, regulator);
    * ``commands``: an [n, 3] array of (u1, u2, u3), held over each sample (open loop: a recording
      replayed, as calibration does). A closed loop is aux_bringup.closed_loop's business.

    The whole trace is one CasADi mapaccum call over the cooling model; the electrical system is the
    same ``ElectricalSystem.step`` as ``Plant.step``.

    Returns a dict with 'time_s' (end of each step) and every numeric PlantOutput field.
    """
    if plant is None:
        plant = Plant(params)
    n = len(trace)
    if n < 1:
        raise PlantInputError(f'trace {trace.route_name!r} has no samples')
    dt = trace.dt_s
    if n > 1 and not np.allclose(np.diff(trace.time_s), dt, rtol=1e-6, atol=1e-9):
        raise PlantInputError(f'trace {trace.route_name!r} must have a uniform time step')
    amb0 = float(trace.ambient_temp_degc[0]) if ambient_temp_degc is None else float(ambient_temp_degc)
    plant.reset(coolant_temp_degc, soc, amb0, time_s=float(trace.time_s[0]))
    if commands is not None:
        commands = np.asarray(commands, dtype=float)
        if commands.shape != (n, 3):
            raise PlantInputError(f'commands must have shape ({n}, 3), got {commands.shape}')
        if not np.all(np.isfinite(commands)) or commands.min() < -1e-9 or commands.max() > 1 + 1e-9:
            raise PlantInputError('commands must be finite and within [0, 1]')
        commands = np.clip(commands, 0.0, 1.0)
    return _simulate_open_loop(plant, trace, commands, ambient_temp_degc)


def _simulate_open_loop(plant: Plant, trace: VehicleTrace, commands, ambient_temp_degc) -> dict[str, np.ndarray]:
    p = plant.params
    n, dt = len(trace), trace.dt_s
    ins = trace_inputs(trace, ambient_temp_degc)
    u = np.zeros((n, cooling.N_INPUT))
    u[:, IN['speed_mps']] = ins['speed_mps']
    u[:, IN['engine_speed_rad_per_s']] = ins['engine_speed_rad_per_s']
    u[:, IN['engine_heat_w']] = ins['engine_heat_to_coolant_w']
    u[:, IN['retarder_heat_w']] = ins['retarder_heat_w']
    u[:, IN['charge_air_heat_w']] = ins['charge_air_heat_w']
    u[:, IN['ambient_temp_degc']] = ins['ambient_temp_degc']
    if commands is not None and plant.variant == 'electric':
        u[:, IN['pump_command']] = commands[:, 0]
        u[:, IN['fan_command']] = commands[:, 1]
        u[:, IN['commanded']] = 1.0
    for name, (lo, hi) in SAMPLE_LIMITS.items():   # the VehicleSample checks, on whole arrays
        values = ins[name]
        bad = ~((values >= lo) & (values <= hi))
        if name == 'electrical_load_w':
            bad &= ~np.isnan(values)                  # NaN: the default load
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise PlantInputError(f'trace {trace.route_name!r}: {name} at sample {k} is {float(values[k])!r}, '
                                  f'outside [{lo:g}, {hi:g}]')
    states, out_start, out_end = plant.cooling.simulate(plant.x, u, dt)
    x = states[1:]
    d_energy = np.diff(states[:, 6:], axis=0)
    pump_w, fan_w, rad_w = d_energy[:, 2] / dt, d_energy[:, 3] / dt, d_energy[:, 1] / dt
    v4 = np.where(np.isfinite(ins['electrical_load_w']), ins['electrical_load_w'], p['electrical.default_load_w'])
    on_bus, on_shaft = drive_split(p, pump_w, fan_w)
    bus_load = v4 + on_bus

    # Electrical system: sequential (buffer limits), efficiency evaluated afterwards in one call.
    elec = plant.electrical
    soc_arr = np.empty(n)
    gen = np.empty(n)
    term = np.empty(n)
    loss = np.empty(n)
    unserved = np.empty(n)
    over = np.zeros(n, dtype=bool)
    soc = plant.soc
    n_eng = ins['engine_speed_rad_per_s']
    for k in range(n):
        cmd = None if commands is None else float(commands[k, 2])
        b = elec.step(soc, dt, float(bus_load[k]), float(n_eng[k]), cmd, with_efficiency=False)
        soc = b.soc
        soc_arr[k], gen[k], term[k], loss[k] = soc, b.generator_power_w, b.buffer_power_w, b.buffer_loss_w
        unserved[k], over[k] = b.unserved_power_w, b.generator_overridden
    gen_in = elec.generator.input_power_w(gen, n_eng)
    aux_w = gen_in + on_shaft
    e_engine = np.cumsum(np.where(ins['fuel_injected'], aux_w * dt, 0.0))
    stored = plant.cooling.stored_heat_j(states)
    fallback = plant.variant == 'electric' and commands is None
    result = {
        'time_s': np.asarray(trace.time_s, float) + dt,
        'coolant_temp_degc': x[:, 0], 'soc': soc_arr, 'engine_block_temp_degc': x[:, 1],
        'retarder_temp_degc': x[:, 2], 'radiator_temp_degc': x[:, 3],
        'thermostat_opening': np.ones(n) if p['thermostat.locked_open'] else x[:, 4],
        'coolant_flow_kg_per_s': out_end[:, OUT['coolant_flow_kg_per_s']],
        'radiator_coolant_flow_kg_per_s': out_end[:, OUT['radiator_coolant_flow_kg_per_s']],
        'air_flow_kg_per_s': out_end[:, OUT['air_flow_kg_per_s']],
        'heat_to_coolant_w': out_end[:, OUT['heat_to_coolant_w']], 'radiator_heat_w': rad_w,
        'pump_speed': out_end[:, OUT['pump_speed']], 'fan_speed': out_end[:, OUT['fan_speed']],
        'fan_clutch_engagement': (x[:, 5] if plant.variant == 'mechanical' or not p['fan.electric']
                                  else np.full(n, np.nan)),
        'pump_power_w': pump_w, 'fan_power_w': fan_w, 'generator_power_w': gen, 'generator_input_power_w': gen_in,
        'electrical_load_w': v4, 'buffer_power_w': term, 'aux_power_from_engine_w': aux_w,
        'energy_from_engine_j': e_engine, 'fallback_active': np.full(n, fallback),
        'ambient_temp_degc': ins['ambient_temp_degc'], 'x1_k': x[:, 0] - ins['ambient_temp_degc'],
        'heat_input_w': d_energy[:, 0] / dt,
        'unserved_power_w': unserved, 'buffer_loss_w': loss,
        'heat_in_j': x[:, IDX['heat_in_j']], 'heat_rejected_j': x[:, IDX['heat_rejected_j']],
        'stored_heat_change_j': stored[1:] - stored[0], 'generator_overridden': over,
        'generator_command': gen / plant.generator_max_power_w,
        **{name: out_end[:, OUT[name]] for name in COOLANT_SIDE_OUTPUTS},
        # for the conservation check: the step's inputs, and the state's outputs at its start
        'engine_heat_to_coolant_w': ins['engine_heat_to_coolant_w'], 'charge_air_heat_w': ins['charge_air_heat_w'],
        'coolant_temp_start_degc': states[:-1, 0],
        **{f'{name}_start': out_start[:, OUT[name]] for name in BALANCE_OUTPUTS},
    }
    # leave the plant at the end of the run
    plant.x, plant.soc = states[-1].copy(), float(soc_arr[-1])
    plant.time_s = float(result['time_s'][-1])
    plant.energy_from_engine_j = float(e_engine[-1])
    return result


def cooling_energy_balance(result: Mapping[str, np.ndarray], params: PlantParams) -> dict[str, float]:
    """
    Cooling-system books over a route run (``simulate_plant``), from independently computed terms.

    heat in: the trace's engine heat (held over each step) and the retarder heat the plant accepted;
    heat rejected: the radiator's own effectiveness model (:func:`aux_plant.cooling.radiator_heat_w`)
    at the plant's flows and temperatures at both ends of each step (trapezoid); heat stored: the
    control volumes' temperatures times the parameter file's heat capacities. None of them is the
    integrator's accumulated energy, so the residual measures the model and the integration
    (including a wrong term), not the integrator's own bookkeeping.

    Returns heat_in_j, heat_stored_j, heat_rejected_j, residual_j and relative_error (|residual| /
    heat_in), and integrator_heat_rejected_j (the integrator's own figure, for comparison).
    """
    dt = float(np.median(np.diff(result['time_s']))) if len(result['time_s']) > 1 else 1.0
    amb, cac = result['ambient_temp_degc'], result['charge_air_heat_w']
    q_start = cooling.radiator_heat_w(params, result['coolant_temp_start_degc'],
                                      result['radiator_coolant_flow_kg_per_s_start'],
                                      result['air_flow_kg_per_s_start'], amb, cac)
    q_end = cooling.radiator_heat_w(params, result['coolant_temp_degc'], result['radiator_coolant_flow_kg_per_s'],
                                    result['air_flow_kg_per_s'], amb, cac)
    rejected = float(np.sum(0.5 * (q_start + q_end)) * dt)
    retarder = 0.5 * (result['retarder_heat_accepted_w_start'] + result['retarder_heat_accepted_w'])
    heat_in = float(np.sum(result['engine_heat_to_coolant_w'] + retarder) * dt)
    caps = cooling.heat_capacities_j_per_k(params)
    ends = np.array([result[f][-1] for f in ('coolant_temp_degc', 'engine_block_temp_degc', 'retarder_temp_degc',
                                             'radiator_temp_degc')])
    t0 = float(result['coolant_temp_start_degc'][0])   # the run starts with every volume at the coolant temperature
    stored = float(caps @ (ends - t0))
    residual = heat_in - stored - rejected
    return {'heat_in_j': heat_in, 'heat_stored_j': stored, 'heat_rejected_j': rejected, 'residual_j': residual,
            'relative_error': abs(residual) / max(abs(heat_in), 1e-9),
            'integrator_heat_rejected_j': float(result['heat_rejected_j'][-1])}
