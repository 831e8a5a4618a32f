"""
Sensitivity in the report (aux_bringup.sensitivity, report --sensitivity): the rows from the runs, the marks, bad input.

The rows are checked against hand-computed savings of fake run records; the report section is built
from a result file written here. Bad cases files and bad result files end with one line.
"""
import json

import pytest

from aux_bringup import report
from aux_bringup import sensitivity as sens


def _rec(physical, paper, outside=0.0):
    return {'status': 'ok', 'error': None,
            'summary': {'energy_from_engine_soc_corrected_kwh': physical,
                        'energy_from_engine_paper_soc_corrected_kwh': paper, 'constraint_violation_s': outside}}


def _rows():
    base = sens.case_row(sens.Case('baseline', 'baseline'),
                         {'optimal': _rec(2.0, 1.0), 'rule_based': _rec(2.5, 2.0), 'traditional': _rec(4.0, 4.0)})
    hot = sens.case_row(sens.Case('coolant 70-100 degC', 'coolant band', settings=(('coolant_max_degc', 100.0),)),
                        {'optimal': _rec(1.8, 0.9), 'rule_based': _rec(3.0, 2.4, outside=99.0),
                         'traditional': _rec(4.0, 4.0, outside=12.4)})
    gen = sens.case_row(sens.Case('generator x0.5', 'generator rating', generator_scale=0.5),
                        {'optimal': _rec(2.4, 1.5), 'rule_based': _rec(2.5, 2.0), 'traditional': _rec(4.0, 4.0)})
    return [base, hot, gen]


def test_row_savings_come_from_the_runs_energies():
    base, hot, _ = _rows()
    # (2.5 - 2.0) / 2.5 = 20 %, (4 - 2) / 4 = 50 %; paper: (2 - 1) / 2 = 50 %, (4 - 1) / 4 = 75 %
    assert base['saving_vs_rule_based_physical_pct'] == pytest.approx(20.0)
    assert base['saving_vs_traditional_physical_pct'] == pytest.approx(50.0)
    assert base['saving_vs_rule_based_paper_pct'] == pytest.approx(50.0)
    assert base['saving_vs_traditional_paper_pct'] == pytest.approx(75.0)
    assert (base['optimal_physical_kwh'], base['rule_based_physical_kwh'], base['traditional_paper_kwh']) == \
        (2.0, 2.5, 4.0)
    assert base['outside'] == []
    # (3.0 - 1.8) / 3.0 = 40 %
    assert hot['saving_vs_rule_based_physical_pct'] == pytest.approx(40.0)
    assert hot['outside'] == ['rule_based', 'traditional']
    table = sens.markdown_table(_rows())
    assert '| baseline | 2.000 / 2.500 / 4.000 | 20.0 % / 50.0 % | 50.0 % / 75.0 % | 0 / 0 / 0 |  |' in table


def _with_headline(rec, headline):
    rec['summary']['energy_headline_kwh'] = headline
    return rec


def test_cases_are_compared_on_the_headline_when_every_case_has_it_and_fall_back_as_a_whole_otherwise(tmp_path):
    runs = {'optimal': _with_headline(_rec(2.0, 1.0), 2.4), 'rule_based': _with_headline(_rec(2.5, 2.0), 3.2),
            'traditional': _with_headline(_rec(4.0, 4.0), 4.8)}
    base = sens.case_row(sens.Case('baseline', 'baseline'), runs)
    # (3.2 - 2.4) / 3.2 = 25 %, (4.8 - 2.4) / 4.8 = 50 %; without the friction 20 % and 50 %, paper 50 % and 75 %
    assert base['saving_vs_rule_based_headline_pct'] == pytest.approx(25.0)
    assert base['saving_vs_traditional_headline_pct'] == pytest.approx(50.0)
    assert base['saving_vs_rule_based_physical_pct'] == pytest.approx(20.0)
    gen = sens.case_row(sens.Case('generator x0.5', 'generator rating', generator_scale=0.5),
                        {c: _with_headline(_rec(e, e), e + 0.2) for c, e in
                         (('optimal', 2.4), ('rule_based', 2.5), ('traditional', 4.0))})
    table = sens.markdown_table([base, gen])
    assert 'saving vs rule_based: headline / without cold running / paper' in table
    assert '| baseline | 2.400 / 3.200 / 4.800 | 25.0 % / 20.0 % / 50.0 % | 50.0 % / 50.0 % / 75.0 % |' in table
    assert sens.headline_note([base, gen]).startswith('Energies and the first saving of each pair are the headline')
    src = _write_result(tmp_path, [base, gen])
    assert sens.load_result(src)['rows'][0]['saving_vs_rule_based_headline_pct'] == pytest.approx(25.0)
    sens.tornado_figure([base, gen], tmp_path / 't.png')
    import matplotlib.image
    assert matplotlib.image.imread(tmp_path / 't.png').shape[1] > 3 * 6.0 * 120     # a panel per figure: three
    # one case without the figure: the whole table on the physical ledger, and the note says so
    old = sens.case_row(sens.Case('generator x0.5', 'generator rating', generator_scale=0.5),
                        {'optimal': _rec(2.4, 1.5), 'rule_based': _rec(2.5, 2.0), 'traditional': _rec(4.0, 4.0)})
    table = sens.markdown_table([base, old])
    assert '| baseline | 2.000 / 2.500 / 4.000 | 20.0 % / 50.0 % | 50.0 % / 75.0 % |' in table
    assert sens.headline_note([base, old]).startswith("Energies and savings without the engine's cold-running")


