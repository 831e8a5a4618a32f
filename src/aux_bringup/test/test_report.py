"""
The report: provenance in both summary files, both saving columns, the note on time outside the limits, the plot.

Runs traditional and rule_based in-process on the short synthetic road bag (as `make demo` runs
rule_based), writes their results bags with run_route and builds the report from them.
"""
import json

import numpy as np
import pytest

from aux_bringup import report
from aux_bringup.results import limits_note, stored_run_inputs
from aux_bringup.run_route import main as run_route
from aux_common.summary import summarize_run


@pytest.fixture(scope='module')
def results_dir(short_hill_bag, tmp_path_factory):
    out = tmp_path_factory.mktemp('report')
    for c in ('traditional', 'rule_based'):
        assert run_route(['--bag', str(short_hill_bag), '--controller', c, '--output', str(out / f'{c}_run'),
                          '--json', str(out / f'{c}.json'), '--no-figure']) == 0
    return out


def test_time_outside_each_limit_is_counted_per_side():
    t = np.arange(10.0)
    temp = np.array([80, 96, 97, 80, 69, 80, 80, 80, 80, 80], dtype=float)
    soc = np.array([0.5, 0.5, 0.5, 0.5, 0.5, 0.1, 0.1, 0.95, 0.5, 0.5])
    s = summarize_run(t, t * 20.0, temp, soc, np.zeros(10), np.zeros(10, dtype=bool))
    assert s['time_outside_s'] == {'coolant_below_min': 1.0, 'coolant_above_max': 2.0, 'soc_below_min': 2.0,
                                   'soc_above_max': 1.0}
    assert s['constraint_violation_s'] == 6.0
    assert s['limits'] == {'coolant_min_degc': 70.0, 'coolant_max_degc': 95.0, 'soc_min': 0.2, 'soc_max': 0.9}


def _res(heat_from_retarder):
    """Ten plant states, three of them above 95 degC, while the road falls (retarder) or climbs (combustion)."""
    t = np.arange(10.0)
    hot = (t >= 4) & (t <= 6)
    plant = {'t_s': t, 'coolant_temp_degc': np.where(hot, 96.0, 90.0), 'soc': np.full(10, 0.6),
             'pump_speed': np.full(10, 0.5), 'fan_speed': np.full(10, 0.4), 'thermostat_opening': np.ones(10),
             'fan_clutch_engagement': np.full(10, 0.9), 'heat_to_coolant_w': np.full(10, 3e5),
             'radiator_heat_w': np.full(10, 2.5e5)}
    veh = {'t_s': t, 'distance_m': t * 20.0, 'altitude_m': 100.0 - t,
           'grade': np.full(10, -0.06 if heat_from_retarder else 0.04),
           'engine_speed_rad_per_s': np.full(10, 100.0 * np.pi / 30.0 * 10.0),
           'fuel_injected': np.full(10, 0.0 if heat_from_retarder else 1.0),
           'retarder_heat_w': np.full(10, 3e5 if heat_from_retarder else 0.0),
           'engine_heat_to_coolant_w': np.full(10, 0.0 if heat_from_retarder else 2e5)}
    return {'plant': plant, 'vehicle': veh}


@pytest.mark.parametrize('retarder', [True, False])
def test_the_limits_note_says_how_long_where_and_why(retarder):
    res = _res(retarder)
    p = res['plant']
    s = summarize_run(p['t_s'], res['vehicle']['distance_m'], p['coolant_temp_degc'], p['soc'], np.zeros(10),
                      np.zeros(10, dtype=bool))
    text = limits_note(res, s, 'traditional')
    assert text.startswith('traditional: 3 s above the coolant maximum 95 degC (coolant peak 96.0 degC)')
    # the samples driving the hot steps (states 4-6 report the steps from samples 3-5): km 0.08-0.12
    assert 'between km 0 and 0' in text and 'thermostat 100 % open' in text and 'fan clutch 90 % engaged' in text
    assert '300 kW into the coolant against 250 kW out of the radiator' in text and 'engine 1000 rpm' in text
    if retarder:
        assert 'grade -6.0 %' in text and 'heat from the retarder 300 kW and from combustion 0 kW' in text
        assert 'on the steep descents' in text and 'climbs' not in text
    else:
        assert 'grade +4.0 %' in text and 'under full load on the climbs' in text
    assert 'This is the reference truck' not in limits_note(res, s, 'rule_based')
    p['fan_clutch_engagement'] = np.full(10, np.nan)   # an electric fan: no clutch, and the note says none
    electric = limits_note(res, s, 'optimal')
    assert 'clutch' not in electric and 'thermostat 100 % open, 300 kW into the coolant' in electric
    inside = summarize_run(p['t_s'], res['vehicle']['distance_m'], np.full(10, 90.0), p['soc'], np.zeros(10),
                           np.zeros(10, dtype=bool))
    assert limits_note(res, inside, 'traditional') == ''


