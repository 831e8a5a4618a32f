"""
The truck's parameter object by hand: road load, the truck at another mass, the declared auxiliaries' file.

Expected figures are computed here from the parameters as read, so the tests hold for any truck the files describe.
"""
import dataclasses
import math

import numpy as np
import pytest

from aux_common.units import G_MPS2
from aux_truck import declaration as decl
from aux_truck.vehicle import CLASS5_DIR, load_vehicle, vehicle_auxiliaries_w, VECTO_DIR, VehicleError


@pytest.mark.parametrize('grade', [0.0, 0.03, -0.05])
def test_road_load_is_grade_rolling_and_air_resistance_by_hand(grade):
    v = load_vehicle(VECTO_DIR)
    speed = np.array([0.0, 10.0, 24.0])
    a = math.atan(grade)
    want = (v.mass_kg * G_MPS2 * (math.sin(a) + v.rolling_resistance * math.cos(a))
            + 0.5 * v.air_density_kg_per_m3 * v.cda_m2 * speed ** 2)
    np.testing.assert_allclose(v.road_load_n(speed, grade), want, rtol=1e-12)
    assert v.cda_at(17.0) == v.cda_m2          # the generic truck: a constant CdA


def test_road_load_of_the_class5_tractor_takes_the_crosswind_cda_at_each_speed():
    v = load_vehicle('vecto_class5_tractor')
    speeds, cdas = v.cda_curve
    s = np.array([speeds[1], 0.5 * (speeds[2] + speeds[3]), 22.0])
    cda = np.interp(s, speeds, cdas)
    assert not np.allclose(cda, v.cda_m2)      # the curve differs from the constant
    np.testing.assert_allclose(v.cda_at(s), cda, rtol=1e-12)
    want = v.mass_kg * G_MPS2 * v.rolling_resistance + 0.5 * v.air_density_kg_per_m3 * cda * s ** 2
    np.testing.assert_allclose(v.road_load_n(s, 0.0), want, rtol=1e-12)


def test_the_class5_tractor_at_another_mass_takes_the_missions_axle_loads():
    v = load_vehicle('vecto_class5_tractor')
    for mission, group in (('long_haul', 'long_haul'), ('regional_delivery', 'other'), ('urban_delivery', 'other')):
        light = v.at_mass(25000.0, mission)
        assert light.mass_kg == 25000.0 and isinstance(light.mass_kg, float)
        want = decl.vecto_rolling_resistance(25000.0, v.axle_loads[group], v.rolling_resistance_exponent)
        assert light.rolling_resistance == pytest.approx(want, rel=1e-12)
        assert dataclasses.replace(light, mass_kg=v.mass_kg, rolling_resistance=v.rolling_resistance) == v
    assert v.axle_loads['long_haul'] != v.axle_loads['other']
    assert v.at_mass(25000.0).rolling_resistance != v.at_mass(25000.0, 'regional_delivery').rolling_resistance
    # a load-dependent RRC: the lighter truck rolls with a higher coefficient (VECTO's exponent 0.9 < 1)
    assert v.at_mass(25000.0).rolling_resistance > v.at_mass(40000.0).rolling_resistance


@pytest.mark.parametrize('mass', [7100.0, 0.0, math.nan, math.inf, '30000'])
def test_a_mass_at_or_below_the_curb_mass_or_not_a_number_is_refused(mass):
    v = load_vehicle('vecto_class5_tractor')
    curb = v.curb_mass_kg
    with pytest.raises(VehicleError, match=f'must be above the curb mass {curb:g} kg'):
        v.at_mass(curb if mass == 7100.0 else mass)


def test_declared_auxiliaries_by_name_or_directory_and_a_missing_file_named(tmp_path):
    by_name = vehicle_auxiliaries_w('vecto_class5_tractor', 'long_haul')
    assert by_name and all(isinstance(w, float) and w > 0.0 for w in by_name.values())
    assert vehicle_auxiliaries_w(CLASS5_DIR, 'long_haul') == by_name
    assert vehicle_auxiliaries_w(str(CLASS5_DIR), 'long_haul') == by_name
    with pytest.raises(VehicleError, match='no auxiliary powers for mission .urban_night'):
        vehicle_auxiliaries_w('vecto_class5_tractor', 'urban_night')
    with pytest.raises(VehicleError, match=r'declaration\.yaml: cannot read declaration facts'):
        vehicle_auxiliaries_w(tmp_path, 'long_haul')