def test_a_case_that_leaves_the_limits_is_marked():
    table = sens.markdown_table(_rows()).splitlines()
    hot = next(ln for ln in table if ln.startswith('| coolant 70-100 degC |'))
    assert hot.endswith('| 0 / 99 / 12 | OUTSIDE THE LIMITS: rule_based 99 s, traditional 12 s |')
    assert 'OUTSIDE' not in next(ln for ln in table if ln.startswith('| generator x0.5 |'))


def test_fallback_time_of_optimal_is_noted():
    rec = _rec(2.0, 1.0)
    rec['summary'].update(fallback_s=42.0, soc_end=0.5)
    runs = {'optimal': rec, 'rule_based': _rec(2.5, 2.0), 'traditional': _rec(4.0, 4.0)}
    row = sens.case_row(sens.Case('b', 'baseline'), runs)
    assert (row['optimal_fallback_s'], row['optimal_soc_end']) == (42.0, 0.5)
    assert sens.markdown_table([row]).splitlines()[-1].endswith('| 0 / 0 / 0 | optimal on its fallback 42 s |')


def test_a_failed_run_fails_its_case_only():
    row = sens.case_row(sens.Case('buffer x2', 'buffer capacity', buffer_scale=2.0),
                        {'optimal': {'status': 'failed', 'summary': None, 'error': 'RuntimeError: no solve'},
                         'rule_based': _rec(2.5, 2.0), 'traditional': _rec(4.0, 4.0)})
    assert row['status'] == 'failed'
    line = sens.markdown_table(_rows() + [row]).splitlines()[-1]
    assert line == '| buffer x2 | - | - | - | - | FAILED: optimal: RuntimeError: no solve |'


def _write_result(tmp_path, rows):
    out = tmp_path / 'sens'
    out.mkdir()
    (out / 'sensitivity.json').write_text(json.dumps(sens.result_document(
        rows, {'bag': 'bags/x', 'start_s': 0.0, 'end_s': 600.0, 'electrical': '48v_bsg_li_ion', 'wall_s': 12.0,
               'workers': 2, 'load_average': '1.00 1.00 1.00'})))
    return out


def test_report_section_has_the_table_the_marks_and_the_tornado(tmp_path):
    src = _write_result(tmp_path, _rows())
    text, fig = report.sensitivity_section(src, tmp_path)
    assert '| coolant 70-100 degC | 1.800 / 3.000 / 4.000 | 40.0 % / 62.5 % |' in text
    assert 'left the limits (a saving against it is not like-for-like): coolant 70-100 degC.' in text
    assert 'bags/x`, 0-600 s' in text
    assert fig.stat().st_size > 5000


def test_tornado_orders_factors_by_their_reach(tmp_path, monkeypatch):
    import matplotlib.axes
    seen = []
    monkeypatch.setattr(matplotlib.axes.Axes, 'set_yticks', lambda self, ticks, labels=None, **kw: seen.append(labels))
    sens.tornado_figure(_rows(), tmp_path / 't.png')
    # physical: coolant band 40 - 20 = 20 points, generator 4 - 20 = -16; paper: coolant 62.5 - 50, generator 25 - 50
    assert seen == [['generator rating', 'coolant band'], ['coolant band', 'generator rating']]


@pytest.mark.parametrize('content, words', [
    ('- label: a\n  colour: red\n', 'case 1: unknown key(s) colour'),
    ('label: a\n', 'must be a non-empty list of cases'),
    ('- label: a\n  generator_scale: -1\n', 'case 1 (a): generator_scale -1 must be a number in 0.05..20'),
    ('- label: a\n  buffer_scale: .nan\n', 'case 1 (a): buffer_scale nan must be a number'),
    ('- label: a\n  settings: {pump_flor_min: 0.2}\n',
     'case 1 (a): replace: unknown controller setting(s) pump_flor_min'),
    ('- label: a\n  electrical: 96v_nothing\n', "case 1 (a): electrical '96v_nothing' is neither one of"),
    ('- label: a\n- label: a\n', 'label(s) a used twice'),
    ('- label: [a\n', 'not valid YAML (line 2)'),
    ('- {group: x}\n', 'case 1: label must be a non-empty text'),
])
def test_bad_cases_file_gives_one_line(tmp_path, content, words):
    from aux_controller.factory import load_settings
    f = tmp_path / 'cases.yaml'
    f.write_text(content)
    with pytest.raises(sens.SensitivityError) as err:
        sens.load_cases(f, load_settings(None))
    assert words in str(err.value) and str(f) in str(err.value) and '\n' not in str(err.value)


