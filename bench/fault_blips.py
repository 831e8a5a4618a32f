"""
Where the fallback steps of a killed-controller run come from (doc/sources.md, "Executors").

Reads the results bag of the killed-controller test of `tests/test_faults.py` (run with
`--basetemp DIR`: DIR/test_killed_controller_gives_m0/results) and, with `--trace`, the
hop trace of the same run (AUX_HOP_TRACE, aux_common.hop_trace). Prints the share of plant steps in
the fallback before the kill and in the window the test judges after the restart, the fallback
episodes, and per command of the restarted controller whether it reached the plant before the
plant needed it (by its vehicle-state callback two steps on, the latest a command is not stale at
command_timeout_s 1.5 s), with the three hops of the late ones: plant publish -> controller callback,
controller callback -> command published, command published -> plant callback.

    python bench/fault_blips.py --results DIR/test_killed_controller_gives_m0/results --trace TRACE
"""
from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np

S = 1_000_000_000


def fallback_shares(bag) -> dict:
    """Fallback shares before the kill and in the test's judged window after the restart, and the episodes."""
    from aux_bringup.results import load_results
    res = load_results(bag)
    plant, t_cmd = res['plant'], np.asarray(res['command']['t_s'])
    gaps = np.flatnonzero(np.diff(t_cmd) > 3.0)
    if not gaps.size:
        raise ValueError(f'{bag}: no gap of more than 3 s in the commands (no killed controller)')
    t_last = t_cmd[gaps[0]]
    tp, fb = np.asarray(plant['t_s']), np.asarray(plant['fallback_active'], dtype=bool)
    after = np.flatnonzero((tp > t_last) & fb)
    if not after.size or fb[after[0]:].all():
        raise ValueError(f'{bag}: the plant did not fall back after the kill, or never left the fallback')
    t_end = tp[after[0] + np.argmax(~fb[after[0]:])]
    back = (tp > t_end + 2.0) & (tp < tp.max() - 3.0)     # the window the test judges
    before = (tp > tp.min() + 10.0) & (tp < t_last)
    idx = np.flatnonzero(fb & back)
    episodes = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1) if idx.size else []
    return {'before': float(fb[before].mean()), 'before_steps': int(before.sum()), 'after': float(fb[back].mean()),
            'after_steps': int(back.sum()), 'episodes': [(float(tp[e[0]] - tp[0]), len(e)) for e in episodes]}


def late_commands(trace_dir) -> dict:
    """The restarted controller's commands against the plant's need, from the hop trace."""
    from aux_common.hop_trace import read_trace
    records = read_trace(trace_dir)

    def first(node, kind, topic):
        out = {}
        for r in records:
            if r.node == node and r.kind == kind and r.topic == topic:
                out.setdefault(r.stamp_ns, r)
        return out
    plant_pub, ctrl_cb = first('plant', 'pub', 'plant/state'), first('controller', 'cb', 'plant/state')
    ctrl_pub, plant_cmd = first('controller', 'pub', 'controller/command'), first('plant', 'cb', 'controller/command')
    plant_veh, player_veh = first('plant', 'cb', 'vehicle/state'), first('player', 'pub', 'vehicle/state')
    rows = []
    for s in sorted(ctrl_pub):
        if s in plant_pub and s in ctrl_cb and s in plant_cmd and s + 2 * S in plant_veh:
            hops = ((ctrl_cb[s].t0_ns - plant_pub[s].t1_ns) / 1e6, (ctrl_pub[s].t1_ns - ctrl_cb[s].t0_ns) / 1e6,
                    (plant_cmd[s].t0_ns - ctrl_pub[s].t1_ns) / 1e6)
            rows.append((s, *hops, plant_veh[s + 2 * S].t0_ns < plant_cmd[s].t0_ns))
    veh = sorted(plant_veh)
    # the plant's own lag: the longest wall time between two of its vehicle-state callbacks
    plant_gap_ms = max((plant_veh[b].t0_ns - plant_veh[a].t0_ns) / 1e6 for a, b in zip(veh, veh[1:]))
    if not rows:
        raise ValueError(f'{trace_dir}: no command with its plant state, callbacks and the plant step two on')
    late = [r for r in rows if r[4]]
    # late commands published before the player published the vehicle state that the plant took first
    overtaken = [(player_veh[s + 2 * S].t0_ns - ctrl_pub[s].t1_ns) / 1e6 for s, *_ in late
                 if s + 2 * S in player_veh and ctrl_pub[s].t1_ns < player_veh[s + 2 * S].t0_ns]
    hops = np.array([r[1:4] for r in late]) if late else np.zeros((0, 3))
    return {'commands': len(rows), 'late': len(late), 'first_late_s': [round(r[0] / S - rows[0][0] / S) for r in late],
            'late_hops_max_ms': hops.max(axis=0).tolist() if late else [], 'overtaken_by_ms': overtaken,
            'plant_gap_max_ms': plant_gap_ms}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--results', required=True, help="the test's results bag")
    parser.add_argument('--trace', help='the hop trace directory of the same run (AUX_HOP_TRACE)')
    args = parser.parse_args(argv)
    from aux_common.bagio import BagError
    from aux_common.hop_trace import TraceError
    try:
        shares = fallback_shares(pathlib.Path(args.results))
        late = late_commands(args.trace) if args.trace else None
    except (BagError, TraceError, ValueError) as exc:
        print(f'fault_blips: {exc}', file=sys.stderr)
        return 2
    print(f'fallback: {shares["before"]:.1%} of {shares["before_steps"]} steps before the kill, '
          f'{shares["after"]:.1%} of {shares["after_steps"]} judged after the restart; episodes (start s of the '
          'route, steps): '
          + ', '.join(f'{t:.0f} ({n})' for t, n in shares['episodes']))
    if late is not None:
        print(f'{late["late"]} of {late["commands"]} commands of the restarted controller reached the plant after '
              f'it needed them (the first ten at {late["first_late_s"][:10]} s after its first); largest hops of the '
              f'late ones '
              f'(plant -> controller, controller, command -> plant) {late["late_hops_max_ms"]} ms; '
              f'{len(late["overtaken_by_ms"])} published before the vehicle state that overtook them '
              f'(by {[round(x, 1) for x in late["overtaken_by_ms"]]} ms); the plant\'s vehicle-state callbacks at '
              f'most {late["plant_gap_max_ms"]:.0f} ms apart (50 ms at 20x real time)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
