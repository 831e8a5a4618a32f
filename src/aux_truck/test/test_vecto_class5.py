"""
The second truck (VECTO's class-5 tractor), VECTO's declaration driver, the 1 m cycle start, the cross-check.

Hand-computed cases and VECTO's own results: the vsum's rolling-resistance work, the dynamic radius
of the 2015 truck's identical tyre, the cross-wind formula with zero yaw coefficients, and the
vsum's fuel consumption on its six missions.
"""
import dataclasses
import math

import numpy as np
import pytest

from aux_common.signals import Route
from aux_common.units import G_MPS2
from aux_truck import declaration as decl
from aux_truck.driver import PAPER_DRIVER, VECTO_DRIVER
from aux_truck.routes import load_vdri, RouteError
from aux_truck.simulation import simulate_route
from aux_truck.vecto_crosscheck import read_vsum
from aux_truck.vehicle import CLASS5_DIR, load_vehicle, merge_speed_lines, vehicle_auxiliaries_w, VehicleError


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text, encoding='utf-8')
    return path


# ------------------------------------------------------------------------------------------------
# Routes: a VECTO cycle may start past 0 m (VDRI.md: <s> is the travelled distance)

def test_vdri_starting_past_zero_counts_from_its_first_row(tmp_path):
    rows = '5,0,0,2\n105,60,1.0,0\n305,50,-2.0,0\n505,0,0,2\n'
    shifted = load_vdri(write(tmp_path, 'late.vdri', '<s>,<v>,<grad>,<stop>\n' + rows))
    zero_rows = '0,0,0,2\n100,60,1.0,0\n300,50,-2.0,0\n500,0,0,2\n'
    zero = load_vdri(write(tmp_path, 'zero.vdri', '<s>,<v>,<grad>,<stop>\n' + zero_rows))
    np.testing.assert_array_equal(shifted.distance_m, [0.0, 100.0, 300.0, 500.0])
    for field in ('distance_m', 'altitude_m', 'grade', 'speed_limit_mps', 'stop_duration_s'):
        np.testing.assert_array_equal(getattr(shifted, field), getattr(zero, field))
    assert 'first row at 5 m' in shifted.provenance


def test_vdri_negative_start_is_rejected(tmp_path):
    path = write(tmp_path, 'neg.vdri', '<s>,<v>,<grad>,<stop>\n-5,0,0,2\n100,60,0,0\n')
    with pytest.raises(RouteError, match=r'line 2: distance must not be negative, starts at -5'):
        load_vdri(path)


def test_vecto339_urban_delivery_head_loads_and_the_vecto_driver_reaches_every_stop(tmp_path):
    # The first rows of VECTO 3.3.9's UrbanDelivery.vdri (it starts at 1 m, which was refused), with
    # stops added, driven to its end by the VECTO driver (look-ahead coasting must not stall before a stop).
    rows = ['1,0,0,1', '2,85,0,0', '25,85,1.233905,0', '800,50,0.5,0', '1500,0,0,20', '1501,70,-1.0,0',
            '3000,0,0,10', '3001,40,0,0', '3600,0,0,0']
    route = load_vdri(write(tmp_path, 'ud339.vdri', '\ufeff<s>,<v>,<grad>,<stop>\n' + '\n'.join(rows) + '\n'))
    assert route.length_m == 3599.0 and route.stop_duration_s[0] == 1.0
    trace = simulate_route(route, driver='vecto')
    # the last sample is the start of the step that arrives (at most 10 m at creep speed)
    assert route.length_m - 10.0 <= trace.distance_m[-1] <= route.length_m
    for stop_m, stop_s in ((1499.0, 20.0), (2999.0, 10.0)):
        at_stop = (np.abs(trace.distance_m - stop_m) < 1e-6) & (trace.speed_mps == 0.0)
        assert np.count_nonzero(at_stop) * trace.dt_s >= stop_s


# ------------------------------------------------------------------------------------------------
# Vehicle files

def test_split_speed_lines_are_merged_and_a_clean_map_is_unchanged():
    vmap = np.array([[751.0, -140.0, 0.0], [750.9, 0.0, 1650.0], [750.9, 1000.0, 15000.0],
                     [900.0, 0.0, 2000.0], [900.0, 1000.0, 18000.0]])
    merged = merge_speed_lines(vmap)
    np.testing.assert_allclose(np.unique(merged[:, 0]), [750.95, 900.0])
    np.testing.assert_array_equal(merged[:, 1:], vmap[:, 1:])
    clean = np.array([[600.0, 0.0, 1.0], [800.0, 0.0, 2.0]])
    assert merge_speed_lines(clean) is clean


