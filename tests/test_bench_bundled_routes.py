"""
bench/bundled_routes.py: the tabulation of run_route summaries (doc/controller.md 11, "Every bundled route").

Two hand-made summaries, savings computed by hand: optimal 2.0 / 1.5 / 2.1 kWh (physical, paper, physical with
cold running, which is the headline) against rule_based 2.5 / 2.0 / 2.8 kWh gives -20 %, -25 %, -25 %.
"""
from __future__ import annotations

import json

import pytest
from support.bench_scripts import load


bundled_routes = load('bundled_routes')


def _summary(controller, physical_kwh, paper_kwh, cold_kwh, outside=None):
    outside = outside or {}
    return {
        'inputs': {'route': 'vecto_regional_delivery', 'controller': controller, 'electrical': '48v_bsg_li_ion'},
        'energy_from_engine_soc_corrected_kwh': physical_kwh,
        'energy_from_engine_paper_soc_corrected_kwh': paper_kwh,
        'cold_running': {'extra_friction_kwh': cold_kwh - physical_kwh, 'energy_soc_corrected_kwh': cold_kwh},
        'energy_headline_kwh': cold_kwh,
        'constraint_violation_s': float(sum(outside.values())),
        'time_outside_s': {'coolant_below_min': 0.0, 'coolant_above_max': 0.0, 'soc_below_min': 0.0,
                           'soc_above_max': 0.0, **outside},
        'coolant_temp_c': {'min': 80.0, 'max': 94.0}, 'soc': {'min': 0.3, 'max': 0.55}, 'soc_end': 0.5,
        'fallback_s': 0.0,
        'coolant_side': {'known': True, 'rise_limit_k': 10.0, 'rise_k': {'max': 9.8},
                         'time_above_rise_limit_s': 0.0, 'flow_kg_per_s': {'min': 2.2},
                         'time_below_flow_floor_s': 0.0, 'retarder_energy_refused_low_flow_kwh': 0.0},
        'electrical': {'variant': '48v_bsg_li_ion', 'generator_max_power_w': 6000.0,
                       'generator_power_w': {'max': 4500.0}, 'generator_at_rating_s': 12.0,
                       'buffer_power_w': {'min': -3000.0, 'max': 2500.0, 'charge_limit': 20000.0,
                                          'discharge_limit': -15000.0}},
    }


def test_savings_by_hand():
    rows = [bundled_routes.run_figures(_summary('optimal', 2.0, 1.5, 2.1)),
            bundled_routes.run_figures(_summary('rule_based', 2.5, 2.0, 2.8, {'coolant_above_max': 3.0}))]
    (s,) = bundled_routes.savings(rows)
    assert s['physical_vs_rule_based_percent'] == pytest.approx(-20.0)
    assert s['paper_vs_rule_based_percent'] == pytest.approx(-25.0)
    assert s['cold_vs_rule_based_percent'] == pytest.approx(-25.0)
    assert s['headline_vs_rule_based_percent'] == pytest.approx(-25.0)      # (2.1 - 2.8) / 2.8
    assert s['physical_vs_traditional_percent'] is None     # no traditional run
    assert rows[1]['outside_by_limit_s'] == {'coolant_above_max': 3.0}
    assert rows[0]['generator_max_kw'] == pytest.approx(4.5)
    table = bundled_routes.markdown(rows)
    assert '| vecto_regional_delivery | -25.0 % / -20.0 % / -25.0 % / -25.0 % | - / - / - / - |' in table
    assert '| vecto_regional_delivery | optimal | 2.100 | 2.000 | 1.500 | 2.100 | 0.100 | 0 s |' in table
    assert '| 3 s (coolant_above_max 3 s) |' in table


def test_a_run_twice_is_an_error():
    rows = [bundled_routes.run_figures(_summary('optimal', 2.0, 1.5, 2.1))] * 2
    with pytest.raises(ValueError, match='optimal .*twice'):
        bundled_routes.savings(rows)


def test_from_json_reads_the_folder_and_names_a_bad_file(tmp_path, capsys):
    runs = tmp_path / 'runs'
    (runs / 'a').mkdir(parents=True)
    (runs / 'a' / 'opt.json').write_text(json.dumps(_summary('optimal', 2.0, 1.5, 2.1)))
    (runs / 'rb.json').write_text(json.dumps(_summary('rule_based', 2.5, 2.0, 2.8)))
    out = tmp_path / 'table.json'
    assert bundled_routes.main(['--from-json', str(runs), '--json', str(out)]) == 0
    saved = json.loads(out.read_text())
    assert saved['savings'][0]['physical_vs_rule_based_percent'] == pytest.approx(-20.0)
    (runs / 'bad.json').write_text(json.dumps({'inputs': {'route': 'x'}}))
    capsys.readouterr()
    assert bundled_routes.main(['--from-json', str(runs)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'bad.json' in err and 'controller' in err
    (runs / 'bad.json').write_text(json.dumps(_summary('optimal', 2.0, 1.5, 2.1)))
    assert bundled_routes.main(['--from-json', str(runs)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'opt.json' in err and 'bad.json' in err and 'twice' in err


def test_a_json_file_that_is_no_summary_gets_one_line(tmp_path, capsys):
    (tmp_path / 'summary.json').write_text(json.dumps([{'run': 'a report row'}]))    # report's summary.json: a list
    assert bundled_routes.main(['--from-json', str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'summary.json' in err and 'not a JSON object' in err
