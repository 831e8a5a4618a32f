"""Electrical system: buffer conservation, limits, regulator, efficiency map, paper's reduced form."""
import numpy as np
import pytest

from aux_controller.model import ControlModelParams, f2
from aux_plant.electrical import ElectricalSystem
from aux_plant.plant_params import load_plant_params


@pytest.fixture
def elec():
    return ElectricalSystem(load_plant_params('electric'))


def test_buffer_energy_in_equals_stored_plus_losses(elec):
    rng = np.random.default_rng(4)
    soc, dt = 0.5, 1.0
    cap = elec.buffer.capacity_j
    e_terminal = e_loss = 0.0
    for k in range(3000):
        load = float(rng.uniform(500.0, 16000.0))
        cmd = float(rng.uniform(0.0, 1.0))
        b = elec.step(soc, dt, load, 130.0, cmd)
        assert elec.buffer.soc_min <= b.soc <= elec.buffer.soc_max
        # Bus balance every step: generator = buffer terminal power + served load.
        assert b.generator_power_w == pytest.approx(b.buffer_power_w + load - b.unserved_power_w, abs=1e-6)
        assert b.generator_power_w <= elec.generator.max_power_w + 1e-9
        e_terminal += b.buffer_power_w * dt
        e_loss += b.buffer_loss_w * dt
        soc = b.soc
    stored = (soc - 0.5) * cap
    assert e_terminal == pytest.approx(stored + e_loss, rel=1e-9, abs=1e-3)
    assert e_loss > 0.0


def test_limits_redispatch_the_generator(elec):
    full = elec.step(elec.buffer.soc_max, 1.0, 2000.0, 130.0, 1.0)
    assert full.generator_overridden and full.generator_power_w == pytest.approx(2000.0)
    assert full.soc == pytest.approx(elec.buffer.soc_max)
    empty = elec.step(elec.buffer.soc_min, 1.0, 3000.0, 130.0, 0.0)   # within the rating at 130 rad/s
    assert empty.generator_overridden and empty.generator_power_w == pytest.approx(3000.0)
    beyond = elec.step(elec.buffer.soc_min, 1.0, 25000.0, 130.0, 0.0)
    assert beyond.unserved_power_w == pytest.approx(25000.0 - float(elec.generator.available_power_w(130.0)))
    stopped = elec.step(0.5, 1.0, 1000.0, 0.0, 1.0)  # engine stopped: no generation
    assert stopped.generator_power_w == 0.0 and stopped.buffer_power_w == pytest.approx(-1000.0)


def test_regulator_charges_to_target_then_serves_the_load():
    e = ElectricalSystem(load_plant_params('mechanical'))
    soc = 0.5
    for _ in range(5000):
        b = e.step(soc, 1.0, 1200.0, 130.0, None)
        soc = b.soc
    assert soc == pytest.approx(e.soc_target, abs=0.02)
    b = e.step(e.soc_target + 0.05, 1.0, 1200.0, 130.0, None)
    assert b.generator_power_w == pytest.approx(1200.0) and b.buffer_power_w == pytest.approx(0.0)


def test_soc_rate_is_the_papers_reduced_form(elec):
    """x2' = psi - c7 psi^2 with psi = P / capacity and c7 = k capacity (model (1)'s f2)."""
    cap, k = elec.buffer.capacity_j, elec.buffer.k_per_w
    pmax = elec.generator.max_power_w
    c = ControlModelParams(c7=k * cap, c8=pmax / cap, c9=1.0 / cap, c10=0.0, c11=0.0)
    for u3, load in [(0.8, 3000.0), (0.1, 9000.0), (0.5, 9000.0)]:
        b = elec.step(0.5, 1.0, load, 215.0, u3)   # 2053 rpm: the full rating is available
        assert not b.generator_overridden
        assert (b.soc - 0.5) / 1.0 == pytest.approx(f2(0.0, 0.0, u3, load, c), rel=1e-9)


def test_efficiency_map_at_grid_points_and_input_power(elec):
    p = elec.params
    table = p['generator.efficiency']
    for i, rpm in enumerate(p['generator.efficiency_speed_rpm']):
        for j, frac in enumerate(p['generator.efficiency_power_fraction']):
            if frac == 0:
                continue
            power = frac * elec.generator.max_power_w
            w = rpm * np.pi / 30
            assert float(elec.generator.efficiency(power, w)) == pytest.approx(table[i][j])
            assert float(elec.generator.input_power_w(power, w)) == pytest.approx(power / table[i][j])
    assert float(elec.generator.input_power_w(0.0, 130.0)) == 0.0


def test_efficiency_map_is_bilinear_between_grid_points(elec):
    p = elec.params
    table = np.asarray(p['generator.efficiency'])
    n0, n1 = p['generator.efficiency_speed_rpm'][1:3]
    f0, f1 = p['generator.efficiency_power_fraction'][1:3]
    mid = 0.25 * (table[1, 1] + table[1, 2] + table[2, 1] + table[2, 2])
    power = 0.5 * (f0 + f1) * elec.generator.max_power_w
    assert float(elec.generator.efficiency(power, 0.5 * (n0 + n1) * np.pi / 30)) == pytest.approx(mid)
    # clamped outside the grid
    assert float(elec.generator.efficiency(power, 5000 * np.pi / 30)) == pytest.approx(
        0.5 * (table[-1, 1] + table[-1, 2]))


