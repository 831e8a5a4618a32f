"""
The truck's parameter object by hand: road load, the truck at another mass, the declared auxiliaries' file.

Expected figures are computed here from the parameters as read, so the tests hold for any truck the files describe.
"""
import dataclasses
import math

import numpy as np
import pytest

from aux_common.units import G_MPS2, RPM
from aux_truck import declaration as decl
from aux_truck.vehicle import CLASS5_DIR, load_vehicle, VECTO_DIR, vehicle_auxiliaries_w, VehicleError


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


def test_the_class5_tractor_read_through_its_job_against_its_files_read_here():
    import json
    v = load_vehicle('vecto_class5_tractor')

    def body(name):
        return json.loads((CLASS5_DIR / name).read_text(encoding='utf-8-sig'))['Body']
    veh, eng = body('Class5_Tractor.vveh'), body('Engine_325kW_12.7l.veng')
    fld = np.loadtxt(CLASS5_DIR / '325kW.vfld', delimiter=',', skiprows=1, encoding='utf-8-sig')
    rpm = math.pi / 30.0
    assert v.name == CLASS5_DIR.name
    assert v.idle_speed_rad_per_s == pytest.approx(float(veh['IdlingSpeed'] or eng['IdlingSpeed']) * rpm)
    np.testing.assert_allclose(v.full_load_speed_rad_per_s, fld[:, 0] * rpm)
    np.testing.assert_allclose(v.full_load_torque_nm, fld[:, 1])
    assert v.max_engine_speed_rad_per_s == pytest.approx(fld[-1, 0] * rpm)
    assert v.displacement_m3 == pytest.approx(float(eng['Displacement']) * 1e-6)
    # the fuel map in kg/s: its fuel at the map's own points [g/h] / 3.6e6 (the speed lines merged within 1 rpm)
    vmap = np.loadtxt(CLASS5_DIR / '325kW.vmap', delimiter=',', skiprows=1, encoding='utf-8-sig')
    np.testing.assert_allclose(np.sort(v.fuel_map[:, 2]), np.sort(vmap[:, 2]) / 3.6e6, rtol=1e-12)
    assert np.max(np.abs(np.sort(v.fuel_map[:, 0]) - np.sort(vmap[:, 0]) * rpm)) < 1.0 * rpm
    # rolling resistance at the full 40 t by VECTO's formula with the long-haul axle shares
    assert v.rolling_resistance == pytest.approx(
        decl.vecto_rolling_resistance(v.mass_kg, v.axle_loads['long_haul'], 0.9), rel=1e-12)
    assert set(v.axle_loads) == {'long_haul', 'other'}
    # the wheel radius from the tyre and rim tables (the .vveh gives none)
    assert float(veh.get('rdyn') or 0.0) == 0.0 and 0.45 < v.wheel_radius_m < 0.55
    # standard-value losses (declaration.yaml): direct gear 14 + 0.012 max(n, 600) + 0.01 (|T| - 200) N m, axle
    # 45.6 + 0.02 |T| N m: their affine fits within a few N m at 1200 rpm and 2000 N m
    c = v.gearbox_loss_direct
    assert c[0] + c[1] * 1200 * rpm + c[2] * 2000 == pytest.approx(14.0 + 0.012 * 1200 + 0.01 * 1800, abs=3.0)
    c = v.axle_loss
    assert c[0] + c[1] * 1200 * rpm + c[2] * 2000 == pytest.approx(45.6 + 0.02 * 2000, abs=3.0)
    assert c[1] == pytest.approx(0.0, abs=1e-6)         # no speed term in the axle's standard values
    # the retarder's drag map (the 2015 truck's, declaration.yaml) reproduced by its quadratic fit
    table = np.loadtxt(VECTO_DIR / 'Retarder.vrlm', delimiter=',', skiprows=1, encoding='utf-8-sig')
    d = v.retarder_drag
    np.testing.assert_allclose(d[0] + d[1] * table[:, 0] * rpm + d[2] * (table[:, 0] * rpm) ** 2, table[:, 1],
                               rtol=0.01)
    # the cross-wind CdA curve of its segment
    assert v.cda_curve is not None and np.all(np.asarray(v.cda_curve[1]) >= v.cda_m2)


def _class5_copy(tmp_path, edit_vehicle=None, declaration=None):
    """The class-5 job copied beside a link to the generic truck's files (its retarder map), the vehicle file edited."""
    import json
    import shutil
    d = tmp_path / 'vecto_class5_tractor'
    shutil.copytree(CLASS5_DIR, d)
    (tmp_path / 'vecto').symlink_to(VECTO_DIR)
    if edit_vehicle is not None:
        path = d / 'Class5_Tractor.vveh'
        doc = json.loads(path.read_text(encoding='utf-8-sig'))
        edit_vehicle(doc['Body'])
        path.write_text(json.dumps(doc), encoding='utf-8')
    if declaration is not None:
        (d / 'declaration.yaml').write_text(declaration)
    return d


