"""
`ros2 run aux_bringup run_graph`: the whole graph as separate processes over DDS, one route.

Starts the recorder, plant, predictor and controller through `ros2 run` in a private ROS domain
(with the graph's Fast DDS profile, graph_env), then the player in lockstep; shows progress; when
the bag has played, stops every process with SIGINT (recorder last, so it gets everything) and
writes the results bag and a JSON summary with the same fields as the in-process `run_route`
(aux_bringup.run_route).
"""
from __future__ import annotations

import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import time

from aux_bringup.progress import Progress

RESULT_TOPICS = ['vehicle/state', 'plant/state', 'plant/external_variables', 'controller/command',
                 'controller/status', 'predictor/prediction', '/diagnostics']


class GraphError(Exception):
    pass


LOCKSTEP_WAIT_S = 10.0
PROGRESS_PERIOD_S = 10.0   # [s of the route] how often the nodes off the critical path report their progress


def controller_changes(args) -> dict:
    """
    The changes to controller.yaml the graph's controller runs with, by flat name.

    The horizons, the solver and the time budget of run_graph's options, then the --param controller:NAME:=VALUE
    ones (later on the node's command line, so they win), each value read as YAML as ROS reads a parameter.
    """
    import yaml
    from aux_controller.settings import PARAMETERS
    changes = {'horizon_s': float(args.horizon_s), 'control_horizon_s': float(args.control_horizon_s)}
    if getattr(args, 'solver', None):
        changes['solver'] = args.solver
    if getattr(args, 'time_budget_s', None) is not None:
        changes['time_budget_s'] = float(args.time_budget_s)
    for spec in getattr(args, 'param', None) or []:
        node, _, assignment = spec.partition(':')
        name, _, value = assignment.partition(':=')
        if node == 'controller' and name in PARAMETERS:
            changes[name] = yaml.safe_load(value)
    return changes


def prediction_horizon_s(args) -> float:
    """
    The predictor's horizon [s]: the controller's, plus its look-ahead (terminal_soc_value 'lookahead', 'threshold').

    The controller's settings: controller.yaml with ``controller_changes`` (doc/controller.md 4).
    """
    from aux_controller.factory import load_settings
    return float(load_settings(None, **controller_changes(args)).problem.prediction_horizon_s)