def test_rating_over_engine_speed_and_buffer_power_limits_of_the_24v_variant():
    """Bosch HD 28 V alternator (2.28 kW at 500 rpm, 4.2 kW at 2000 rpm engine) and the LFP's 0.5 C / 1 C limits."""
    e = ElectricalSystem(load_plant_params('electric', electrical='24v_lundell_lfp'))
    rpm = 2 * np.pi / 60
    assert float(e.generator.available_power_w(1250.0 * rpm)) == pytest.approx(3240.0)
    assert float(e.generator.available_power_w(300.0 * rpm)) == 0.0      # below the minimum speed
    charging = e.step(0.5, 1.0, 500.0, 2000.0 * rpm, 1.0)                 # 4.2 kW against 0.5 kW of load
    assert charging.generator_overridden
    assert charging.buffer_power_w == pytest.approx(2560.0)               # 100 A x 25.6 V
    assert charging.generator_power_w == pytest.approx(3060.0)
    draining = e.step(0.5, 1.0, 9000.0, 2000.0 * rpm, 0.0)                # 9 kW with the generator off
    assert draining.buffer_power_w == pytest.approx(-5120.0)              # 200 A x 25.6 V
    assert draining.generator_power_w == pytest.approx(9000.0 - 5120.0)
    assert draining.unserved_power_w == 0.0


def test_24v_variant_runs_the_fan_from_the_crankshaft():
    """The viscous fan kept: its power is taken from the engine, not from the bus, and u2 is ignored."""
    from aux_common.interfaces import VehicleSample
    from aux_plant.plant import Plant
    sample = VehicleSample(speed_mps=22.0, engine_speed_rad_per_s=125.7, engine_heat_to_coolant_w=80e3,
                           fuel_injected=True, electrical_load_w=1200.0)
    outs = []
    for u2 in (0.1, 0.9):
        plant = Plant(load_plant_params('electric', electrical='24v_lundell_lfp'))
        plant.reset(85.0, 0.5, 20.0)
        outs.append(plant.step(1.0, sample, (0.5, u2, 0.0)))
    low, high = outs
    assert low.fan_speed == pytest.approx(high.fan_speed)
    assert low.fan_power_w > 0.0
    # generator off: the bus (v4 + pump) is served by the buffer, the engine pays the fan only
    assert low.buffer_power_w == pytest.approx(-(1200.0 + low.pump_power_w), rel=1e-9)
    assert low.aux_power_from_engine_w == pytest.approx(low.fan_power_w)


@pytest.mark.parametrize('variant', ['48v_bsg_li_ion', '24v_lundell_lfp', 'legacy_18kw'])
def test_controller_reads_the_rating_curve_the_plant_caps_with(variant):
    """The variant's curve in aux_common (the controller's u3 bound) equals the plant generator's, 0 to 3000 rpm."""
    from aux_common.config import load_electrical_variant
    e = ElectricalSystem(load_plant_params('electric', electrical=variant))
    speed = np.linspace(0.0, 3000.0, 601) * 2 * np.pi / 60
    plant = np.asarray(e.generator.available_power_w(speed), dtype=float)
    assert plant.max() > 0.0 and plant.min() == 0.0    # the curve and the cut-off are both in the range
    assert np.asarray(load_electrical_variant(variant).available_power_w(speed)) == pytest.approx(plant, abs=1e-9)


def test_regulator_charge_power_ramps_over_its_band_below_the_target(elec):
    # The reference regulator: the loads, plus the charge power in full from REGULATOR_BAND below the target, ramped
    # linearly to none at the target, none above it.
    from aux_plant.electrical import REGULATOR_BAND
    target, charge = elec.soc_target, elec.charge_power_w
    assert charge > 0.0
    assert elec.regulator_power_w(target - 5 * REGULATOR_BAND, 1500.0) == pytest.approx(1500.0 + charge)
    assert elec.regulator_power_w(target - REGULATOR_BAND, 1500.0) == pytest.approx(1500.0 + charge)
    assert elec.regulator_power_w(target - 0.25 * REGULATOR_BAND, 1500.0) == pytest.approx(1500.0 + 0.25 * charge)
    assert elec.regulator_power_w(target, 1500.0) == pytest.approx(1500.0)
    assert elec.regulator_power_w(target + 0.1, 1500.0) == pytest.approx(1500.0)
    # and the step asks the generator for it (within the rating, the buffer not at a limit)
    b = elec.step(target - 5 * REGULATOR_BAND, 1.0, 1500.0, 215.0, None)
    assert b.generator_power_w == pytest.approx(min(1500.0 + charge, float(elec.generator.available_power_w(215.0))))


