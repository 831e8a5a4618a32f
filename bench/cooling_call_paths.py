"""
Ways to evaluate the cooling step function, timed and compared bit for bit (doc/plant.md, "CPU per step").

Replays a results bag's vehicle states and commands (held over each 1 s step, as the plant node
does) through CoolingModel.step_outputs(n) called on preallocated arrays (Function.buffer): the
function as the plant builds it; with the integrator's 'simplify' option and expanded to SX; and,
with --compile, that SX function generated as C and compiled with gcc (-O2 -ffp-contract=off).
Prints the CPU per step of each and whether its states and outputs equal the plant's own, bit for bit.

    python bench/cooling_call_paths.py results/DIR/rule_based_oracle --compile
"""
from __future__ import annotations

import argparse
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np


def _replay(function, x0, inputs):
    buf, evaluate = function.buffer()
    xa, ua, dta = np.zeros(len(x0)), np.zeros(inputs.shape[1]), np.ones(1)
    xo, oo = np.zeros(len(x0)), np.zeros(function.size1_out(1))
    for i, a in enumerate((xa, ua, dta)):
        buf.set_arg(i, memoryview(a))
    for i, a in enumerate((xo, oo)):
        buf.set_res(i, memoryview(a))
    xk, states, outputs = x0.copy(), [], []
    c0 = time.process_time()
    for u in inputs:
        xa[:] = xk
        ua[:] = u
        evaluate()
        xk = xo.copy()
        states.append(xk)
        outputs.append(oo.copy())
    return (time.process_time() - c0) / len(inputs), np.array(states), np.array(outputs)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('bag', help='a results bag of a lockstep run (its vehicle/state and controller/command)')
    parser.add_argument('--compile', action='store_true', help='also the generated C (needs gcc)')
    args = parser.parse_args(argv)
    if not (pathlib.Path(args.bag) / 'metadata.yaml').is_file():
        print(f'cooling_call_paths: {args.bag}: not a rosbag2 bag (no metadata.yaml)', file=sys.stderr)
        return 2
    import casadi as ca
    sys.path.insert(0, str(pathlib.Path(__file__).parent))
    from fixed_costs import _node_messages
    from aux_common.messages import vehicle_sample
    from aux_msgs.msg import VehicleState
    from aux_plant.plant import Plant
    pairs = _node_messages(args.bag, 10**6)
    types = VehicleState.get_fields_and_field_types()
    samples = [vehicle_sample(v, types) for v, _ in pairs]
    commands = [(c.pump_speed, c.fan_speed, c.generator_power) for _, c in pairs]
    plant = Plant('electric')
    plant.reset(85.0, 0.55, samples[0].ambient_temp_degc)
    cool = plant.cooling
    n = cool.substeps(1.0)
    inputs = np.array([plant.cooling_inputs(s, c) for s, c in zip(samples[:-1], commands[:-1])])
    dt = ca.SX.sym('dt')
    dae = {'x': cool._x, 'p': ca.vertcat(cool._u, dt), 'ode': dt * cool._dxdt}
    rk = ca.integrator('cooling_rk', 'rk', dae, 0.0, 1.0, {'number_of_finite_elements': n, 'simplify': True})
    xs, us, dts = ca.MX.sym('x', len(plant.x)), ca.MX.sym('u', inputs.shape[1]), ca.MX.sym('dt')
    xf = rk(x0=xs, p=ca.vertcat(us, dts))['xf']
    expanded = ca.Function('cooling_step_outputs', [xs, us, dts], [xf, cool.outputs(xf, us)]).expand()
    paths = {'as the plant builds it': cool.step_outputs(n), f'simplify, SX ({expanded.n_instructions()} '
             'instructions)': expanded}
    if args.compile:
        tmp = pathlib.Path(tempfile.mkdtemp())
        gen = ca.CodeGenerator('cooling_step.c')
        gen.add(expanded)
        gen.generate(str(tmp) + os.sep)
        t0 = time.perf_counter()
        subprocess.run(['gcc', '-O2', '-ffp-contract=off', '-shared', '-fPIC', str(tmp / 'cooling_step.c'), '-o',
                        str(tmp / 'cooling_step.so')], check=True)
        print(f'gcc: {time.perf_counter() - t0:.2f} s wall')
        paths['generated C'] = ca.external('cooling_step_outputs', str(tmp / 'cooling_step.so'))
    ref = None
    for name, function in paths.items():
        cpu_s, states, outputs = _replay(function, plant.x, inputs)
        ref = ref or (states, outputs)
        same = states.tobytes() == ref[0].tobytes() and outputs.tobytes() == ref[1].tobytes()
        print(f'{name:40s} {cpu_s * 1e3:.4f} ms of CPU per step, {"the same bits" if same else "DIFFERENT"} '
              f'(largest state difference {np.max(np.abs(states - ref[0])):.3g})')
    print(f'{len(inputs)} steps, load {os.getloadavg()[0]:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