def node_commands(args, bag, out_bag):
    ros = ['--ros-args', '-p', 'use_sim_time:=true']
    # A lockstep step waits this long (wall time) for its command, prediction and answers before it goes
    # on without them: long enough that a slow solve on a loaded machine does not change the run.
    wait_s = args.lockstep_wait_s
    from aux_controller.factory import drive_variant
    variant = drive_variant(args.controller)
    # wait_for_subscribers: each topic's readers in this graph (plant/state: player, controller, recorder;
    # controller/command: player, plant, recorder; predictor/prediction: controller, recorder; the rest the
    # recorder or the player), so a node handles no message before its writers have matched them
    plant = ['ros2', 'run', 'aux_plant', 'plant', *ros, '-p', f'drive_variant:={variant}',
             '-p', f'initial_coolant_temp_degc:={args.initial_coolant_temp_degc}',
             '-p', f'initial_soc:={args.initial_soc}', '-p', 'lockstep:=true',
             '-p', f'command_wait_s:={float(wait_s)}',
             '-p', 'wait_for_subscribers:=[plant/state=3,plant/external_variables=1]']
    predictor = ['ros2', 'run', 'aux_predictor', 'predictor', *ros, '-p', f'mode:={args.predictor}',
                 '-p', f'road_bag:={bag}', '-p', f'horizon_s:={prediction_horizon_s(args)}',
                 '-p', 'publish_period_s:=10.0', '-p', f'progress_period_s:={PROGRESS_PERIOD_S}',
                 '-p', 'wait_for_subscribers:=[predictor/prediction=2,predictor/progress=1]']
    controller = ['ros2', 'run', 'aux_controller', 'controller', *ros, '-p', f'controller:={args.controller}',
                  '-p', f'solver:={args.solver}', '-p', f'horizon_s:={float(args.horizon_s)}',
                  '-p', f'control_horizon_s:={float(args.control_horizon_s)}', '-p', 'lockstep:=true',
                  '-p', 'prediction_period_s:=10.0', '-p', f'lockstep_wait_s:={float(wait_s)}',
                  '-p', 'wait_for_subscribers:=[controller/command=3,controller/status=1]']
    if args.time_budget_s is not None:
        controller += ['-p', f'time_budget_s:={float(args.time_budget_s)}']
    # The recorder (and the predictor, above) are off the critical path: they tell the player their progress
    # once per PROGRESS_PERIOD_S of the route, not every step (messages cost CPU the two cores share;
    # doc/architecture.md, "Where the cores go").
    # Every result topic is stamped, so the recorder never reads its clock: it runs without sim time and
    # takes no /clock (one message and callback less per step).
    recorder = ['ros2', 'run', 'aux_bringup', 'record', '--output', str(out_bag), '--topics', *RESULT_TOPICS,
                '--progress-period-s', str(PROGRESS_PERIOD_S)]
    player = ['ros2', 'run', 'aux_bringup', 'play', str(bag), '--lockstep', '--progress',
              '--answer-timeout-s', str(3.0 * wait_s),
              '--answer-topics', 'plant/state', 'controller/command',
              '--lagging-topics', 'predictor/progress', 'recorder/progress', '--max-lag-steps', '200',
              '--lagging-period-s', str(PROGRESS_PERIOD_S),
              '--wait-topics', 'vehicle/state=3', 'gps/fix=1', '--wait-timeout-s', '120']
    out = {'recorder': recorder, 'plant': plant, 'predictor': predictor, 'controller': controller, 'player': player}
    for spec in getattr(args, 'param', None) or []:
        node, _, assignment = spec.partition(':')
        if node not in ('plant', 'predictor', 'controller') or ':=' not in assignment:
            raise GraphError(f'--param {spec!r}: expected NODE:NAME:=VALUE with NODE plant, predictor or controller')
        out[node] += ['-p', assignment]
    return out


def stop(procs, names, timeout_s=30.0, term_timeout_s=5.0, poll_s=0.01) -> dict[str, float]:
    """
    Stop the named processes together: SIGINT to all, then SIGTERM, then SIGKILL to those still running.
    SIGINT is a clean shutdown (the recorder closes its bag); SIGKILL goes to `ros2 run`, whose child
    dies with it (the shim's parent-death signal). All get the signal at once, so the stop takes as
    long as the slowest node, not the sum; returns the seconds from the SIGINT to each one's exit.
    """
    live = {n: procs[n] for n in names if procs.get(n) is not None and procs[n].poll() is None}
    t0 = time.monotonic()
    took = {}
    for sig, wait_s in ((signal.SIGINT, timeout_s), (signal.SIGTERM, term_timeout_s)):
        for name, proc in live.items():
            if name not in took and proc.poll() is None:
                proc.send_signal(sig)
        deadline = time.monotonic() + wait_s
        while True:
            for name, proc in live.items():
                if name not in took and proc.poll() is not None:
                    took[name] = time.monotonic() - t0
            if len(took) == len(live) or time.monotonic() > deadline:
                break
            time.sleep(poll_s)
        if len(took) == len(live):
            break
    for name, proc in live.items():
        if name not in took:
            print(f'run_graph: {name} did not stop on SIGINT and SIGTERM; killed', file=sys.stderr)
            proc.kill()
            proc.wait()
            took[name] = time.monotonic() - t0
    return took


