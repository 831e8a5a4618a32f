"""
`make mutation`: mutation testing of the core modules with mutmut, one module at a time.

For each module a scratch directory build/mutation/<module>/ holds a copy of the module's Python package
(src/<pkg>/<pkg> as src/<pkg>) and a mutmut configuration that mutates that one file and runs the module's own fast
tests (from their place in the workspace). mutmut copies the package into mutants/ and puts mutants/src first on the
import path, so the tests import the mutated package, not colcon's install; mutmut itself refuses to run when a
forced-fail run passes (the tests do not reach the mutated code). Every mutant runs only the tests that called the
mutated function. Figures per module and the surviving mutants are printed at the end. doc/testing.md has the
measured scores and the reasons for the survivors left.

Environment: MUTATION_MODULES (comma-separated names of MODULES below, default all), MUTATION_MAX_S (wall-time
budget per module [s], default 900; past it the module's run is stopped and the mutants checked so far are scored),
MUTATION_JOBS (mutmut workers, default 2), MUTATION_SHOW (diffs of at most this many survivors per module, default 5),
MUTATION_SCORE_ONLY=1 (no run: the table from the results already in build/mutation/). Functions in EXCLUDED are not
mutated; the table counts their mutants as excluded and the reasons are printed.
Runs under nice 19: the heaviest job on a shared machine.
"""
import ast
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
WORK = ROOT / 'build' / 'mutation'
FAST = ['-m', 'not slow and not processes and not linter']

# module name -> (package, file in the package, test paths relative to the workspace, extra pytest arguments)
MODULES = {
    'audit': ('aux_truck', 'audit.py', ['src/aux_truck/test/test_audit_hand.py', 'src/aux_truck/test/test_audit.py'],
              FAST),
    'vehicle': ('aux_truck', 'vehicle.py',
                ['src/aux_truck/test/test_vehicle_params.py', 'src/aux_truck/test/test_vehicle.py',
                 'src/aux_truck/test/test_vecto_class5.py'], FAST),
    'powertrain': ('aux_truck', 'powertrain.py',
                   ['src/aux_truck/test/test_powertrain.py', 'src/aux_truck/test/test_vehicle.py'], FAST),
    'simulation': ('aux_truck', 'simulation.py',
                   ['src/aux_truck/test/test_simulation_inputs.py', 'src/aux_truck/test/test_vehicle.py'], FAST),
    'cooling': ('aux_plant', 'cooling.py',
                ['src/aux_plant/test/test_cooling_hand.py', 'src/aux_plant/test/test_cooling.py',
                 'src/aux_plant/test/test_properties.py'], FAST),
    'electrical': ('aux_plant', 'electrical.py',
                   ['src/aux_plant/test/test_electrical.py', 'src/aux_plant/test/test_properties.py'], FAST),
    'model': ('aux_controller', 'model.py',
              ['src/aux_controller/test/test_model_properties.py',
               'src/aux_controller/test/test_bad_control_model_params.py'], FAST),
    # the hand cases of the problem's pieces; test_optima.py (solvers, about 25 s a start) is too slow per mutant
    'problem': ('aux_controller', 'problem.py',
                ['src/aux_controller/test/test_problem.py', 'src/aux_controller/test/test_discretisation.py'], FAST),
    # not test_optima.py: every one of its tests builds solvers (about 25 s per start), far too slow per mutant
    'discretisation': ('aux_controller', 'discretisation.py',
                       ['src/aux_controller/test/test_discretisation.py',
                        'src/aux_controller/test/test_model_properties.py'], FAST),
    # 2-4 stage NLPs with optima by hand (test_nlp_small.py, 32 tests in 7 s) and the scripted fallback chain; not
    # the 120-stage files (test_electrical_limits.py, test_instances.py, test_nlp_solver_state.py: 60 s together,
    # each mutant of _build would run them all) nor test_optima.py (minutes), which cover it in `make test`
    'nlp': ('aux_controller', 'nlp.py',
            ['src/aux_controller/test/test_nlp_small.py', 'src/aux_controller/test/test_nlp_fallback_chain.py'],
            FAST),
    # the stand-in solver's supervision tests (fast) and the ones with a 120-stage NLP
    'receding_horizon': ('aux_controller', 'receding_horizon.py',
                         ['src/aux_controller/test/test_receding_horizon_supervision.py',
                          'src/aux_controller/test/test_receding_horizon.py'], FAST),
    'guard': ('aux_controller', 'guard.py', ['src/aux_controller/test/test_guard.py'], FAST),
    'forecast': ('aux_predictor', 'forecast.py',
                 ['src/aux_predictor/test/test_forecast.py', 'src/aux_predictor/test/test_forecast_vehicle.py'], FAST),
    'map_matching': ('aux_predictor', 'map_matching.py',
                     ['src/aux_predictor/test/test_map_matching_hand.py',
                      'src/aux_predictor/test/test_map_matching.py'], FAST),
    'bagio': ('aux_common', 'bagio.py',
              ['src/aux_common/test/test_bagio_writers.py', 'src/aux_common/test/test_bagio_messages.py',
               'tests/test_recorder_close.py',
               'tests/test_bag_roundtrip.py', 'src/aux_common/test/test_bad_bags.py'],
              FAST),
    'record_node': ('aux_bringup', 'record_node.py', ['tests/test_recorder_close.py'], []),
}