def test_cases_file_adds_the_baseline_and_keeps_the_users_cases(tmp_path):
    from aux_controller.factory import load_settings
    f = tmp_path / 'cases.yaml'
    f.write_text('- label: floor 0.6\n  group: pump floor\n  settings: {pump_floor_min: 0.6}\n'
                 '- label: big buffer\n  buffer_scale: 3\n')
    cases = sens.load_cases(f, load_settings(None))
    assert [(c.label, c.group) for c in cases] == [
        ('baseline', 'baseline'), ('floor 0.6', 'pump floor'), ('big buffer', 'big buffer')]
    assert cases[1].settings == (('pump_floor_min', 0.6),) and cases[2].buffer_scale == 3.0


def test_cli_bad_cases_file_one_line_before_any_run(short_hill_bag, tmp_path, capsys):
    f = tmp_path / 'cases.yaml'
    f.write_text('- label: a\n  generator_scale: 0\n')
    assert sens.main(['--bag', str(short_hill_bag), '--output', str(tmp_path / 'o'), '--cases', str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('sensitivity: error: ') and 'generator_scale 0' in err[0]
    assert not (tmp_path / 'o').exists()


@pytest.mark.parametrize('content, words', [
    (None, 'cannot read the sensitivity result'),
    ('{"rows": [', 'not a sensitivity result (invalid JSON'),
    ('[1, 2]', "not a sensitivity result (no kind 'aux_bringup.sensitivity' with rows)"),
    ('{"kind": "aux_bringup.sensitivity", "version": 9, "rows": []}', 'version 9'),
    ('{"kind": "aux_bringup.sensitivity", "version": 1, "rows": [{"label": "b", "group": "baseline", '
     '"status": "ok"}]}', 'row 1 lacks optimal_physical_kwh'),
    ('{"kind": "aux_bringup.sensitivity", "version": 1, "rows": []}', 'no baseline case that ran'),
])
def test_report_bad_sensitivity_result_one_line(tmp_path, capsys, content, words):
    d = tmp_path / 'sens'
    d.mkdir()
    if content is not None:
        (d / 'sensitivity.json').write_text(content)
    with pytest.raises(sens.SensitivityError) as err:
        sens.load_result(d)
    assert words in str(err.value) and '\n' not in str(err.value)


def test_report_cli_bad_sensitivity_result_one_line_before_the_bags(tmp_path, capsys):
    (tmp_path / 'sens').mkdir()
    (tmp_path / 'sens' / 'sensitivity.json').write_text('{"kind": "something else", "rows": []}')
    assert report.main(['--results', str(tmp_path / 'no_bags'), '--output', str(tmp_path / 'r'),
                        '--sensitivity', str(tmp_path / 'sens')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('report: ') and 'sensitivity.json: not a sensitivity result' in err[0]


def test_report_bad_sensitivity_result_nan_saving(tmp_path):
    rows = _rows()
    rows[0]['saving_vs_rule_based_physical_pct'] = float('nan')
    src = _write_result(tmp_path, rows)
    with pytest.raises(sens.SensitivityError, match=r'row 1 \(baseline\): saving_vs_rule_based_physical_pct not a'):
        sens.load_result(src)


@pytest.mark.slow
def test_sensitivity_on_dask_two_cases_on_a_short_stretch(bundled_road, tmp_path):
    """koblenz_trier 5700-5820 s, 60 s horizon: two cases, six runs on a LocalCluster of one worker; rows in order."""
    from aux_controller.factory import load_settings
    road = bundled_road('koblenz_trier').slice(5700, 5820)
    s = load_settings(None).replace(horizon_s=60.0, control_horizon_s=20.0, time_budget_s=30.0)
    cases = [sens.Case('baseline', 'baseline'), sens.Case('generator x0.5', 'generator rating', generator_scale=0.5)]
    rows = sens.run_sensitivity(road, s, cases, tmp_path, workers=1)
    assert [r['label'] for r in rows] == ['baseline', 'generator x0.5'] and all(r['status'] == 'ok' for r in rows)
    for r in rows:
        e_opt, e_rb = r['optimal_physical_kwh'], r['rule_based_physical_kwh']
        assert r['saving_vs_rule_based_physical_pct'] == pytest.approx(100.0 * (e_rb - e_opt) / e_rb)
        assert e_opt > 0 and e_rb > 0 and r['traditional_physical_kwh'] > 0
    # the halved generator's variant file, read by plant and controller: a different run
    assert (tmp_path / 'variants').is_dir()
    kept = json.loads((tmp_path / 'runs' / 'generator_x0.5__rule_based.json').read_text())   # each run as it ends
    assert kept['summary']['energy_from_engine_soc_corrected_kwh'] == rows[1]['rule_based_physical_kwh']
    assert len(list((tmp_path / 'runs').glob('*.json'))) == 6
    assert rows[0]['rule_based_physical_kwh'] != rows[1]['rule_based_physical_kwh']
