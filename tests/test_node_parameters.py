"""
The nodes' ROS parameters: descriptors, params files, bad values, unknown names, runtime changes.

The nodes are built in-process in a private rclpy context (their parameters come from ``cli_args``
exactly as from ``ros2 run ... --ros-args``); the one-line error is checked on a real ``ros2 run``.
"""
import math
import pathlib
import subprocess
import types

import pytest
from rclpy.parameter import Parameter

from aux_common.node_util import check_parameter_names, ParameterError

ROOT = pathlib.Path(__file__).resolve().parents[1]
CONFIG = {pkg: ROOT / 'src' / pkg / 'config' for pkg in ('aux_plant', 'aux_controller', 'aux_predictor')}


def make(cls, ctx, *ros_args):
    node = cls(context=ctx, cli_args=['--ros-args', *ros_args])
    check_parameter_names(node)
    return node


def plant(ctx, *args):
    from aux_plant.plant_node import PlantNode
    return make(PlantNode, ctx, *args)


def controller(ctx, *args):
    from aux_controller.controller_node import ControllerNode
    return make(ControllerNode, ctx, *args)


def predictor(ctx, *args):
    from aux_predictor.predictor_node import PredictorNode
    return make(PredictorNode, ctx, *args)


def specs_by_node():
    from aux_common.node_util import FAULT_PARAMETERS
    from aux_controller import controller_node
    from aux_plant import plant_node
    from aux_predictor import predictor_node
    return {
        'plant': plant_node.PARAMETERS + FAULT_PARAMETERS,
        'controller': controller_node.NODE_PARAMETERS + controller_node.settings_parameters(controller_node._defaults())
        + FAULT_PARAMETERS,
        'predictor': predictor_node.settings_parameters() + predictor_node.NODE_PARAMETERS + FAULT_PARAMETERS,
    }


@pytest.mark.parametrize('node', ['plant', 'controller', 'predictor'])
def test_every_parameter_has_a_meaning_a_range_or_choices_and_a_default_inside(node):
    for spec in specs_by_node()[node]:
        assert spec.description, spec.name
        d = spec.descriptor()
        if isinstance(spec.default, float) and not math.isnan(spec.default) and not spec.read_only:
            assert d.floating_point_range, f'{node}: changeable {spec.name} has no range'
        if spec.value_range is not None:
            lo, hi = spec.value_range
            assert lo <= spec.default <= hi, f'{node}: {spec.name} default {spec.default} outside [{lo}, {hi}]'
        if spec.choices:
            assert spec.default in spec.choices and all(c in d.description for c in spec.choices)
        if spec.unit:
            assert d.description.startswith(f'[{spec.unit}]'), spec.name


def test_controller_declares_every_setting_with_its_choices():
    from aux_controller import factory, settings
    from aux_controller.controller_node import _defaults, NODE_PARAMETERS, settings_parameters
    specs = {s.name: s for s in settings_parameters(_defaults())}
    assert set(specs) == set(settings.PARAMETERS)
    assert specs['solver'].choices == settings.SOLVERS and specs['nlp_backend'].choices == settings.NLP_BACKENDS
    assert specs['terminal'].choices == settings.TERMINALS
    assert {s.name: s for s in NODE_PARAMETERS}['controller'].choices == factory.NODE_CONTROLLERS
    # only what is read at every step or solve is writable
    writable = {n for n, s in specs.items() if not s.read_only}
    assert writable == {n for n, (group, _) in settings.PARAMETERS.items() if group == 'supervision'}


def test_params_files_load_with_the_declared_defaults(ros_context):
    from aux_controller.factory import apply_electrical, fitted_model, load_settings
    p = plant(ros_context, '--params-file', str(CONFIG['aux_plant'] / 'plant.yaml'))
    assert p.get_parameter('command_timeout_s').value == 1.5 and p.variant == 'electric'
    c = controller(ros_context, '-p', 'controller:=rule_based',
                   '--params-file', str(CONFIG['aux_controller'] / 'controller.yaml'),
                   '--params-file', str(CONFIG['aux_controller'] / 'controller_node.yaml'))
    # controller.yaml is also the settings file the in-process runs load: the node ends up with the same
    # (with its electrical variant applied, as every controller the factory builds)
    assert c.settings == apply_electrical(load_settings(), fitted_model())[0]
    q = predictor(ros_context, '--params-file', str(CONFIG['aux_predictor'] / 'predictor.yaml'))
    assert q.get_parameter('matcher.gps_sigma_m').value == 5.0
    for node in (p, c, q):
        node.destroy_node()