# Functions of a module left out of its mutants, each with the reason (printed with the table; doc/testing.md). Their
# mutants are not run and not scored; mutmut runs the module's other functions by name.
EXCLUDED = {
    'audit': {
        ('comparison_markdown', 'table_markdown', 'per_auxiliary_markdown', 'vecto_markdown'):
            'Markdown text of the CLI tables (column layout, number formats): the figures in them are scored in the '
            'functions that compute them',
        ('route_figure',): 'a PNG plot (colours, labels, sizes): nothing a unit test can compare',
    },
    'record_node': {
        ('main',): 'argument parsing and start-up of the node process, reached only by the process tests '
                   '(tests/test_record_play.py, tests/test_bad_inputs_processes.py, tests/test_help_texts.py)',
    },
}

# modules whose tests run rclpy: DDS threads do not survive a fork, so mutmut forks its workers from a clean server
FORK_UNSAFE = {'record_node', 'bagio'}


def prepare(name: str) -> pathlib.Path:
    """
    The scratch copy of a module's package, its tests and their helpers, as mutmut wants it.

    The package laid out as in its ament package (<pkg>/, test/, config/), the workspace tests under tests/ with
    their helpers, the root conftest.py and pytest.ini; mutmut copies it all into mutants/. Paths the tests reach
    outside their package (the bags, the interface package) are links into the workspace.
    """
    pkg, filename, tests, extra = MODULES[name]
    work = WORK / name
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    ignore = shutil.ignore_patterns('__pycache__')
    src = ROOT / 'src' / pkg
    shutil.copytree(src / pkg, work / pkg, ignore=ignore)
    for sub in ('test', 'config'):
        if (src / sub).is_dir():
            shutil.copytree(src / sub, work / sub, ignore=ignore)
    shutil.copytree(ROOT / 'tests' / 'support', work / 'tests' / 'support', ignore=ignore)
    for t in tests:
        if t.startswith('tests/'):
            shutil.copy2(ROOT / t, work / t)
    for f in ('conftest.py', 'pytest.ini'):
        shutil.copy2(ROOT / f, work / f)
    (work / 'mutants').mkdir()
    (work / 'mutants' / 'bags').symlink_to(ROOT / 'bags')
    (work / 'aux_msgs').symlink_to(ROOT / 'src' / 'aux_msgs')   # test/ -> parents[2] / 'aux_msgs'
    (work / 'mutants' / 'tests' / 'bad_inputs').parent.mkdir(parents=True)
    (work / 'mutants' / 'tests' / 'bad_inputs').symlink_to(ROOT / 'tests' / 'bad_inputs')
    selection = [t.replace(f'src/{pkg}/', '') for t in tests] + extra + ['-p', 'no:cacheprovider']
    isolation = 'forkserver' if name in FORK_UNSAFE else 'fork'
    lines = ['[mutmut]', f'source_paths = {pkg}', f'only_mutate = {pkg}/{filename}',
             'also_copy =', '    conftest.py', '    pytest.ini', '    config',
             f'process_isolation = {isolation}',
             'pytest_add_cli_args_test_selection =', *(f'    {a}' for a in selection), '']
    (work / 'setup.cfg').write_text('\n'.join(lines))
    return work


def excluded_functions(name: str) -> set[str]:
    return {f for group in EXCLUDED.get(name, {}) for f in group}


def mangled_functions(name: str) -> list[tuple[str, str]]:
    """(function or method name, mutmut's key prefix) of every function and method of a module, in source order."""
    pkg, filename, _, _ = MODULES[name]
    tree = ast.parse((ROOT / 'src' / pkg / pkg / filename).read_text())
    prefix = f'{pkg}.{filename[:-3]}.'
    out = []
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            out.append((node.name, f'{prefix}x_{node.name}'))
        elif isinstance(node, ast.ClassDef):
            out += [(f.name, f'{prefix}x\u01c1{node.name}\u01c1{f.name}') for f in node.body
                    if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))]
    return out


def is_excluded(name: str, key: str) -> bool:
    function = key.rsplit('__mutmut_', 1)[0].rsplit('.', 1)[-1].split('\u01c1')[-1]
    return (function[2:] if function.startswith('x_') else function) in excluded_functions(name)


