"""The note when late solves hand much of a route to the fallback: by hand, and through run_route."""
import json

import pytest

from aux_bringup.results import late_fallback_note, LATE_FALLBACK_NOTE_SHARE
from aux_bringup.run_route import main as run_route


def test_no_note_below_the_share_and_a_note_with_the_figures_above_it():
    summary = {'duration_s': 1000.0}
    late = 'solve late: 1500 ms > budget 1000 ms'
    at_share = [late] * int(LATE_FALLBACK_NOTE_SHARE * 1000) + [''] * 950
    assert late_fallback_note(summary, at_share, 1.0, 1.0) == ''      # 50 s of 1000 s: not more than 5 %
    reasons = [late] * 120 + ['solve failed: x'] * 300 + ['no plan yet'] * 5 + [''] * 575
    note = late_fallback_note(summary, reasons, 1.0, 1.0)
    assert 'drove 120 s of the 1000 s route (12 %)' in note            # only the late seconds count
    assert 'later than the 1 s budget' in note and '--time-budget-s' in note
    assert late_fallback_note(summary, reasons, 2.0, 0.5).startswith('the optimal controller drove 240 s')


def test_a_run_without_duration_or_fallback_gets_no_note():
    assert late_fallback_note({}, ['solve late: 2 s'] * 10, 1.0, 1.0) == ''
    assert late_fallback_note({'duration_s': 100.0}, [''] * 100, 1.0, 1.0) == ''
    assert late_fallback_note({'duration_s': 100.0}, ['solve failed: x'] * 100, 1.0, 1.0) == ''


@pytest.mark.slow
def test_run_route_says_when_late_solves_drove_the_route(short_hill_bag, tmp_path, capsys):
    out = tmp_path / 'late.json'
    rc = run_route(['--bag', str(short_hill_bag), '--controller', 'optimal', '--time-budget-s', '0.001',
                    '--json', str(out), '--no-progress', '--no-figure'])
    assert rc == 0
    summary = json.loads(out.read_text())
    assert summary['fallback_s'] > 0.5 * summary['duration_s']
    assert summary['late_fallback_note'].startswith('the optimal controller drove')
    assert 'run_route: note: the optimal controller drove' in capsys.readouterr().err