def test_every_controller_kind_builds_in_the_node(ros_context):
    # the traditional controller has no settings of its own: the node once died reading them (make demo)
    from aux_controller.factory import apply_electrical, fitted_model, load_settings
    for kind in ('traditional', 'rule_based'):
        c = controller(ros_context, '-p', f'controller:={kind}')
        assert c.ctrl.name == kind
        assert c.settings == apply_electrical(load_settings(), fitted_model())[0]
        c.destroy_node()


def test_solver_pmp_reports_the_uniform_grid_it_runs(ros_context, capfd):
    # the parameter grid keeps its 'graded' (read-only); the node says at start that uniform runs
    c = controller(ros_context, '-p', 'controller:=optimal', '-p', 'solver:=pmp')
    assert c.get_parameter('grid').value == 'graded' and c.settings.problem.grid == 'uniform'
    assert sorted(c.settings_not_as_set) == ["grid 'graded' not applied: 'uniform' runs (solver pmp solves on the "
                                             'step_s grid)', "terminal_soc_value 'lookahead' not applied: 'band_l1' "
                                             'runs (solver pmp ends every horizon at mid-band SOC)']
    c.destroy_node()
    err = capfd.readouterr().err
    assert "parameter grid 'graded' not applied: 'uniform' runs" in err and 'solver pmp, grid uniform' in err, err
    c = controller(ros_context, '-p', 'controller:=optimal', '-p', 'solver:=pmp', '-p', 'grid:=uniform',
                   '-p', 'terminal_soc_value:=band_l1')
    assert c.settings_not_as_set == []
    c.destroy_node()


def test_solver_pmp_reports_the_terminal_soc_value_it_runs(ros_context, capfd):
    # as the grid: the parameter keeps what was set, band_l1 runs (the paper's method ends at mid-band SOC itself)
    c = controller(ros_context, '-p', 'controller:=optimal', '-p', 'solver:=pmp', '-p', 'grid:=uniform',
                   '-p', 'terminal_soc_value:=recharge')
    assert c.get_parameter('terminal_soc_value').value == 'recharge'
    assert c.settings.problem.terminal_soc_value == 'band_l1'
    assert c.settings_not_as_set == ["terminal_soc_value 'recharge' not applied: 'band_l1' runs "
                                     '(solver pmp ends every horizon at mid-band SOC)']
    c.destroy_node()
    err = capfd.readouterr().err
    assert "parameter terminal_soc_value 'recharge' not applied" in err and 'terminal_soc_value band_l1' in err, err


def test_a_params_file_value_reaches_the_settings(ros_context, tmp_path):
    f = tmp_path / 'mine.yaml'
    f.write_text('controller:\n  ros__parameters:\n    coolant_max_degc: 90.0\n    time_budget_s: 2.5\n')
    c = controller(ros_context, '-p', 'controller:=rule_based', '--params-file', str(f), '-p', 'soc_min:=0.3')
    assert c.settings.problem.coolant_max_degc == 90.0 and c.settings.supervision.time_budget_s == 2.5
    assert c.settings.problem.soc_min == 0.3 and c.ctrl.settings == c.settings
    c.destroy_node()