def test_a_full_buffer_without_load_stops_the_generator_and_the_flags_are_booleans(elec):
    b = elec.step(elec.buffer.soc_max, 1.0, 0.0, 130.0, 1.0)
    assert b.generator_power_w == 0.0 and b.buffer_power_w == 0.0 and b.generator_input_power_w == 0.0
    assert b.soc == elec.buffer.soc_max and b.generator_overridden is True
    free = elec.step(0.5, 1.0, 2000.0, 130.0, 0.3)     # within every limit: the command as it is
    assert free.generator_overridden is False and free.unserved_power_w == 0.0
    assert free.generator_power_w == pytest.approx(0.3 * elec.generator.max_power_w)


def test_without_efficiency_the_step_leaves_the_engine_power_unknown(elec):
    # with_efficiency=False skips the efficiency map (the engine-side power is NaN); the bus is the same.
    a = elec.step(0.5, 1.0, 2000.0, 130.0, 0.3)
    b = elec.step(0.5, 1.0, 2000.0, 130.0, 0.3, with_efficiency=False)
    assert np.isnan(b.generator_input_power_w) and a.generator_input_power_w > a.generator_power_w
    assert (b.soc, b.generator_power_w, b.buffer_power_w) == (a.soc, a.generator_power_w, a.buffer_power_w)


def test_efficiency_map_below_a_quarter_load_and_held_at_every_edge_of_its_grid(elec):
    # Between the 0 and 25 % columns the map is still bilinear (a small load is not given the 25 % figure); outside the
    # grid, in speed or power, the edge's value holds (the docstring's clamp), on every side.
    gen = elec.generator
    p = elec.params
    table = np.asarray(p['generator.efficiency'])
    speeds = p['generator.efficiency_speed_rpm']
    rpm_w = np.pi / 30
    tenth = 0.1 * gen.max_power_w                                  # 40 % of the way from the 0 to the 25 % column
    assert float(gen.efficiency(tenth, speeds[1] * rpm_w)) == pytest.approx(0.6 * table[1, 0] + 0.4 * table[1, 1])
    assert float(gen.input_power_w(tenth, speeds[1] * rpm_w)) == pytest.approx(
        tenth / (0.6 * table[1, 0] + 0.4 * table[1, 1]))
    for rpm, row in ((0.5 * speeds[0], 0), (2.0 * speeds[-1], -1)):
        assert float(gen.efficiency(0.5 * gen.max_power_w, rpm * rpm_w)) == pytest.approx(table[row, 2]), rpm
    for power, col in ((1.5 * gen.max_power_w, -1), (-0.2 * gen.max_power_w, 0)):
        assert float(gen.efficiency(power, speeds[2] * rpm_w)) == pytest.approx(table[2, col]), power
    # half a watt is still taken from the engine (nothing is free above zero output)
    assert float(gen.input_power_w(0.5, speeds[2] * rpm_w)) == pytest.approx(0.5 / table[2, 0], rel=1e-3)


def test_terminal_power_for_a_stored_rate_inverts_the_loss_parabola(elec):
    """P - k P^2 = rate: the smaller root for either sign; beyond the apex (rate >= 1 / 4k) the apex P = 1 / 2k."""
    b = elec.buffer
    k = b.k_per_w
    assert k > 0.0
    for rate_w in (-20e3, -1e3, 0.0, 1e3, 20e3, 0.9 / (4.0 * k)):
        p = b.terminal_power_for_rate_w(rate_w)
        assert float(b.stored_rate_w(p)) == pytest.approx(rate_w, rel=1e-12, abs=1e-9)
        assert abs(p) <= 1.0 / (2.0 * k)   # the root of smaller magnitude
    assert b.terminal_power_for_rate_w(1.0 / (4.0 * k)) == pytest.approx(1.0 / (2.0 * k), rel=1e-6)
    assert b.terminal_power_for_rate_w(2.0 / k) == 1.0 / (2.0 * k)


def test_power_limits_over_a_step_of_two_seconds(elec):
    """The room to each SOC limit over dt (E (soc_max - soc) / dt up), as terminal power, within the C-rate limits."""
    b = elec.buffer
    b.soc_min, b.soc_max = 0.2, 0.9   # a window off 0 and 1, so soc - soc_min and soc_max - soc are not soc alone
    soc = b.soc_min + 1e-4
    low, high = b.power_limits_w(soc, 2.0)
    room_down_w = (soc - b.soc_min) * b.capacity_j / 2.0
    assert float(b.stored_rate_w(low)) == pytest.approx(-room_down_w, rel=1e-9)
    assert high == pytest.approx(min(b.terminal_power_for_rate_w((b.soc_max - soc) * b.capacity_j / 2.0),
                                     b.charge_power_max_w), rel=1e-12)
    soc = b.soc_max - 1e-4
    low, high = b.power_limits_w(soc, 2.0)
    assert float(b.stored_rate_w(high)) == pytest.approx((b.soc_max - soc) * b.capacity_j / 2.0, rel=1e-9)
    assert low == pytest.approx(-b.discharge_power_max_w)
