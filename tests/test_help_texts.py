"""Help texts: defaults shown, one name per concept (--ambient-temp-degc), the old name a deprecated alias."""
from aux_bringup import run_route


def test_run_route_help_shows_defaults_and_the_one_ambient_name():
    text = run_route.build_parser().format_help()
    assert text.startswith('usage: ros2 run aux_bringup run_route ')
    assert '--ambient-temp-degc AMBIENT_TEMP_DEGC' in text and '--ambient-degc ' not in text
    flat = ' '.join(text.split())
    assert 'ambient temperature for --route [degC] (default: 20.0)' in flat
    assert 'matched on the route map (default: oracle)' in flat and '``' not in text


def test_the_old_ambient_flag_still_works_with_a_warning(capsys):
    rc = run_route.main(['--route', 'no_such_route_anywhere', '--controller', 'rule_based', '--ambient-degc', '5'])
    err = capsys.readouterr().err.splitlines()
    assert rc == 2
    assert err[0] == ('run_route: warning: --ambient-degc is deprecated and goes in the next release; '
                      'use --ambient-temp-degc')
    assert err[1].startswith('run_route: error:') and 'no_such_route_anywhere' in err[1]