@pytest.mark.parametrize('make_node,arg,words', [
    (plant, 'command_timeout_s:=-3.0', ['command_timeout_s', '[0.1, 600.0] s']),
    (plant, 'command_timeout_s:=abc', ['command_timeout_s', "'abc'", 'floating-point']),
    (plant, 'drive_variant:=diesel', ['drive_variant', 'electric, mechanical']),
    (plant, 'initial_soc:=1.5', ['initial_soc', '[0.0, 1.0]']),
    (controller, 'solver:=foo', ['solver', 'nlp, pmp']),
    (controller, 'time_budget_s:=0', ['time_budget_s', 'floating-point']),
    (controller, 'coolant_min_degc:=96.0', ['coolant_min_degc', 'below coolant_max_degc']),
    (predictor, 'matcher.lock_fixes:=0', ['matcher.lock_fixes', 'an integer in [1, 10000]']),
    (predictor, 'mode:=psychic', ['mode', 'map, oracle']),
])
def test_a_bad_value_is_one_line_naming_the_parameter_and_what_is_allowed(ros_context, make_node, arg, words):
    with pytest.raises(ParameterError) as err:
        make_node(ros_context, '-p', 'controller:=rule_based', '-p', arg) if make_node is controller \
            else make_node(ros_context, '-p', arg)
    text = str(err.value)
    assert '\n' not in text
    for word in words:
        assert word in text, (word, text)


def test_an_unknown_name_is_reported_with_the_closest_declared_one(ros_context, tmp_path):
    with pytest.raises(ParameterError, match=r'unknown parameter\(s\) coolant_maxx_degc \(did you mean '
                                             r'coolant_max_degc\?\)'):
        controller(ros_context, '-p', 'controller:=rule_based', '-p', 'coolant_maxx_degc:=90.0')
    f = tmp_path / 'p.yaml'
    f.write_text('plant:\n  ros__parameters:\n    params_fil: x.yaml\n')
    with pytest.raises(ParameterError, match='unknown parameter.*params_fil'):
        plant(ros_context, '--params-file', str(f))


def test_the_deprecated_plant_params_file_name_still_loads_the_physics(ros_context):
    physics = CONFIG['aux_plant'] / 'plant_mechanical.yaml'
    p = plant(ros_context, '-p', 'drive_variant:=mechanical', '-p', f'params_file:={physics}')
    assert p.plant.params.variant == 'mechanical'
    p.destroy_node()
    with pytest.raises(ParameterError, match='plant_params_file only'):
        plant(ros_context, '-p', f'params_file:={physics}', '-p', f'plant_params_file:={physics}')


def changeable(node):
    return [s for s in node_specs(node) if not s.read_only]


def node_specs(node):
    return specs_by_node()[node.get_name()]


def other_value(spec):
    lo, hi = spec.value_range
    return type(spec.default)(lo + 0.5 * (min(hi, lo + 100) - lo)) if spec.default != lo + 0.5 * (
        min(hi, lo + 100) - lo) else type(spec.default)(lo)


@pytest.mark.parametrize('make_node', [plant, controller, predictor])
def test_every_changeable_parameter_takes_a_new_value_and_read_only_ones_refuse(ros_context, make_node):
    node = make_node(ros_context, '-p', 'controller:=rule_based') if make_node is controller else make_node(ros_context)
    specs = changeable(node)
    assert specs, 'every node has something to change at run time'
    for spec in specs:
        if spec.name in ('guard_band_k', 'guard_slew_zone_k'):
            value = 1.0          # below half the coolant band
        elif spec.name == 'control_horizon_s':
            value = 50.0         # a whole number of grid steps, below the horizon
        else:
            value = other_value(spec)
        result = node.set_parameters([Parameter(spec.name, value=value)])[0]
        assert result.successful, (spec.name, value, result.reason)
        assert node.get_parameter(spec.name).value == value
        if make_node is controller:   # the value the controller reads
            assert node.ctrl.settings.parameters().get(spec.name, value) == value, spec.name
    read_only = next(s for s in node_specs(node) if s.read_only)
    result = node.set_parameters([Parameter(read_only.name, value=read_only.default)])[0]
    assert not result.successful and 'read-only' in result.reason
    node.destroy_node()