def test_both_summary_files_name_route_length_duration_settings_and_version(results_dir, short_hill_bag):
    from aux_common.road_bag import read_road_bag
    route = read_road_bag(short_hill_bag).route
    length_km = (route.distance_m[-1] - route.distance_m[0]) / 1e3
    text, figures = report.build_report([str(results_dir)], results_dir / 'report')
    rows = json.loads((results_dir / 'report' / 'summary.json').read_text())
    assert [r['controller'] for r in rows] == ['rule_based', 'traditional']
    for r in rows:
        per_run = json.loads((results_dir / f"{r['controller']}.json").read_text())
        for summary in (r, per_run):
            assert summary['inputs']['route'] == route.name
            assert summary['inputs']['route_length_km'] == pytest.approx(length_km)
            # from the bag: the initial plant state counts one step more than in-process
            assert summary['duration_s'] == pytest.approx(per_run['duration_s'], abs=1.0)
            assert summary['duration_s'] > 600.0
            assert 'coolant_max_degc' in summary['inputs']['settings']
            assert summary['inputs']['software_version'] not in ('', 'unknown')
            assert 'limits_note' in summary
        assert stored_run_inputs(results_dir / f"{r['controller']}_run") == per_run['inputs']
    assert f'# Results: {route.name}' in text and f'{length_km:.1f} km' in text
    assert '![' not in text                                  # what the terminal gets: the table, no image links
    assert '![rule_based_run](rule_based_run.png)' in (results_dir / 'report' / 'summary.md').read_text()
    assert [f.name for f in figures] == ['rule_based_run.png'] and figures[0].stat().st_size > 10000


def test_both_saving_columns_are_filled_from_the_headline_energies(results_dir):
    report.build_report([str(results_dir)], results_dir / 'report3')
    rows = {r['controller']: r for r in json.loads((results_dir / 'report3' / 'summary.json').read_text())}
    cells = dict(zip([r['run'] for r in rows.values()], report.table_rows(list(rows.values()))))
    key = 'energy_from_engine_soc_corrected_kwh'
    e_t, e_r = rows['traditional']['energy_headline_kwh'], rows['rule_based']['energy_headline_kwh']
    assert cells['rule_based_run'][1] == f'{e_r:.3f}'
    assert cells['rule_based_run'][3] == f'{100.0 * (1.0 - e_r / e_t):.1f}'
    assert cells['traditional_run'][4] == f'{100.0 * (1.0 - e_t / e_r):.1f}'
    assert cells['rule_based_run'][5] == f"{rows['rule_based'][key]:.3f}"
    assert e_r < e_t                                          # electrified without prediction already saves
    assert report.table_header(list(rows.values()))[1] == 'energy from engine with cold running, SOC-corrected [kWh]'
    for c, r in rows.items():
        assert r['energy_headline_kwh'] == pytest.approx(r[key] + r['cold_running']['extra_friction_kwh'], rel=1e-12)
        # from the bag as run_route has it in-process: raw + (SOC at the start - at the end) E / eta
        per_run = json.loads((results_dir / f'{c}.json').read_text())
        assert r['soc_end'] == pytest.approx(per_run['soc_end'], abs=1e-12)
        assert r[key] == pytest.approx(per_run[key], rel=1e-9)
        fix_kwh = (0.55 - r['soc_end']) * 3.6e6 / r['inputs']['settings']['generator_efficiency'] / 3.6e6
        assert r[key] == pytest.approx(r['energy_from_engine_kwh'] + fix_kwh, rel=1e-12)
        assert r['energy_from_engine_paper_soc_corrected_kwh'] == pytest.approx(
            r['energy_from_engine_paper_kwh'] + fix_kwh, rel=1e-12)
    assert rows['traditional']['soc_end'] > 0.6                # the mechanical truck charges: the correction counts


