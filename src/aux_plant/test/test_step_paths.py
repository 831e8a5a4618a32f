"""
The plant step's cheaper paths give bit for bit what the array paths they replace gave.
Each is compared with that path, kept here as the reference (doc/plant.md, "CPU per step (issue 17)").
"""
import math
import struct

import numpy as np
import pytest

from aux_common.interfaces import check_command, PlantInputError, VehicleSample
from aux_plant.electrical import BusStep, ElectricalSystem
from aux_plant.plant import Plant
from aux_plant.plant_params import load_plant_params


def bits(value) -> bytes:
    """A float's IEEE bytes (so 0.0 and -0.0, and NaN payloads, count as different)."""
    return struct.pack('<d', float(value))


def reference_check_command(command):
    """check_command as it was: every value converted, checked and clamped."""
    if command is None:
        return None
    try:
        u = tuple(float(c) for c in command)
    except (TypeError, ValueError):
        raise PlantInputError(f'command must be (u1, u2, u3) numbers or None, got {command!r}') from None
    if len(u) != 3:
        raise PlantInputError(f'command must have 3 values (u1 pump, u2 fan, u3 generator), got {len(u)}')
    for name, c in zip(('u1 pump', 'u2 fan', 'u3 generator'), u):
        if not math.isfinite(c) or c < -1e-9 or c > 1.0 + 1e-9:
            raise PlantInputError(f'command {name} must lie in [0, 1], got {c!r}')
    return tuple(min(max(c, 0.0), 1.0) for c in u)