DDS_PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def graph_env(domain: int, environ=None) -> dict:
    """
    The environment of the graph's processes: a private ROS domain on this machine, and the graph's Fast DDS profile.

    The profile (config/fastdds_graph.xml) shortens the participants' announcement period; a profile the
    user names in FASTRTPS_DEFAULT_PROFILES_FILE or FASTDDS_DEFAULT_PROFILES_FILE is kept instead.
    """
    from aux_common.config import package_file
    env = dict(os.environ if environ is None else environ, ROS_DOMAIN_ID=str(domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    if not any(env.get(name) for name in DDS_PROFILE_VARIABLES):
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(package_file('aux_bringup', 'config/fastdds_graph.xml', __file__))
    return env


def run_graph(args) -> dict:
    from domain_coordinator import domain_id
    from aux_bringup.results import summary_from_results

    bag = pathlib.Path(args.bag).resolve()
    if not (bag / 'metadata.yaml').is_file():
        raise GraphError(f'{bag}: not a rosbag2 bag (no metadata.yaml)')
    out_dir = pathlib.Path(args.output).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    out_bag = out_dir / f'{args.controller}_{args.predictor}'
    if out_bag.exists():
        import shutil
        shutil.rmtree(out_bag)
    logs = out_dir / 'logs'
    logs.mkdir(exist_ok=True)
    cmds = node_commands(args, bag, out_bag)
    procs = {}
    t_start = time.monotonic()
    t_first_step = t_played = None
    with domain_id() as dom:
        env = graph_env(dom)
        try:
            for name in ('recorder', 'plant', 'predictor', 'controller'):
                procs[name] = subprocess.Popen(cmds[name], env=env, stdout=open(logs / f'{name}.log', 'w'),
                                               stderr=subprocess.STDOUT)
            procs['player'] = subprocess.Popen(cmds['player'], env=env, stdout=subprocess.PIPE,
                                               stderr=subprocess.STDOUT, text=True)
            pattern = re.compile(r'\[play\] (\d+)/(\d+) steps, t=(\d+)')
            progress = Progress(sys.stderr)
            player_log = open(logs / 'player.log', 'w')
            for line in procs['player'].stdout:
                player_log.write(line)
                m = pattern.search(line)
                if m and t_first_step is None:
                    t_first_step = time.monotonic()
                if m and not args.no_progress:
                    progress.update(int(m.group(1)), int(m.group(2)), float(m.group(3)), time.monotonic() - t_start)
                for name in ('plant', 'predictor', 'controller', 'recorder'):
                    if procs[name].poll() is not None:
                        raise GraphError(f'{name} exited early with code {procs[name].returncode} '
                                         f'(log: {logs / (name + ".log")})')
            procs['player'].wait()
            t_played = time.monotonic()
            player_log.close()
            progress.close()
            if procs['player'].returncode != 0:
                raise GraphError(f'player failed with code {procs["player"].returncode} (log: {logs / "player.log"})')
            time.sleep(0.5)
        finally:
            t_stop = time.monotonic()
            stop_s = stop(procs, ['player', 'controller', 'predictor', 'plant'])
            t_nodes = time.monotonic()
            stop_s.update(stop(procs, ['recorder']))
    wall_s = time.monotonic() - t_start
    from aux_bringup.results import limits_note, load_results, store_run_inputs
    res = load_results(out_bag)
    from aux_bringup.results import run_provenance
    from aux_controller.factory import apply_electrical, drive_variant, fitted_model, load_settings
    # what the controller node runs: its settings (with the --param changes) and its electrical variant applied
    settings = apply_electrical(load_settings(None, **controller_changes(args)), fitted_model())[0]
    summary = summary_from_results(out_bag, res=res, inputs={
        'bag': str(bag), 'controller': args.controller, 'solver': args.solver, 'predictor': args.predictor,
        'horizon_s': args.horizon_s, 'control_horizon_s': args.control_horizon_s, 'time_budget_s': args.time_budget_s,
        'mode': 'graph', 'drive_variant': drive_variant(args.controller), 'electrical': settings.problem.electrical,
        'settings': settings.parameters()})
    summary['inputs'].update(run_provenance(road_bag=bag))
    summary['limits_note'] = limits_note(res, summary, args.controller)
    store_run_inputs(out_bag, summary['inputs'])
    summary['wall_s'] = wall_s
    # where the wall time went: starting the processes until the first step is played (imports, the
    # controller's NLP construction, discovery), playing, stopping (results bag closed)
    if t_first_step is not None and t_played is not None:
        summary['wall_phases_s'] = {'startup': t_first_step - t_start, 'play': t_played - t_first_step,
                                    'stop': t_start + wall_s - t_played}
        # the stop phase: the wait for the last messages, the nodes (signalled together), the recorder
        summary['stop_phases_s'] = {'drain': t_stop - t_played, 'nodes': t_nodes - t_stop,
                                    'recorder': t_start + wall_s - t_nodes,
                                    **{f'{name}_exit': s for name, s in stop_s.items()}}
    # lockstep steps that went on without their command or prediction (plant, controller) or the
    # player's answers (a node starved past --lockstep-wait-s): a run with any may not repeat another
    summary['lockstep_steps_went_on'] = lockstep_steps_went_on(logs)
    summary['results_bag'] = str(out_bag)
    return summary


def lockstep_steps_went_on(logs) -> dict:
    """
    Lockstep steps that went on without their input, from a run's node logs in the directory logs.

    plant: without the command, controller: without the prediction (their warning lines), player:
    without the answers (its "late answers"; None when its log has no final line).
    """
    from aux_common.node_util import LOCKSTEP_WENT_ON
    logs = pathlib.Path(logs)
    out = {name: (logs / f'{name}.log').read_text(errors='replace').count(LOCKSTEP_WENT_ON)
           for name in ('plant', 'controller')}
    late = re.search(r'(\d+) late answers', (logs / 'player.log').read_text(errors='replace'))
    out['player'] = int(late.group(1)) if late else None
    return out


def install_stop_handlers() -> None:
    """
    SIGINT and SIGTERM raise KeyboardInterrupt (the run stops its nodes and exits 130).

    Set for SIGINT too: Python keeps an inherited SIG_IGN (a script's background job, `cmd &`), and
    run_graph then played to the end and exited 0 on Ctrl-C; the nodes set theirs (node_util.run).
    """
    def on_stop(_signum, _frame):
        raise KeyboardInterrupt
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_stop)


def main(argv=None):
    from aux_common.cli import deprecated_alias, parser as cli_parser
    parser = cli_parser('aux_bringup', 'run_graph', __doc__)
    parser.add_argument('--bag', required=True, help='road bag directory (e.g. bags/koblenz_trier)')
    parser.add_argument('--controller', choices=['optimal', 'rule_based', 'traditional'], default='optimal',
                        help='controller kind (aux_controller.factory)')
    parser.add_argument('--solver', choices=['pmp', 'nlp'], default='nlp', help='solver of the optimal controller')
    parser.add_argument('--predictor', choices=['map', 'oracle'], default='oracle',
                        help='oracle: the recorded future; map: GPS fixes matched on the route map')
    parser.add_argument('--horizon-s', type=float, default=600.0, help='prediction horizon tp [s]')
    parser.add_argument('--control-horizon-s', type=float, default=100.0, help='control horizon tc [s]')
    parser.add_argument('--param', action='append', metavar='NODE:NAME:=VALUE',
                        help='extra ROS parameter for one node, e.g. controller:solver:=pmp (repeatable)')
    parser.add_argument('--time-budget-s', type=float, default=None,
                        help="wall time per solve before the fallback [s] (default: the controller settings' 1 s)")
    parser.add_argument('--initial-coolant-temp-degc', type=float, default=85.0,
                        help='coolant temperature at the start [degC] (default 85, as run_route)')
    parser.add_argument('--initial-soc', type=float, default=0.55,
                        help='buffer state of charge at the start (default 0.55)')
    parser.add_argument('--lockstep-wait-s', type=float, default=LOCKSTEP_WAIT_S,
                        help='wall time a step waits for its command and prediction before going on without them '
                             '(the plant accepts at most 10 s) [s]')
    parser.add_argument('--output', default='results/graph', help='directory for the results bag and logs')
    parser.add_argument('--json', help='write the summary as JSON to this file')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    deprecated_alias(parser, '--quiet', '--no-progress', nargs=0)
    args = parser.parse_args(argv)
    if not args.horizon_s > args.control_horizon_s > 0:
        parser.error(f'need horizon > control horizon > 0, got {args.horizon_s} and {args.control_horizon_s}')

    install_stop_handlers()
    try:
        summary = run_graph(args)
    except (GraphError, ValueError) as exc:
        print(f'run_graph: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('run_graph: interrupted; processes stopped', file=sys.stderr)
        return 130
    text = json.dumps(summary, indent=2)
    if args.json:
        pathlib.Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        pathlib.Path(args.json).write_text(text)
    print(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