def test_class5_fuel_map_between_split_lines_lies_between_its_neighbours():
    v = load_vehicle('vecto_class5_tractor')
    rpm = math.pi / 30.0
    # 325kW.vmap at 213.4 N m: 4157.795 g/h at 750.9 rpm, 5059.x at 901.x rpm (the lines the split broke)
    lo = v.fuel_rate_kg_per_s(750.95 * rpm, 213.4).item() * 3.6e6
    mid = v.fuel_rate_kg_per_s(826.0 * rpm, 213.4).item() * 3.6e6
    hi = v.fuel_rate_kg_per_s(901.9 * rpm, 213.4).item() * 3.6e6
    assert lo == pytest.approx(4157.795, rel=1e-6)
    assert lo < mid < hi


def test_class5_truck_from_its_job_and_the_declaration_tables():
    v = load_vehicle('vecto_class5_tractor')
    generic = load_vehicle()
    assert (v.curb_mass_kg, v.cda_m2, v.axle_ratio) == (8229.0, 5.3, 2.64)
    assert (v.gear_ratios[0], v.gear_ratios[-1]) == (14.93, 1.0)
    assert v.mass_kg == 40000.0 and v.fuel_density_kg_per_l == 0.832
    # Wheels.csv 1012.5 mm x Rims.csv 3.03 / 2 pi: the 2015 truck's .vveh gives 488.2675 mm for the same tyre
    assert v.wheel_radius_m == pytest.approx(generic.wheel_radius_m, abs=1e-6)
    # 6 tractor wheels (14.9 kg m^2) + 6 trailer wheels 385/65 R22.5 (19.2 kg m^2)
    assert v.wheel_inertia_kg_m2 == pytest.approx(6 * 14.9 + 6 * 19.2)
    assert v.engine_inertia_kg_m2 == 5.1498 and v.traction_interruption_s == 1.0
    # VECTO standard values, indirect gear at 1200 rpm and 2000 N m: 20 + 0.012 1200 + 0.04 1800 = 106.4 N m;
    # the affine fit over the XML's grid is within 5 N m of it
    c = v.gearbox_loss_indirect
    assert c[0] + c[1] * 1200 * math.pi / 30 + c[2] * 2000 == pytest.approx(106.4, abs=5.0)


def test_class5_rolling_resistance_reproduces_the_vsum_rolling_work():
    v = load_vehicle('vecto_class5_tractor')
    for row in read_vsum():
        if not row['Cycle [-]'].startswith('LongHaul'):
            continue
        mass = row['Mass [kg]'] + row['Loading [kg]']
        implied = row['E_roll [kWh]'] * 3.6e6 / (mass * G_MPS2 * row['distance [km]'] * 1e3)
        assert v.at_mass(mass).rolling_resistance == pytest.approx(implied, rel=2e-3)


def test_at_mass_keeps_the_generic_trucks_constant_rrc_and_rejects_a_mass_below_curb():
    g = load_vehicle()
    assert g.at_mass(20000.0).rolling_resistance == g.rolling_resistance
    assert g.at_mass(20000.0) == dataclasses.replace(g, mass_kg=20000.0)
    with pytest.raises(VehicleError, match='gross mass 5000.0 kg must be above the curb mass 7100 kg'):
        g.at_mass(5000.0)


def test_crosswind_curve_without_yaw_drag_is_the_mean_dynamic_pressure_ratio():
    speeds, cda = decl.crosswind_cda_curve(5.0, 4.0, 'TractorSemitrailer', coefficients=(0.0, 0.0, 0.0))
    heights = (np.arange(10) + 0.5) / 10 * 4.0
    wind2 = np.mean((3.0 * (heights / 4.0) ** 0.2) ** 2)
    # <(v + w cos a)^2 + (w sin a)^2> = v^2 + w^2 when the cos term averages out over 0..180 deg
    np.testing.assert_allclose(cda[1:], 5.0 * (1.0 + wind2 / speeds[1:] ** 2), rtol=1e-12)
    assert cda[0] == cda[1]


