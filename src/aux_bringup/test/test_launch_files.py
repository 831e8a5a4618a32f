"""
Launch files cannot run here (launch is not on PyPI).

Check they are valid Python that names only executables the packages really declare.
"""
import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[3]


def declared(pkg):
    tree = ast.parse((ROOT / 'src' / pkg / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(getattr(t, 'id', '') == 'CONSOLE_SCRIPTS' for t in node.targets):
            return {elt.value.split('=')[0].strip() for elt in node.value.elts}
    return set()


def test_launch_files_parse_and_name_real_executables():
    files = sorted((ROOT / 'src').glob('*/launch/*.launch.py'))
    assert files, 'no launch files found'
    for path in files:
        tree = ast.parse(path.read_text(), filename=str(path))
        assert any(isinstance(n, ast.FunctionDef) and n.name == 'generate_launch_description' for n in tree.body), path
        for call in (n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, 'id', '') == 'Node'):
            kw = {k.arg: k.value for k in call.keywords}
            pkg, exe = kw['package'].value, kw['executable'].value
            assert (ROOT / 'src' / pkg).is_dir(), f'{path.name}: unknown package {pkg}'
            assert exe in declared(pkg), f'{path.name}: {pkg} has no executable {exe}'


def _graph_launch():
    path = ROOT / 'src' / 'aux_bringup' / 'launch' / 'graph.launch.py'
    return ast.parse(path.read_text(), filename=str(path))


def _calls(tree, name):
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, 'id', '') == name]


def _node_call(tree, executable):
    (call,) = [c for c in _calls(tree, 'Node')
               if {k.arg: k.value for k in c.keywords}['executable'].value == executable]
    return call


def _strings(node):
    return [n.value for n in ast.walk(node) if isinstance(n, ast.Constant) and isinstance(n.value, str)]


def test_graph_launch_arguments_match_run_graph():
    tree = _graph_launch()
    defaults = {}
    for call in _calls(tree, 'DeclareLaunchArgument'):
        kw = {k.arg: k.value for k in call.keywords}
        defaults[call.args[0].value] = kw['default_value'].value if 'default_value' in kw else None
    graph = ast.parse((ROOT / 'src' / 'aux_bringup' / 'aux_bringup' / 'graph.py').read_text())
    run_graph = {}
    for call in (n for n in ast.walk(graph)
                 if isinstance(n, ast.Call) and getattr(n.func, 'attr', '') == 'add_argument'):
        kw = {k.arg: k.value for k in call.keywords}
        if call.args and isinstance(call.args[0], ast.Constant) and 'default' in kw and isinstance(kw['default'],
                                                                                                   ast.Constant):
            run_graph[call.args[0].value] = kw['default'].value
    assert defaults['predictor'] == run_graph['--predictor'] == 'oracle'
    assert defaults['bag'] is None and defaults['controller'] == 'optimal'


def test_graph_launch_recorder_overwrites_player_waits_and_its_exit_shuts_down():
    tree = _graph_launch()
    assert '--overwrite' in _strings(_node_call(tree, 'record'))
    player_args = _strings(_node_call(tree, 'play'))
    assert '--wait-subscribers' in player_args and '--wait-topics' in player_args and 'vehicle/state' in player_args
    # the player Node is bound to a name, and OnProcessExit(target_action=<that name>, on_exit=[Shutdown(...)])
    (assign,) = [n for n in ast.walk(tree) if isinstance(n, ast.Assign) and isinstance(n.value, ast.Call)
                 and n.value is _node_call(tree, 'play')]
    player_name = assign.targets[0].id
    (on_exit,) = _calls(tree, 'OnProcessExit')
    kw = {k.arg: k.value for k in on_exit.keywords}
    assert isinstance(kw['target_action'], ast.Name) and kw['target_action'].id == player_name
    assert [getattr(e.func, 'id', '') for e in kw['on_exit'].elts] == ['Shutdown']
    (handler,) = _calls(tree, 'RegisterEventHandler')
    assert handler.args[0] is on_exit
    # and the handler is among the actions the launch returns
    (fn,) = [n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == '_nodes']
    (ret,) = [n for n in ast.walk(fn) if isinstance(n, ast.Return)]
    assert handler in ret.value.elts and any(isinstance(e, ast.Name) and e.id == player_name for e in ret.value.elts)
    # the subscribers waited for: plant, predictor and recorder all subscribe to vehicle/state
    (const,) = [n for n in tree.body if isinstance(n, ast.Assign) and n.targets[0].id == 'VEHICLE_STATE_SUBSCRIBERS']
    assert const.value.value == 3
