"""
CPU of the predictor per simulated second: a road bag replayed through the node's own per-state logic.

The bag's route/profile, GPS fixes and vehicle states go through ``aux_predictor.node_loop.PredictorLoop``
(the class the predictor node calls), with the node's settings in the graph: defaults, ``--mode`` (oracle:
the bag's recorded future), the controller's prediction horizon on a 1 s grid, a prediction every 10 s, a
status every 5 s. Prints the CPU time (time.process_time) per simulated second in total and split by call
(update_fix, update_vehicle_state, predict, status; the rest is the loop and the timing itself). Reading the
bag and building the predictor are not counted.

``--save F.npz`` stores every output (each fix result's fields, each forecast's arrays, each status's level,
message and key values, refused states); ``--compare F.npz`` checks this run against such a file: bit for bit,
and where not, per output the number of differing entries and the largest difference, and whether any
decision (fix accepted or rejected and why, status level and message) changed. Exit status 1 when not
identical.

    nice -n 10 python bench/predictor_step.py --bag bags/koblenz_trier --mode oracle --save results/i20/ref.npz
    nice -n 10 python bench/predictor_step.py --bag bags/koblenz_trier --mode oracle --compare results/i20/ref.npz
"""
from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys
import time

import numpy as np

CALLS = ('update_fix', 'update_vehicle_state', 'predict', 'status')
# Outputs whose differences are decisions, not rounding.
DECISIONS = ('fix_accepted', 'fix_reason', 'status_level', 'status_message', 'refused_stamp_ns',
             'forecast_stamp_ns', 'forecast_n', 'forecast_error_stamp_ns', 'forecast_fuel_injected')


def read_bag(path):
    """(route/profile message, [(stamp_ns, topic, message)] of gps/fix and vehicle/state in stamp order)."""
    from aux_common.bagio import read_messages
    from aux_common.node_util import time_to_ns
    profile, stream = None, []
    for topic, _, msg in read_messages(path, ['route/profile', 'gps/fix', 'vehicle/state']):
        if topic == 'route/profile':
            profile = msg
        else:
            stream.append((time_to_ns(msg.header.stamp), topic, msg))
    if profile is None:
        raise SystemExit(f'--bag {path}: no route/profile message')
    stream.sort(key=lambda item: item[0])    # stable: a state keeps its place before the fix of its step
    return profile, stream


def default_horizon_s() -> float:
    """The graph's predictor horizon with the controller's default settings (aux_bringup.graph)."""
    from aux_controller.factory import load_settings
    return float(load_settings(None).problem.prediction_horizon_s)


class Outputs:
    """Every output of a replay, as flat arrays for an .npz."""

    def __init__(self):
        self.fix = {'stamp_ns': [], 'accepted': [], 'reason': [], 'candidate_distance_m': [], 'cross_track_m': []}
        self.refused = {'stamp_ns': [], 'message': []}
        self.forecast_error = {'stamp_ns': [], 'message': []}
        self.forecasts = []
        self.status = {'stamp_ns': [], 'level': [], 'message': [], 'key_values': []}

    def add(self, stamp_ns, step):
        for t_fix, res in step.fixes:
            for key, value in (('stamp_ns', t_fix), ('accepted', res.accepted), ('reason', res.reason),
                               ('candidate_distance_m', res.candidate_distance_m),
                               ('cross_track_m', res.cross_track_m)):
                self.fix[key].append(value)
        if step.refused:
            self.refused['stamp_ns'].append(stamp_ns)
            self.refused['message'].append(step.refused)
        if step.forecast_error:
            self.forecast_error['stamp_ns'].append(stamp_ns)
            self.forecast_error['message'].append(step.forecast_error)
        if step.forecast is not None:
            self.forecasts.append((stamp_ns, step.forecast))
        if step.status is not None:
            st = step.status
            self.status['stamp_ns'].append(stamp_ns)
            self.status['level'].append(st.level)
            self.status['message'].append(st.message)
            self.status['key_values'].append(';'.join(f'{k}={v}' for k, v in st.key_values()))

    def arrays(self) -> dict[str, np.ndarray]:
        out = {}
        for prefix, group in (('fix', self.fix), ('refused', self.refused), ('forecast_error', self.forecast_error),
                              ('status', self.status)):
            for key, values in group.items():
                out[f'{prefix}_{key}'] = np.array(values, dtype=np.int64 if key == 'stamp_ns' else None)
        out['forecast_stamp_ns'] = np.array([s for s, _ in self.forecasts], dtype=np.int64)
        out['forecast_n'] = np.array([len(fc.time_from_stamp_s) for _, fc in self.forecasts], dtype=np.int64)
        if self.forecasts:
            for f in dataclasses.fields(self.forecasts[0][1]):
                values = [getattr(fc, f.name) for _, fc in self.forecasts]
                if isinstance(values[0], np.ndarray) or values[0] is None:
                    out[f'forecast_{f.name}'] = np.concatenate(
                        [np.full(0, np.nan) if v is None else np.asarray(v) for v in values])
                else:
                    out[f'forecast_{f.name}'] = np.array(values)
        return out