def test_without_the_correction_for_every_run_the_table_compares_the_raw_energies():
    rows = [{'run': 'a', 'controller': 'traditional', 'energy_from_engine_kwh': 2.0, 'fuel_l': 0.5,
             'energy_from_engine_soc_corrected_kwh': 1.5},
            {'run': 'b', 'controller': 'rule_based', 'energy_from_engine_kwh': 1.0, 'fuel_l': 0.25}]
    for r in rows:
        r.update(coolant_temp_c={'min': 80.0, 'max': 90.0}, soc={'min': 0.5, 'max': 0.6}, constraint_violation_s=0.0,
                 fallback_s=0.0, solve_time_ms={'median': None, 'p99': None})
    assert report.energy_key(rows) == 'energy_from_engine_kwh'
    assert report.table_header(rows)[1] == 'energy from engine [kWh]'
    assert report.table_rows(rows)[1][3] == '50.0'
    assert report.table_rows(rows)[1][2] == '0.21'       # the fuel of 1 kWh: 3.6 MJ / (0.475 x 42.7 MJ/kg) / 0.833 kg/l
    rows[1]['energy_from_engine_soc_corrected_kwh'] = 1.2
    assert report.table_rows(rows)[1][1] == '1.200' and report.table_rows(rows)[1][3] == '20.0'


def _row(run, controller, headline, corrected, paper, cold=True):
    r = {'run': run, 'controller': controller, 'energy_from_engine_kwh': corrected + 0.5, 'fuel_l': 1.0,
         'energy_from_engine_soc_corrected_kwh': corrected, 'energy_from_engine_paper_soc_corrected_kwh': paper,
         'coolant_temp_c': {'min': 80.0, 'max': 90.0}, 'soc': {'min': 0.5, 'max': 0.6}, 'constraint_violation_s': 0.0,
         'fallback_s': 0.0, 'solve_time_ms': {'median': None, 'p99': None}}
    if cold:
        r.update(energy_headline_kwh=headline,
                 cold_running={'reference_degc': 84.0, 'extra_friction_kwh': headline - corrected,
                               'time_below_reference_s': 100.0})
    return r


def test_the_headline_is_the_soc_corrected_energy_plus_the_cold_running_friction():
    from aux_bringup.results import soc_correction
    summary = {'energy_from_engine_kwh': 2.0, 'energy_from_engine_paper_kwh': 1.5,
               'cold_running': {'extra_friction_kwh': 0.3, 'reference_degc': 84.0}}
    # (0.55 - 0.45) x 3.6 MJ / 0.5 = 0.72 MJ = 0.2 kWh to bring the buffer back
    out = soc_correction(summary, 0.55, 0.45, 3.6e6, 0.5)
    assert out['energy_from_engine_soc_corrected_kwh'] == pytest.approx(2.2, rel=1e-12)
    assert out['energy_headline_kwh'] == pytest.approx(2.5, rel=1e-12)
    assert out['cold_running']['energy_soc_corrected_kwh'] == out['energy_headline_kwh']
    assert out['energy_from_engine_paper_soc_corrected_kwh'] == pytest.approx(1.7, rel=1e-12)   # no cold term
    del summary['cold_running']
    assert 'energy_headline_kwh' not in soc_correction(summary, 0.55, 0.45, 3.6e6, 0.5)


def test_the_savings_are_on_the_headline_and_the_note_gives_them_without_the_friction_and_in_the_paper_ledger():
    rows = [_row('opt', 'optimal', 6.0, 5.4, 3.0), _row('rb', 'rule_based', 8.0, 6.0, 4.0),
            _row('trad', 'traditional', 10.0, 9.0, 8.0)]
    assert report.energy_key(rows) == 'energy_headline_kwh'
    cells = report.table_rows(rows)
    # 1 - 6 / 10, 1 - 6 / 8, 1 - 8 / 10; the aux energy alone and the friction beside them
    # the fuel of the 6 kWh compared: 21.6 MJ / (0.475 x 42.7 MJ/kg) / 0.833 kg/l = 1.2785 l
    assert cells[0][1:7] == ('6.000', '1.28', '40.0', '25.0', '5.400', '0.600 / 100')
    assert cells[1][3:5] == ('20.0', '0.0')
    note = report.cold_running_note(rows)
    assert 'both savings are the headline' in note and 'below 84 degC' in note
    # without the friction 1 - 5.4 / 9, 1 - 5.4 / 6, 1 - 6 / 9; paper 1 - 3 / 8, 1 - 3 / 4, 1 - 4 / 8
    assert ('Without the cold-running friction: opt 40.0 % vs traditional, 10.0 % vs rule_based; '
            'rb 33.3 % vs traditional.') in note
    assert ("paper's ledger (no cold-running term): opt 62.5 % vs traditional, 25.0 % vs rule_based; "
            'rb 50.0 % vs traditional.') in note