COMMANDS = [(0.0, 0.5, 1.0), (-0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (-1e-10, 0.5, 1.0 + 1e-10), (0.2, 0.3),
            (0.1, 0.2, 0.3, 0.4), (math.nan, 0.1, 0.1), (0.1, math.inf, 0.1), (0.1, 0.1, -0.5), (1.5, 0.0, 0.0),
            (1, 0, 1), [0.1, 0.2, 0.3], (np.float64(0.3), 0.2, 0.1), np.array([0.3, 0.2, 0.1]), ('a', 0.1, 0.1),
            (True, 0.5, 0.5), 3.0, (5e-324, 0.5, 0.5)]


@pytest.mark.parametrize('command', COMMANDS, ids=[repr(c) for c in COMMANDS])
def test_check_command_answers_as_the_reference_does(command):
    try:
        expected = reference_check_command(command)
    except PlantInputError as exc:
        with pytest.raises(PlantInputError) as got:
            check_command(command)
        assert str(got.value) == str(exc)
        return
    got = check_command(command)
    assert type(got) is tuple and all(type(c) is float for c in got)
    assert [bits(c) for c in got] == [bits(c) for c in expected]


def reference_bus_step(elec: ElectricalSystem, soc, dt_s, load_w, engine_speed_rad_per_s, generator_command):
    """ElectricalSystem.step as it was, on the generator's and buffer's array methods."""
    available = float(elec.generator.available_power_w(engine_speed_rad_per_s))
    requested = (elec.regulator_power_w(soc, load_w) if generator_command is None
                 else generator_command * elec.generator.max_power_w)
    gen = min(max(requested, 0.0), available)
    p_min, p_max = elec.buffer.power_limits_w(soc, dt_s)
    terminal = gen - load_w
    overridden, unserved = False, 0.0
    if terminal > p_max:
        gen = max(load_w + p_max, 0.0)
        terminal = gen - load_w
        overridden = True
    elif terminal < p_min:
        gen = min(load_w + p_min, available)
        terminal = gen - load_w
        overridden = True
        if terminal < p_min:
            unserved = p_min - terminal
            terminal = p_min
    rate = float(elec.buffer.stored_rate_w(terminal))
    new_soc = min(max(soc + rate * dt_s / elec.buffer.capacity_j, elec.buffer.soc_min), elec.buffer.soc_max)
    gen_in = float(elec.generator.input_power_w(gen, engine_speed_rad_per_s))
    return BusStep(soc=new_soc, generator_power_w=gen, generator_input_power_w=gen_in, buffer_power_w=terminal,
                   buffer_loss_w=terminal - rate, unserved_power_w=unserved, generator_overridden=overridden)


@pytest.mark.parametrize('variant', ['electric', 'mechanical'])
def test_the_bus_step_on_floats_is_the_array_step_bit_for_bit(variant):
    elec = ElectricalSystem(load_plant_params(variant))
    rng = np.random.default_rng(17)
    b = elec.buffer
    cases = 0
    for _ in range(3000):
        # past the map's grid both ways, below the generator's least speed, the buffer's limits
        soc = float(rng.choice([b.soc_min, b.soc_max, rng.uniform(b.soc_min, b.soc_max)]))
        load = float(np.float64(rng.uniform(0.0, 20000.0)))      # NumPy scalars, as the plant passes them
        speed = float(rng.choice([0.0, 40.0, rng.uniform(0.0, 300.0)]))
        cmd = None if rng.uniform() < 0.2 else float(rng.choice([0.0, 1.0, rng.uniform(0.0, 1.0)]))
        got = elec.step(soc, 1.0, np.float64(load), np.float64(speed), cmd)
        want = reference_bus_step(elec, soc, 1.0, np.float64(load), np.float64(speed), cmd)
        for field in ('soc', 'generator_power_w', 'generator_input_power_w', 'buffer_power_w', 'buffer_loss_w',
                      'unserved_power_w'):
            assert bits(getattr(got, field)) == bits(getattr(want, field)), (field, soc, load, speed, cmd)
        assert got.generator_overridden == want.generator_overridden
        cases += got.generator_overridden
    assert 0 < cases < 3000      # both branches were taken


def test_the_scalar_generator_methods_are_the_array_ones():
    gen = ElectricalSystem(load_plant_params('electric')).generator
    speeds = [0.0, gen.min_engine_speed_rad_per_s, np.nextafter(gen.min_engine_speed_rad_per_s, 0.0), 50.0, 130.0,
              250.0, 1000.0]
    for n in speeds:
        assert bits(gen.available_power_scalar_w(float(n))) == bits(gen.available_power_w(n))
        for p in (0.0, -5.0, 1.0, 0.3 * gen.max_power_w, gen.max_power_w, 2.0 * gen.max_power_w):
            assert bits(gen.input_power_scalar_w(p, float(n))) == bits(gen.input_power_w(p, n))
    assert gen.available_power_scalar_w(math.nan) == 0.0 == float(gen.available_power_w(math.nan))


def test_the_buffered_cooling_call_is_the_function_and_does_not_alias():
    plant = Plant('electric')
    cool = plant.cooling
    x = cool.initial_state(85.0, 20.0)
    sample = VehicleSample(speed_mps=22.0, engine_speed_rad_per_s=150.0, engine_heat_to_coolant_w=90000.0,
                           charge_air_heat_w=20000.0, ambient_temp_degc=25.0)
    u = plant.cooling_inputs(sample, (0.4, 0.6, 0.2))
    x1, out1 = cool.step_with_outputs(x, u, 1.0)
    xf, out = cool.step_outputs(cool.substeps(1.0))(x, u, 1.0)
    assert x1.tobytes() == np.asarray(xf).ravel().tobytes() and out1.tobytes() == np.asarray(out).ravel().tobytes()
    x2, _ = cool.step_with_outputs(x1, u, 1.0)
    assert not np.array_equal(x1, x2)           # the second call did not overwrite the first result
    assert x1.tobytes() == np.asarray(xf).ravel().tobytes()
    assert x2.tobytes() == np.asarray(cool.step_outputs(cool.substeps(1.0))(x1, u, 1.0)[0]).ravel().tobytes()


def reference_plant_state(header, out):
    """The node's PlantState as it was: a message with the header, then every field set from the output."""
    from aux_common.interfaces import PLANT_STATE_FIELDS
    from aux_msgs.msg import PlantState
    msg = PlantState(header=header)
    for field in PLANT_STATE_FIELDS:
        value = getattr(out, field)
        setattr(msg, field, value if isinstance(value, (str, bool)) else float(value))
    return msg


def message_bits(msg) -> list:
    from aux_msgs.msg import PlantState  # noqa: F401 - the messages' type support
    return [(f, bits(v) if isinstance(v, float) else v) for f, v in
            ((f, getattr(msg, f)) for f in type(msg).get_fields_and_field_types() if f != 'header')]


@pytest.mark.parametrize('variant', ['electric', 'mechanical'])
def test_step_messages_are_the_plant_step_and_the_field_by_field_fill(variant):
    from std_msgs.msg import Header
    from aux_plant import node_step
    a, b = Plant(variant), Plant(variant)
    for p in (a, b):
        p.reset(88.0, 0.5, 25.0)
    held = VehicleSample(speed_mps=20.0, engine_speed_rad_per_s=140.0, engine_heat_to_coolant_w=60000.0,
                         fuel_injected=True, ambient_temp_degc=25.0)
    new = VehicleSample(speed_mps=21.0, engine_speed_rad_per_s=150.0, engine_heat_to_coolant_w=70000.0,
                        retarder_heat_w=5000.0, charge_air_heat_w=1000.0, ambient_temp_degc=24.0,
                        electrical_load_w=1500.0)
    header = Header(frame_id='base_link')
    for command, reason in (((0.3, 0.5, 0.2), ''), (None, 'command stale'), ((1.0, 0.0, 1.0), '')):
        out, state, ext = node_step.step_messages(a, 1.0, held, new, command, reason, header)
        want = reference_plant_state(header, b.step(1.0, held, command, fallback_reason=reason))
        assert message_bits(state) == message_bits(want) and state.header == header
        assert out.fallback_active == (command is None and variant == 'electric')
        # the new sample's measurements, the load the plant used over the step
        assert (ext.v1_heat_to_coolant_w, ext.v3_vehicle_speed_mps, ext.ambient_temp_degc) == (75000.0, 21.0, 24.0)
        assert ext.v4_electrical_load_w == out.electrical_load_w and ext.fuel_injected is False


def test_initial_messages_hold_temperature_and_soc_and_nan_elsewhere():
    from std_msgs.msg import Header
    from aux_plant import node_step
    plant = Plant('electric')
    plant.reset(70.0, 0.6, 10.0)
    state, ext = node_step.initial_messages(plant, VehicleSample(ambient_temp_degc=10.0), Header())
    assert state.coolant_temp_degc == 70.0 and state.soc == 0.6 and state.energy_from_engine_j == 0.0
    assert math.isnan(state.pump_power_w) and math.isnan(state.coolant_flow_kg_per_s)
    assert state.fallback_active and state.fallback_reason == 'no command received yet'
    assert ext.v4_electrical_load_w == plant.params['electrical.default_load_w']


@pytest.mark.parametrize('arrays, step_s, error', [
    (([0.1], [0.2], []), 1.0, 'lengths [1, 1, 0]'),
    (([0.1], [0.2], [0.3]), 0.0, 'needs a positive step'),
    (([0.1, 2.0], [0.2, 0.2], [0.3, 0.3]), 1.0, 'plan: command u1 pump must lie in [0, 1], got 2.0'),
])
def test_a_bad_plan_names_its_problem(arrays, step_s, error):
    from aux_msgs.msg import AuxCommand
    from aux_plant import node_step
    msg = AuxCommand(plan_pump_speed=arrays[0], plan_fan_speed=arrays[1], plan_generator_power=arrays[2],
                     plan_step_s=step_s)
    with pytest.raises(PlantInputError, match=error.replace('[', r'\[').replace(']', r'\]')):
        node_step.command_plan(msg)
    assert node_step.command_plan(AuxCommand()) is None
    good = AuxCommand(plan_pump_speed=[0.1, 1.0], plan_fan_speed=[0.2, 0.0], plan_generator_power=[0.3, 0.5],
                      plan_step_s=2.0)
    assert node_step.command_plan(good) == (2.0, [(0.1, 0.2, 0.3), (1.0, 0.0, 0.5)])
