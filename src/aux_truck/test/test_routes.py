"""Route parsing, validation and the bundled routes."""
import numpy as np
import pytest

from aux_truck.routes import bundled_routes, load_route, load_route_csv, load_vdri, route_at, RouteError

GOOD_CSV = '# provenance line\ndistance_m,altitude_m,speed_limit_kmh\n0,100,80\n1000,110,80\n2000,110,50\n'


def write(tmp_path, name, text, encoding='utf-8'):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    return path


def test_csv_grade_from_altitude_and_provenance(tmp_path):
    route = load_route_csv(write(tmp_path, 'r.csv', GOOD_CSV))
    np.testing.assert_allclose(route.grade, [0.01, 0.0, 0.0])
    np.testing.assert_allclose(route.speed_limit_mps, np.array([80, 80, 50]) / 3.6)
    assert route.provenance == 'provenance line'
    assert route.latitude_deg is None


def test_csv_bom_and_crlf_accepted(tmp_path):
    route = load_route(str(write(tmp_path, 'r.csv', '\ufeff' + GOOD_CSV.replace('\n', '\r\n'))))
    assert route.length_m == 2000.0
    np.testing.assert_allclose(route.altitude_m, [100, 110, 110])


MALFORMED = [
    ('empty', '', 'empty route file'),
    ('only comments', '# nothing\n', 'empty route file'),
    ('missing column', 'distance_m,altitude_m\n0,1\n10,2\n', 'line 1: missing column(s) speed_limit_kmh'),
    ('nan',
     'distance_m,altitude_m,speed_limit_kmh\n0,1,80\n10,nan,80\n', 'line 3: altitude_m is nan (NaN or infinite)'),
    ('not a number',
     'distance_m,altitude_m,speed_limit_kmh\n0,1,80\n10,x,80\n', "line 3: altitude_m is not a number: 'x'"),
    ('non-monotonic',
     'distance_m,altitude_m,speed_limit_kmh\n0,1,80\n10,1,80\n10,1,80\n', 'line 4: distance 10 m does not increase'),
    ('decreasing', 'distance_m,altitude_m,speed_limit_kmh\n0,1,80\n10,1,80\n5,1,80\n', 'non-monotonic distance'),
    ('steep',
     'distance_m,altitude_m,speed_limit_kmh,grade\n0,1,80,0.3\n10,4,80,0\n', 'line 2: grade 30 % beyond +/-25 %'),
    ('steep from altitude', 'distance_m,altitude_m,speed_limit_kmh\n0,0,80\n10,3,80\n', 'line 2: grade 30 % beyond'),
    ('fields', 'distance_m,altitude_m,speed_limit_kmh\n0,1,80\n10,1\n', 'line 3: 2 fields, the header (line 1) has 3'),
    ('one row', 'distance_m,altitude_m,speed_limit_kmh\n0,1,80\n', 'at least 2 data rows'),
    ('start', 'distance_m,altitude_m,speed_limit_kmh\n5,1,80\n10,1,80\n', 'line 2: distance must start at 0 m'),
    ('negative limit',
     'distance_m,altitude_m,speed_limit_kmh\n0,1,-80\n10,1,80\n', 'line 2: speed_limit_kmh -80 is negative'),
]


@pytest.mark.parametrize('case,text,message', MALFORMED, ids=[m[0] for m in MALFORMED])
def test_csv_malformed(tmp_path, case, text, message):
    path = write(tmp_path, 'bad.csv', text)
    with pytest.raises(RouteError) as err:
        load_route(str(path))
    assert str(path) in str(err.value)
    assert message in str(err.value)


def test_vdri_stops_and_altitude(tmp_path):
    text = '<s>,<v>,<grad>,<stop>\n0,0,2,5\n100,60,-1,0\n300,80,0,0\n400,0,0,2\n'
    route = load_vdri(write(tmp_path, 'c.vdri', text))
    np.testing.assert_allclose(route.altitude_m, [0, 2, 0, 0])      # 100 m at 2 %, 200 m at -1 %
    np.testing.assert_allclose(route.speed_limit_mps * 3.6, [60, 60, 80, 80])  # stop row takes the next speed
    np.testing.assert_allclose(route.stop_duration_s, [5, 0, 0, 2])


def test_vdri_malformed(tmp_path):
    with pytest.raises(RouteError, match=r'c.vdri, line 3: grade 30 % beyond'):
        load_vdri(write(tmp_path, 'c.vdri', '<s>,<v>,<grad>\n0,60,1\n10,60,30\n20,60,0\n'))
    with pytest.raises(RouteError, match=r'missing column\(s\) <grad>'):
        load_vdri(write(tmp_path, 'd.vdri', '<s>,<v>\n0,60\n10,60\n'))


def test_unknown_route_name():
    with pytest.raises(RouteError, match='not a bundled route'):
        load_route('atlantis')
    with pytest.raises(RouteError, match='no such route file'):
        load_route('/nonexistent/route.csv')


def test_route_at_piecewise_constant_and_interpolated(tmp_path):
    route = load_route_csv(write(tmp_path, 'r.csv', GOOD_CSV))
    at = route_at(route, [0.0, 500.0, 1500.0, 5000.0])
    np.testing.assert_allclose(at['grade'], [0.01, 0.01, 0.0, 0.0])
    np.testing.assert_allclose(at['altitude_m'], [100, 105, 110, 110])
    np.testing.assert_allclose(at['speed_limit_mps'] * 3.6, [80, 80, 80, 50])
    assert np.all(np.isnan(at['latitude_deg']))


def test_bundled_routes():
    assert set(bundled_routes()) == {'koblenz_trier', 'sodertalje_gothenburg', 'sodertalje_norrkoping',
                                     'vecto_long_haul', 'vecto339_long_haul', 'vecto_regional_delivery',
                                     'vecto_urban_delivery'}
    kt = load_route('koblenz_trier')
    sg = load_route('sodertalje_gothenburg')
    sn = load_route('sodertalje_norrkoping')
    vlh = load_route('vecto_long_haul')
    assert 240e3 <= kt.length_m <= 260e3            # 120-130 km each way
    assert 400e3 <= sg.length_m <= 480e3
    assert 120e3 <= sn.length_m <= 140e3
    assert vlh.length_m == pytest.approx(108191.0)
    # The German route is the hilly one with steep (6-8 %) descents; the Swedish ones moderate.
    assert 0.06 <= -kt.grade.min() <= 0.08
    assert np.sum(kt.grade < -0.055) * 100.0 >= 2000.0   # at least 2 km of steep descent
    assert -sg.grade.min() < 0.05 and sg.grade.max() < 0.05
    assert np.std(kt.grade) > 1.5 * np.std(sg.grade)
    # Coordinates through the real towns: Trier at the turning point, Joenkoeping on the way to Gothenburg.
    half = route_at(kt, kt.length_m / 2)
    assert half['latitude_deg'] == pytest.approx(49.75, abs=0.05)
    assert half['longitude_deg'] == pytest.approx(6.63, abs=0.05)
    d = np.hypot(sg.latitude_deg - 57.78, sg.longitude_deg - 14.16)
    assert d.min() < 0.02
    for r in (kt, sg, sn):
        assert 'Reconstructed from public facts' in r.provenance
