"""
Where a lockstep graph run's wall time goes, hop by hop (doc/architecture.md, "Timing of a step").

Runs `run_graph` with AUX_HOP_TRACE set, so every node writes its timing records
(aux_common.hop_trace), and prints one line per hop (median, p90, share of the played wall time) and
the messages per simulated second per topic. `--trace DIR` tabulates the records of an earlier run.

    python bench/graph_hops.py --bag bags/vecto_regional_delivery --controller rule_based
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import sys


def run(args) -> pathlib.Path:
    from aux_bringup.graph import LOCKSTEP_WAIT_S, run_graph
    out = pathlib.Path(args.output).resolve()
    trace = out / 'trace'
    if trace.exists():
        shutil.rmtree(trace)
    os.environ['AUX_HOP_TRACE'] = str(trace)
    ns = argparse.Namespace(bag=args.bag, controller=args.controller, solver='nlp', predictor='oracle',
                            horizon_s=600.0, control_horizon_s=100.0, output=str(out), no_progress=True,
                            initial_coolant_temp_degc=85.0, initial_soc=0.55, time_budget_s=None,
                            lockstep_wait_s=LOCKSTEP_WAIT_S, param=None)
    try:
        summary = run_graph(ns)
    finally:
        del os.environ['AUX_HOP_TRACE']
    (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    print(f'run_graph: wall {summary["wall_s"]:.2f} s, phases '
          + ', '.join(f'{k} {v:.2f} s' for k, v in summary.get('wall_phases_s', {}).items())
          + f', energy from engine {summary["energy_from_engine_kwh"]:.6f} kWh')
    return trace


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--bag', default='bags/vecto_regional_delivery', help='road bag (default the shortest)')
    parser.add_argument('--controller', choices=['optimal', 'rule_based', 'traditional'], default='rule_based')
    parser.add_argument('--output', default='results/graph_hops', help='directory of the run and its trace')
    parser.add_argument('--trace', help='tabulate this trace directory instead of running the graph')
    args = parser.parse_args(argv)
    from aux_common.hop_trace import format_table, hop_table, read_trace, TraceError
    try:
        trace = pathlib.Path(args.trace) if args.trace else run(args)
        rows, totals = hop_table(read_trace(trace))
    except TraceError as exc:
        print(f'graph_hops: {exc}', file=sys.stderr)
        return 2
    print(format_table(rows, totals))
    with open('/proc/loadavg') as f:
        print(f'load average at the end: {f.read().split()[0:3]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