def run_module(name: str, budget_s: float, jobs: int) -> float:
    work = prepare(name)
    log = open(work / 'mutmut.log', 'w')
    t0 = time.monotonic()
    skip = excluded_functions(name)
    only = [f'{key}__mutmut_*' for f, key in mangled_functions(name) if f not in skip] if skip else []
    proc = subprocess.Popen(['nice', '-n', '19', sys.executable, '-m', 'mutmut', 'run', '--max-children', str(jobs),
                             *only],
                            cwd=work, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        proc.wait(timeout=budget_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        print(f'[mutation] {name}: time budget of {budget_s:.0f} s used up; scoring the mutants checked so far')
    log.close()
    return time.monotonic() - t0


def results(name: str) -> dict:
    from mutmut.stats import status_by_exit_code
    pkg, filename, _, _ = MODULES[name]
    meta = WORK / name / 'mutants' / pkg / (filename + '.meta')
    if not meta.exists():
        return {}
    codes = json.loads(meta.read_text())['exit_code_by_key']
    return {key: status_by_exit_code[code] for key, code in codes.items()}


def show(name: str, mutant: str) -> str:
    out = subprocess.run([sys.executable, '-m', 'mutmut', 'show', mutant], cwd=WORK / name, capture_output=True,
                         text=True)
    return out.stdout.strip()


def main() -> int:
    names = [n.strip() for n in os.environ.get('MUTATION_MODULES', ','.join(MODULES)).split(',') if n.strip()]
    unknown = [n for n in names if n not in MODULES]
    if unknown:
        print(f'MUTATION_MODULES: unknown module(s) {", ".join(unknown)}; known: {", ".join(MODULES)}',
              file=sys.stderr)
        return 2
    try:
        budget_s = float(os.environ.get('MUTATION_MAX_S', '900'))
        jobs = int(os.environ.get('MUTATION_JOBS', '2'))
        n_show = int(os.environ.get('MUTATION_SHOW', '5'))
    except ValueError as exc:
        print(f'MUTATION_MAX_S / MUTATION_JOBS / MUTATION_SHOW: not a number ({exc})', file=sys.stderr)
        return 2
    if not (budget_s > 0 and jobs >= 1):
        print(f'MUTATION_MAX_S must be > 0 and MUTATION_JOBS >= 1, got {budget_s}, {jobs}', file=sys.stderr)
        return 2
    score_only = os.environ.get('MUTATION_SCORE_ONLY', '') not in ('', '0')
    rows = []
    for name in names:
        if score_only:
            elapsed, load = float('nan'), float('nan')
        else:
            print(f'[mutation] {name}: mutmut over src/{MODULES[name][0]}/{MODULES[name][0]}/{MODULES[name][1]} '
                  f'(log: {(WORK / name / "mutmut.log").relative_to(ROOT)})', flush=True)
            elapsed = run_module(name, budget_s, jobs)
            load = os.getloadavg()[1]
        everything = results(name)
        if not everything:
            print(f'[mutation] {name}: no results (see the log)')
        res = {k: s for k, s in everything.items() if not is_excluded(name, k)}
        for group, reason in EXCLUDED.get(name, {}).items():
            n = sum(is_excluded(name, k) and k.rsplit('__mutmut_', 1)[0].endswith(tuple(group)) for k in everything)
            print(f'[mutation] {name}: excluded {n} mutants of {", ".join(group)}: {reason}')
        rows.append((name, res, len(everything) - len(res), elapsed, load))
        survivors = sorted(k for k, s in res.items() if s in ('survived', 'suspicious', 'timeout'))
        for k in survivors[:n_show]:
            print(show(name, k))
        if survivors:
            print(f'[mutation] {name}: survivors: {" ".join(survivors)}', flush=True)
        no_tests = sorted(k for k, s in res.items() if s == 'no tests')
        if no_tests:
            print(f'[mutation] {name}: no tests: {" ".join(no_tests)}', flush=True)
    print('\n| module | mutants | excluded | checked | killed | survived | no tests | other | score [%] | wall [s] '
          '| load (5 min) |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    tot = [0, 0, 0, 0, 0]
    for name, res, n_excluded, elapsed, load in rows:
        st = list(res.values())
        checked = [s for s in st if s not in ('not checked', 'check was interrupted by user')]
        killed = sum(s in ('killed', 'caught by type check', 'timeout') for s in checked)
        survived = sum(s in ('survived', 'suspicious') for s in checked)
        no_tests = sum(s == 'no tests' for s in checked)
        other = len(checked) - killed - survived - no_tests
        scored = killed + survived + no_tests
        score = 100.0 * killed / scored if scored else float('nan')
        print(f'| {name} | {len(st) + n_excluded} | {n_excluded} | {len(checked)} | {killed} | {survived} | {no_tests} '
              f'| {other} | {score:.1f} | {elapsed:.0f} | {load:.1f} |')
        tot = [tot[0] + killed, tot[1] + scored, tot[2] + len(st) + n_excluded, tot[3] + len(checked),
               tot[4] + n_excluded]
    if tot[1]:
        print(f'| all | {tot[2]} | {tot[4]} | {tot[3]} | {tot[0]} | | | | {100.0 * tot[0] / tot[1]:.1f} | | |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
