"""
Help texts of every executable: one usage form, defaults shown, plain text, one name per concept.

Walks every console script of every package's setup.py, takes the argparse parser its main() builds
(without running anything) and checks its --help; the old names are hidden aliases that warn.
"""
import argparse
import importlib
import pathlib
import re

import pytest

from aux_bringup import run_route
from aux_common.cli import CANONICAL_OPTIONS

ROOT = pathlib.Path(__file__).resolve().parents[1]


def console_scripts():
    out = []
    for setup in sorted(ROOT.glob('src/*/setup.py')):
        for exe, module in re.findall(r"'(\w+) = ([\w.]+):main'", setup.read_text()):
            out.append((setup.parent.name, exe, module))
    return out


class _Captured(Exception):
    pass


def parser_of(module: str) -> argparse.ArgumentParser:
    """The parser main() builds: taken where it would parse, so nothing runs."""
    seen = []

    def capture(self, *args, **kwargs):
        seen.append(self)
        raise _Captured
    mod = importlib.import_module(module)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(argparse.ArgumentParser, 'parse_args', capture)
        mp.setattr(argparse.ArgumentParser, 'parse_known_args', capture)
        with pytest.raises(_Captured):
            mod.main(['exe'])
    return seen[0]


SCRIPTS = console_scripts()


def test_every_package_has_its_executables_walked():
    names = {exe for _, exe, _ in SCRIPTS}
    assert {'audit', 'make_road_bag', 'plant', 'calibrate', 'predictor', 'evaluate_predictor', 'controller',
            'play', 'record', 'run_graph', 'report', 'run_route', 'fit_control_model', 'study'} <= names


@pytest.mark.parametrize('pkg,exe,module', SCRIPTS, ids=[s[1] for s in SCRIPTS])
def test_help_has_one_usage_form_plain_text_and_every_default(pkg, exe, module):
    ap = parser_of(module)
    text = ap.format_help()
    assert text.startswith(f'usage: ros2 run {pkg} {exe} '), text.splitlines()[0]
    assert '``' not in text and not re.search(r':\w+:`', text), 'reStructuredText markup in the help'
    description = ' '.join((ap.description or '').split())
    assert description and not description.startswith(('ros2 run', '`')), description
    for action in ap._actions:
        if not action.option_strings or action.help == argparse.SUPPRESS or action.dest == 'help':
            continue
        assert action.help, f'{exe} {action.option_strings[0]}: no help text'
        d = action.default
        if d is None or d is False or (isinstance(d, (list, tuple, str)) and not d):
            continue
        shown = ap._get_formatter()._get_help_string(action) % {**vars(action), 'prog': ap.prog, 'default': d}
        assert 'default' in shown, f'{exe} {action.option_strings[0]}: default {d!r} not shown'


@pytest.mark.parametrize('pkg,exe,module', SCRIPTS, ids=[s[1] for s in SCRIPTS])
def test_one_name_per_concept(pkg, exe, module):
    ap = parser_of(module)
    visible = {o for a in ap._actions if a.help != argparse.SUPPRESS for o in a.option_strings}
    retired = {old for olds in CANONICAL_OPTIONS.values() for old in olds}
    assert not visible & retired, f'{exe}: {sorted(visible & retired)} (use {CANONICAL_OPTIONS})'
    for option in visible:
        if 'ambient' in option:
            assert option == '--ambient-temp-degc'
        assert option != '--quiet'
    for a in ap._actions:
        if a.help and 'physics file' in a.help:
            assert a.option_strings == ['--plant-params-file'], (exe, a.option_strings)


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


@pytest.mark.parametrize('module,argv,old,new,dest,value', [
    ('aux_bringup.graph', ['--bag', 'b', '--quiet'], '--quiet', '--no-progress', 'no_progress', True),
    ('aux_plant.calibrate_cli', ['--bag', 'b', '--params', 'x', '--base', 'f.yaml'], '--base',
     '--plant-params-file', 'plant_params_file', 'f.yaml'),
    ('aux_bringup.fit_control_model_cli', ['--output', 'o.yaml', '--params', 'f.yaml'], '--params',
     '--plant-params-file', 'plant_params_file', 'f.yaml'),
    ('aux_bringup.run_route', ['--route', 'r', '--controller', 'optimal', '--ambient-degc', '5'], '--ambient-degc',
     '--ambient-temp-degc', 'ambient_temp_degc', 5.0),
])
def test_deprecated_aliases_are_hidden_and_warn(module, argv, old, new, dest, value, capsys):
    ap = parser_of(module)
    assert old not in ap.format_help()
    args = ap.parse_args(argv)
    assert getattr(args, dest) == value
    exe = ap.prog.split()[-1]
    assert capsys.readouterr().err.strip() == (f'{exe}: warning: {old} is deprecated and goes in the next release; '
                                               f'use {new}')