def test_a_job_whose_vehicle_file_gives_rdyn_and_its_own_idling_speed_takes_them(tmp_path):
    # The bundled tractor has rdyn 0 (the radius from the tyre and rim by the declaration rules) and the engine's
    # idling speed (600 rpm) in its vehicle file too: a vehicle file with its own values must win.
    base = load_vehicle(CLASS5_DIR)
    assert base.idle_speed_rad_per_s == pytest.approx(600.0 * math.pi / 30.0)

    def edit(body):
        body['rdyn'] = 510.0
        body['IdlingSpeed'] = 650.0

    truck = load_vehicle(_class5_copy(tmp_path, edit))
    assert truck.wheel_radius_m == pytest.approx(0.510, rel=1e-12)
    assert truck.idle_speed_rad_per_s == pytest.approx(650.0 * math.pi / 30.0, rel=1e-12)
    assert truck.mass_kg == base.mass_kg and truck.rolling_resistance == base.rolling_resistance


def test_a_job_without_an_idling_speed_in_its_vehicle_file_takes_the_engines(tmp_path):
    def edit(body):
        body['IdlingSpeed'] = 0.0

    truck = load_vehicle(_class5_copy(tmp_path, edit))
    assert truck.idle_speed_rad_per_s == pytest.approx(600.0 * math.pi / 30.0, rel=1e-12)
    assert truck.wheel_radius_m == load_vehicle(CLASS5_DIR).wheel_radius_m


def test_a_job_with_a_broken_declaration_file_is_refused_naming_it(tmp_path):
    d = _class5_copy(tmp_path)
    (d / 'declaration.yaml').unlink()
    with pytest.raises(VehicleError, match='declaration.yaml: cannot read declaration facts: '):
        load_vehicle(d)
    d1 = _class5_copy(tmp_path / 'a', declaration='segment: [unclosed\n')
    with pytest.raises(VehicleError, match='declaration.yaml: not valid YAML: line 2'):
        load_vehicle(d1)
    d2 = _class5_copy(tmp_path / 'b', declaration='segment: {}\n')
    with pytest.raises(VehicleError, match=f'^{d2}: cannot read the VECTO job and its files: '):
        load_vehicle(d2)


def _vmap_g_per_h(v, rpm, torque_nm):
    """The fuel of a node of the truck's .vmap [g/h], looked up in its rows as read."""
    rows = v.fuel_map[np.isclose(v.fuel_map[:, 0], rpm * RPM) & (v.fuel_map[:, 1] == torque_nm)]
    assert len(rows) == 1, (rpm, torque_nm)
    return rows[0, 2] * 3.6e6


def test_fuel_outside_the_maps_speed_range_is_the_fuel_on_its_first_or_last_speed_line():
    # The generic truck's map spans 560-2100 rpm (.vmap); below or above, the speed is held on the edge line:
    # 300 rpm at 400 N m is the 560 rpm node, 2500 rpm at 400 N m the 2100 rpm node.
    v = load_vehicle(VECTO_DIR)
    assert v.fuel_map[:, 0].min() == pytest.approx(560 * RPM) and v.fuel_map[:, 0].max() == pytest.approx(2100 * RPM)
    for rpm, edge in ((300.0, 560), (0.0, 560), (2500.0, 2100), (4000.0, 2100)):
        assert v.fuel_rate_kg_per_s(rpm * RPM, 400.0) * 3.6e6 == pytest.approx(_vmap_g_per_h(v, edge, 400), rel=1e-12)
    # and the torque is held on the edge line's own full-load torque (.vfld: 1180 N m at 560, 1100 N m at 2100 rpm)
    assert v.fuel_rate_kg_per_s(300.0 * RPM, 3000.0) * 3.6e6 == pytest.approx(_vmap_g_per_h(v, 560, 1180), rel=1e-12)
    assert v.fuel_rate_kg_per_s(2500.0 * RPM, 3000.0) * 3.6e6 == pytest.approx(_vmap_g_per_h(v, 2100, 1100),
                                                                               rel=1e-12)


def test_fuel_above_the_full_load_torque_is_the_fuel_at_full_load():
    # 1200 rpm: full load 2300 N m (.vfld), whose fuel is the .vmap node 54932 g/h; asked for more, the engine
    # gives its full load (the map's last slope continued would give 54932 + 3149 * 27 g/h at 5000 N m).
    v = load_vehicle(VECTO_DIR)
    assert float(v.full_load_torque(1200 * RPM)) == 2300.0
    for torque in (2300.0, 2300.5, 5000.0):
        assert v.fuel_rate_kg_per_s(1200 * RPM, torque) * 3.6e6 == pytest.approx(_vmap_g_per_h(v, 1200, 2300),
                                                                                 rel=1e-12)