def test_refused_runtime_changes_give_the_reason_and_change_nothing(ros_context):
    c = controller(ros_context, '-p', 'controller:=rule_based')
    before = c.settings
    result = c.set_parameters([Parameter('guard_band_k', value=20.0)])[0]
    assert not result.successful and 'guard_band_k' in result.reason and 'half the coolant band' in result.reason
    result = c.set_parameters([Parameter('time_budget_s', value=-1.0)])[0]
    assert not result.successful and 'out of range' in result.reason
    result = c.set_parameters([Parameter('control_horizon_s', value=33.3)])[0]
    assert not result.successful and 'whole number of grid steps' in result.reason
    assert c.settings == before and c.ctrl.settings == before
    c.destroy_node()


def test_a_runtime_command_timeout_changes_when_the_plant_falls_back(ros_context):
    p = plant(ros_context)
    p.command, p.command_stamp_ns, p.command_plan = (0.5, 0.5, 0.5), 0, None
    assert p.current_command(2_000_000_000)[0] is None          # 2 s old, timeout 1.5 s: fallback
    assert p.set_parameters([Parameter('command_timeout_s', value=3.0)])[0].successful
    assert p.current_command(2_000_000_000)[0] == (0.5, 0.5, 0.5)  # the same command now holds
    p.destroy_node()


@pytest.mark.slow
def test_a_runtime_prediction_age_changes_what_the_optimal_controller_calls_stale(ros_context):
    from aux_common.interfaces import PlantSnapshot
    c = controller(ros_context)
    snap = PlantSnapshot(100.0, 85.0, 0.5, 20.0, 1200.0)
    old = types.SimpleNamespace(stamp_s=70.0)          # 30 s old: stale under the default 25 s
    assert 'limit 25.0 s' in c.ctrl.update(100.0, snap, old).fallback_reason
    assert c.set_parameters([Parameter('prediction_max_age_s', value=20.0)])[0].successful
    older = types.SimpleNamespace(stamp_s=78.0)         # 22 s old: stale only under the new limit
    status = c.ctrl.update(100.0, snap, older)
    assert status.fallback_active and 'stale prediction (22.0 s old, limit 20.0 s)' == status.fallback_reason
    c.destroy_node()


@pytest.mark.processes
@pytest.mark.parametrize('pkg,exe,arg,name', [
    ('aux_plant', 'plant', 'command_timeout_s:=-3.0', 'command_timeout_s'),
    ('aux_plant', 'plant', 'command_timeout_s:=abc', 'command_timeout_s'),
    ('aux_controller', 'controller', 'coolant_maxx_degc:=90.0', 'coolant_maxx_degc'),
    ('aux_predictor', 'predictor', 'mode:=psychic', 'mode'),
])
def test_ros2_run_with_a_bad_parameter_prints_one_line_and_fails(pkg, exe, arg, name):
    proc = subprocess.run(['ros2', 'run', pkg, exe, '--ros-args', '-p', arg], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert 'Traceback' not in proc.stderr + proc.stdout
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and name in lines[0], proc.stderr


@pytest.mark.processes
def test_help_lists_every_parameter_with_its_default():
    proc = subprocess.run(['ros2', 'run', 'aux_plant', 'plant', '--help'], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    assert 'command_timeout_s (default 1.5; a floating-point number (with a decimal point) in [0.1, 600.0] s)' \
        in proc.stdout
    assert "drive_variant (default 'electric'; one of electric, mechanical, read-only)" in proc.stdout


def test_solving_ahead_sets_the_thread_switch_interval_and_the_node_closes_its_worker(ros_context):
    import sys
    was = sys.getswitchinterval()
    try:
        sys.setswitchinterval(0.005)
        c = controller(ros_context)   # solve_ahead_s 0 (controller.yaml): the interpreter's interval stays
        assert sys.getswitchinterval() == pytest.approx(0.005)
        assert c.set_parameters([Parameter('solve_ahead_s', value=30.0)])[0].successful
        assert c.ctrl.settings.supervision.solve_ahead_s == 30.0
        assert sys.getswitchinterval() == pytest.approx(0.0005)
        c.close()
        assert c.ctrl._pool is None and c.ctrl._ahead is None
        c.destroy_node()
    finally:
        sys.setswitchinterval(was)