def test_a_run_without_the_cold_running_group_makes_the_whole_table_fall_back_and_say_so():
    rows = [_row('opt', 'optimal', 6.0, 5.4, 3.0), _row('model', 'rule_based', 8.0, 6.0, 4.0, cold=False),
            _row('trad', 'traditional', 10.0, 9.0, 8.0)]
    assert report.energy_key(rows) == 'energy_from_engine_soc_corrected_kwh'
    assert report.table_header(rows)[1] == 'energy from engine, SOC-corrected [kWh]'
    cells = report.table_rows(rows)
    assert cells[0][1:5] == ('5.400', '1.15', '40.0', '10.0')       # 1 - 5.4 / 9, 1 - 5.4 / 6: none on the headline
    assert cells[1][6] == '-'
    note = report.cold_running_note(rows)
    assert "do not count the engine's extra friction" in note
    assert 'because model (no cold-running figure' in note and 'lacks it' in note
    assert 'With it: opt 6.000 kWh, trad 10.000 kWh.' in note


def test_the_plot_runs_against_distance_under_the_altitude_with_labelled_limits(results_dir):
    from aux_bringup.results import load_results
    res, ref = (load_results(results_dir / f'{c}_run') for c in ('rule_based', 'traditional'))
    res['name'], ref['name'] = 'rule_based_run', 'traditional_run'
    fig = report.comparison_figure(res, ref, 'short_hill: rule_based_run against traditional')
    ax = fig.axes
    assert ax[0].get_ylabel() == 'altitude [m]' and ax[-1].get_xlabel() == 'distance along the route [km]'
    assert max(ax[0].lines[0].get_xdata()) == pytest.approx(res['vehicle']['distance_m'][-1] / 1e3)
    labels = {t.get_text() for a in ax for t in a.texts}
    assert {'min 70 degC', 'max 95 degC', 'min 0.2', 'max 0.9'} <= labels
    generator = [line.get_label() for line in ax[4].lines]
    assert 'traditional_run' in generator and 'rule_based_run' in generator    # the traditional generator trace
    for a in ax:
        legend = a.get_legend()
        assert legend is not None and legend.get_bbox_to_anchor().x0 > a.get_window_extent().x1   # off the data
    assert fig.texts[0].get_text().startswith('short_hill')


def test_the_terminal_gets_the_table_and_the_paths(results_dir, capsys):
    assert report.main(['--results', str(results_dir), '--output', str(results_dir / 'report2')]) == 0
    out = capsys.readouterr().out
    assert '| rule_based_run' in out and '![' not in out
    assert f"plots:   {results_dir / 'report2' / 'rule_based_run.png'}" in out


class _Stream:

    def __init__(self, tty):
        self.tty, self.text = tty, ''

    def isatty(self):
        return self.tty

    def write(self, s):
        self.text += s

    def flush(self):
        pass


@pytest.mark.parametrize('tty', [True, False])
def test_run_graph_progress_is_one_line_on_a_terminal_and_five_in_a_log(tty):
    from aux_bringup.progress import Progress
    stream = _Stream(tty)
    progress = Progress(stream)
    for done in range(0, 1001, 10):
        progress.update(done, 1000, float(done), 1.0 + done / 100.0)
    progress.close()
    lines = stream.text.strip('\n').split('\n')
    if tty:
        assert len(lines) == 1 and stream.text.count('\r') >= 2 and '1000/1000' in lines[0]   # tqdm: one line, redrawn
    else:
        assert len(lines) == 5 and '\r' not in stream.text
        assert lines[0].startswith('[run_graph] 0/1000 steps (0 %)') and lines[-1].startswith('[run_graph] 1000/1000')


@pytest.mark.parametrize('tty', [True, False])
def test_study_progress_is_one_bar_on_a_terminal_and_a_line_per_tenth_in_a_log(tty):
    from aux_bringup.progress import TaskProgress
    stream, now = _Stream(tty), [100.0]
    progress = TaskProgress(stream, 40, initial=4, clock=lambda: now[0])     # a restarted study: 4 done before
    for k in range(36):
        now[0] += 30.0                                   # a task every 30 s
        progress.set_running(2)
        progress.finished(failed=k in (3, 7))
    progress.close()
    lines = stream.text.strip('\n').split('\n')
    if tty:
        assert len(lines) == 1 and stream.text.count('\r') >= 2 and '40/40' in lines[0]
        assert 'failed=2' in lines[0]
    else:
        assert '\r' not in stream.text
        assert len(lines) == 9                                        # a line per tenth: 20 %, 30 %, ..., 100 %
        assert lines[0] == '[study] tasks 8/40 done (20 %), 1 failed, 2 running, about 16.0 min left'
        assert lines[-1] == '[study] tasks 40/40 done (100 %), 2 failed, 2 running'


def test_study_progress_disabled_writes_nothing():
    from aux_bringup.progress import TaskProgress
    for tty in (True, False):
        stream = _Stream(tty)
        progress = TaskProgress(stream, 3, enabled=False)
        for _ in range(3):
            progress.finished(failed=False)
        progress.close()
        assert stream.text == ''