def test_fuel_just_above_the_drag_torque_is_on_the_maps_line_and_at_or_below_it_cut():
    # 1200 rpm: drag -179 N m with 0 g/h, 0 N m with 3307 g/h (.vmap): half a newton metre above the drag line is
    # 3307 * 0.5 / 179 g/h; at the drag torque or below it the fuel is cut.
    v = load_vehicle(VECTO_DIR)
    w = 1200 * RPM
    assert float(v.drag_torque(w)) == -179.0
    assert v.fuel_rate_kg_per_s(w, -178.5) * 3.6e6 == pytest.approx(3307.0 * 0.5 / 179.0, rel=1e-9)
    assert v.fuel_rate_kg_per_s(w, -90.0) * 3.6e6 == pytest.approx(3307.0 * 89.0 / 179.0, rel=1e-9)
    for torque in (-179.0, -179.0 + 1e-7, -180.0, -1000.0):
        assert v.fuel_rate_kg_per_s(w, torque) == 0.0
    # below the map's speeds the drag line is the first line's (-149 N m at 560 rpm): 10 N m above it is fuelled
    assert v.fuel_rate_kg_per_s(300.0 * RPM, -139.0) * 3.6e6 == pytest.approx(1256.0 * 10.0 / 149.0, rel=1e-9)
    assert v.fuel_rate_kg_per_s(300.0 * RPM, -150.0) == 0.0


def test_fuel_rate_broadcasts_speed_and_torque_and_is_zero_where_either_is_not_a_number():
    v = load_vehicle(VECTO_DIR)
    torques = np.array([0.0, 400.0, 2300.0])
    by_torque = v.fuel_rate_kg_per_s(1200 * RPM, torques)
    assert by_torque.shape == (3,)
    np.testing.assert_allclose(by_torque * 3.6e6, [_vmap_g_per_h(v, 1200, t) for t in (0, 400, 2300)], rtol=1e-12)
    by_speed = v.fuel_rate_kg_per_s(np.array([560.0, 1200.0, 2100.0]) * RPM, 400.0)
    np.testing.assert_allclose(by_speed * 3.6e6, [_vmap_g_per_h(v, rpm, 400) for rpm in (560, 1200, 2100)],
                               rtol=1e-12)
    fuel = v.fuel_rate_kg_per_s(np.array([math.nan, 1200 * RPM]), np.array([400.0, math.nan]))
    assert np.array_equal(fuel, [0.0, 0.0])


def test_the_generic_truck_read_from_its_directory_against_its_files_read_here():
    # load_vehicle() without arguments is cached for the process; from its directory the truck is read anew, so every
    # field is compared here with the files as this test reads them (json and csv, VECTO's units converted).
    import json
    from aux_truck.vehicle import _fit_loss

    def body(name):
        return json.loads((VECTO_DIR / name).read_text(encoding='utf-8-sig'))['Body']

    def table(name):
        return np.loadtxt(VECTO_DIR / name, delimiter=',', skiprows=1, encoding='utf-8-sig', ndmin=2)
    v = load_vehicle(VECTO_DIR)
    veh, eng, gbx = body('40t_Long_Haul_Truck.vveh'), body('40t_Long_Haul_Truck.veng'), body('40t_Long_Haul_Truck.vgbx')
    axles = veh['AxleConfig']['Axles']
    assert v.mass_kg == veh['MassMax'] * 1000.0 and v.curb_mass_kg == veh['CurbWeight'] and v.cda_m2 == veh['CdA']
    assert v.wheel_radius_m == veh['rdyn'] / 1000.0
    assert v.rolling_resistance == pytest.approx(0.20 * axles[0]['RRCISO'] + 0.25 * axles[1]['RRCISO']
                                                 + 0.55 * axles[0]['RRCISO'], rel=1e-12)
    assert axles[0]['RRCISO'] != axles[1]['RRCISO']
    assert v.axle_ratio == gbx['Gears'][0]['Ratio'] and v.gear_ratios == tuple(g['Ratio'] for g in gbx['Gears'][1:])
    assert v.idle_speed_rad_per_s == pytest.approx(eng['IdlingSpeed'] * RPM, rel=1e-12)
    assert v.displacement_m3 == pytest.approx(eng['Displacement'] * 1e-6, rel=1e-12)
    assert v.engine_inertia_kg_m2 == float(eng.get('Inertia', 0.0)) and v.engine_inertia_kg_m2 > 0.0
    assert v.traction_interruption_s == float(gbx.get('TracInt', 0.0))
    fld = table('40t_Long_Haul_Truck.vfld')
    np.testing.assert_allclose(v.full_load_speed_rad_per_s, fld[:, 0] * RPM, rtol=1e-12)
    np.testing.assert_array_equal(v.full_load_torque_nm, fld[:, 1])
    np.testing.assert_array_equal(v.drag_torque_nm, fld[:, 2])
    assert v.gearbox_loss_indirect == _fit_loss(table('Indirect_Gear.vtlm'))
    assert v.gearbox_loss_direct == _fit_loss(table('Direct_Gear.vtlm'))
    assert v.axle_loss == _fit_loss(table('Axle.vtlm')[:, :3])
    ret = table('Retarder.vrlm')
    c2, c1, c0 = np.polyfit(ret[:, 0] * RPM, ret[:, 1], 2)
    np.testing.assert_allclose(v.retarder_drag, (c0, c1, c2), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(v.retarder_drag[0] + v.retarder_drag[1] * ret[:, 0] * RPM
                               + v.retarder_drag[2] * (ret[:, 0] * RPM) ** 2, ret[:, 1], atol=0.05 * ret[:, 1].max())