def test_gross_mass_from_the_segment_table():
    seg = decl.segment('Tractor', '4x2', 18.0)
    assert seg.hdv_class == 5 and seg.trailer == 'ST1'
    assert decl.gross_mass_kg(8229.0, seg, 'long_haul', 'reference') == 8229.0 + 7500.0 + 19300.0
    assert decl.gross_mass_kg(8229.0, seg, 'regional_delivery', 'low') == 8229.0 + 7500.0 + 2600.0
    assert decl.gross_mass_kg(7100.0, seg, 'long_haul', 'full') == 40000.0
    assert decl.gross_mass_kg(7100.0, seg, 'long_haul', 5000.0) == 7100.0 + 7500.0 + 5000.0
    with pytest.raises(decl.DeclarationError, match='no urban_delivery payloads'):
        decl.gross_mass_kg(7100.0, seg, 'urban_delivery', 'reference')


def test_declared_auxiliaries_equal_the_vsum_auxiliary_energy():
    for row in read_vsum():
        mission = 'long_haul' if row['Cycle [-]'].startswith('LongHaul') else 'regional_delivery'
        declared = sum(vehicle_auxiliaries_w('vecto_class5_tractor', mission).values())
        assert declared == pytest.approx(row['E_aux_sum [kWh]'] * 3.6e6 / row['time [s]'], rel=2e-3)


# ------------------------------------------------------------------------------------------------
# The VECTO driver

def _dip_route():
    """Flat at 80 km/h, a 600 m dip at -4 %, flat again."""
    d = np.arange(0.0, 6000.0, 100.0)
    grade = np.where((d >= 2000.0) & (d < 2600.0), -0.04, 0.0)
    alt = np.concatenate([[0.0], np.cumsum(grade[:-1] * 100.0)])
    return Route(name='dip', distance_m=d, altitude_m=alt, grade=grade, speed_limit_mps=np.full(d.size, 80 / 3.6),
                 stop_duration_s=np.zeros(d.size))


def test_vecto_driver_brakes_back_to_the_target_after_a_dip_the_paper_driver_rolls_on():
    route = _dip_route()
    paper = simulate_route(route)
    vecto = simulate_route(route, driver='vecto')
    after = lambda tr: (tr.distance_m >= 2600.0) & (tr.distance_m < 3200.0)  # noqa: E731
    braking = lambda tr: tr.brake_power_w + tr.retarder_power_w            # noqa: E731
    assert np.max(braking(vecto)[after(vecto)]) > 50e3     # it brakes once the grade is no longer negative
    assert np.max(braking(paper)[after(paper)]) == 0.0     # the paper's driver keeps the speed for later
    dip = (vecto.distance_m > 2000.0) & (vecto.distance_m < 2600.0)
    assert np.max(vecto.speed_mps[dip]) <= (80.0 + 5.0) / 3.6 + 0.3   # overspeed target + 5 km/h on the dip


def test_paper_driver_is_the_default_and_the_vecto_driver_differs():
    route = _dip_route()
    default = simulate_route(route)
    explicit = simulate_route(route, driver=PAPER_DRIVER)
    for name, value in default.as_dict().items():
        np.testing.assert_array_equal(value, explicit.as_dict()[name])
    assert VECTO_DRIVER != PAPER_DRIVER
    with pytest.raises(ValueError, match="unknown driver 'fast'"):
        simulate_route(route, driver='fast')


# ------------------------------------------------------------------------------------------------
# The cross-check against VECTO's declaration results

@pytest.mark.slow
def test_crosscheck_within_five_percent_of_the_vsum():
    from aux_truck.vecto_crosscheck import crosscheck, TOLERANCE
    results = crosscheck()
    assert len(results) == 6
    assert {(r['cycle'], r['loading']) for r in results} == {
        (c, ld) for c in ('LongHaul', 'RegionalDelivery') for ld in ('empty', 'reference', 'full')}
    for r in results:
        assert abs(r['difference']) <= TOLERANCE, r
        assert abs(r['ours_time_s'] / r['vecto_time_s'] - 1.0) < 0.03, r   # the same cycle, driven alike


def test_class5_files_carry_their_notice():
    assert (CLASS5_DIR / 'NOTICE-VECTO.md').is_file() and (CLASS5_DIR / 'LICENSE-EUPL.txt').is_file()
    assert (decl.DECLARATION_DIR / 'NOTICE-VECTO.md').is_file()