def replay(bag, mode: str, horizon_s: float, grid_step_s: float = 1.0, publish_period_s: float = 10.0,
           profile_to=None):
    """Replay the bag; returns (Outputs, {call: [n, cpu_s]}, total cpu_s, simulated s)."""
    from aux_common.road_bag import read_road_bag
    from aux_predictor.node_loop import PredictorLoop
    from aux_predictor.predictor import config_from_parameters, Predictor
    profile, stream = read_bag(bag)
    predictor = Predictor(config_from_parameters({'mode': mode}))
    if mode == 'oracle' and not predictor.set_oracle_trace(
            read_road_bag(bag, require_route=True, with_fixes=False).trace):
        raise SystemExit(f'--bag {bag}: {predictor.last_error}')
    if not predictor.set_route_profile(profile.name, profile.distance_m, profile.altitude_m, profile.grade,
                                       profile.speed_limit_mps, profile.stop_duration_s, profile.latitude_deg,
                                       profile.longitude_deg):
        raise SystemExit(f'--bag {bag}: {predictor.last_error}')
    cpu = {name: [0, 0.0] for name in CALLS}
    clock = time.process_time

    def timed(name, fn):
        acc = cpu[name]

        def call(*args, **kwargs):
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                acc[1] += clock() - t0
                acc[0] += 1
        return call
    for name in CALLS:
        setattr(predictor, name, timed(name, getattr(predictor, name)))
    loop = PredictorLoop(predictor, np.arange(0.0, horizon_s - 1e-9, grid_step_s))
    outputs = Outputs()
    prof = None
    if profile_to:
        import cProfile
        prof = cProfile.Profile()
        prof.enable()
    t0 = clock()
    for stamp_ns, topic, msg in stream:
        if topic == 'gps/fix':
            loop.add_fix(stamp_ns, msg)
        else:
            outputs.add(stamp_ns, loop.on_vehicle(stamp_ns, msg, publish_period_s))
    total = clock() - t0
    if prof is not None:
        prof.disable()
        prof.dump_stats(profile_to)
    states = [s for s, topic, _ in stream if topic == 'vehicle/state']
    return outputs, cpu, total, (states[-1] - states[0]) / 1e9


def compare(new: dict, ref: dict) -> list[str]:
    """Lines describing every difference between two output sets (empty: bit for bit the same)."""
    lines = []
    for key in sorted(set(new) | set(ref)):
        if key not in new or key not in ref:
            lines.append(f'{key}: only in {"the reference" if key in ref else "this run"}')
            continue
        a, b = np.asarray(new[key]), np.asarray(ref[key])
        if a.shape != b.shape:
            lines.append(f'{key}: shape {a.shape} here, {b.shape} in the reference')
            continue
        if a.dtype.kind == 'f' and b.dtype.kind == 'f':
            same = a.tobytes() == b.tobytes()
            if not same:
                differ = ~((a == b) | (np.isnan(a) & np.isnan(b)))
                both = differ & np.isfinite(a) & np.isfinite(b)
                diff = np.abs(a[both] - b[both]) if both.any() else np.zeros(1)
                rel = diff / np.maximum(np.abs(b[both]), 1e-300) if both.any() else np.zeros(1)
                k = int(np.flatnonzero(differ)[0]) if differ.any() else -1
                lines.append(f'{key}: {int(differ.sum())} of {a.size} differ (NaN/inf pattern changed: '
                             f'{int((differ & ~both).sum())}); largest |diff| {diff.max():.3g}, relative '
                             f'{rel.max():.3g}; first at index {k}' if differ.any()
                             else f'{key}: equal values, different bits (signed zeros or NaN payloads)')
        elif not np.array_equal(a, b):
            differ = a != b
            k = int(np.flatnonzero(differ)[0])
            lines.append(f'{key}: {int(differ.sum())} of {a.size} differ; first at index {k}: '
                         f'{a[k]!r} here, {b[k]!r} in the reference')
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--bag', default='bags/koblenz_trier', help='road bag (default bags/koblenz_trier)')
    parser.add_argument('--mode', choices=('oracle', 'map'), default='oracle',
                        help="the predictor's mode (default oracle, the graph's)")
    parser.add_argument('--horizon-s', type=float, default=None,
                        help="prediction horizon [s] (default: the graph's, from the controller's settings)")
    parser.add_argument('--save', metavar='F.npz', help='store every output here')
    parser.add_argument('--compare', metavar='F.npz', help='check the outputs against a file --save wrote')
    parser.add_argument('--profile', metavar='F.prof', help='cProfile of the replay (read with pstats)')
    args = parser.parse_args(argv)
    bag = pathlib.Path(args.bag)
    if not bag.exists():
        parser.error(f'--bag {bag}: no such bag')
    horizon = default_horizon_s() if args.horizon_s is None else args.horizon_s
    if not horizon > 0:
        parser.error(f'--horizon-s must be > 0, got {horizon}')
    outputs, cpu, total, sim_s = replay(bag, args.mode, horizon, profile_to=args.profile)
    print(f'{bag.name} {args.mode}: {sim_s:.0f} simulated s, horizon {horizon:.0f} s; CPU {total:.3f} s = '
          f'{1e3 * total / sim_s:.3f} ms per simulated s')
    rest = total - sum(c for _, c in cpu.values())
    for name, (n, c) in list(cpu.items()) + [('rest', (len(outputs.fix['stamp_ns']), rest))]:
        print(f'  {name:22s} {n:7d} calls  {c:8.3f} s  {1e3 * c / sim_s:7.3f} ms/sim s  {100 * c / total:5.1f} %')
    arrays = outputs.arrays()
    if args.save:
        pathlib.Path(args.save).parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(args.save, **arrays)
        print(f'saved {len(arrays)} outputs to {args.save}')
    if args.compare:
        with np.load(args.compare) as ref:
            lines = compare(arrays, dict(ref))
        if not lines:
            print(f'identical to {args.compare}: every output bit for bit')
            return 0
        decided = [line for line in lines if line.split(':')[0] in DECISIONS]
        print(f'differs from {args.compare}:')
        for line in lines:
            print('  ' + line)
        print('  decisions changed (fix accepted/reason, status level/message, forecast count or delta): '
              + ('yes' if decided else 'none'))
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
