"""``calibrate --bag DIR --params NAME[,NAME...] [--base FILE] [--output FILE]``."""
from __future__ import annotations

import pathlib
import sys


def main(argv=None) -> int:
    """
    Fit the named plant parameters so the simulated coolant temperature matches the recorded one.

    The recorded one is the bag's ``plant/state``. Prints the fit (RMSE and max error, before and
    after, and the values) and writes the fitted parameter file (default:
    ``plant_<variant>_calibrated.yaml`` in the current directory). Exits 1 with one line on bad input.
    """
    from aux_common.cli import deprecated_alias, parser
    ap = parser('aux_plant', 'calibrate', main.__doc__)
    ap.add_argument('--bag', required=True, help='rosbag2 directory with vehicle/state and plant/state')
    ap.add_argument('--params', required=True, help='comma-separated parameter names, e.g. '
                    'radiator.air_side_ua_design_w_per_k,air_path.ram_pressure_recovery')
    ap.add_argument('--plant-params-file', default=None, help="starting plant physics file, or 'mechanical'/'electric' "
                    '(default: the shipped file of the variant recorded in the bag)')
    deprecated_alias(ap, '--base', '--plant-params-file')
    ap.add_argument('--output', default=None, help='parameter file to write (default plant_<variant>_calibrated.yaml)')
    ap.add_argument('--max-evaluations', type=int, default=60, help='least-squares function evaluations (default 60)')
    args = ap.parse_args(argv)
    try:
        from aux_plant.calibrate import BagError, CalibrationError, calibrate, check_names, read_recording
        from aux_plant.plant_params import PlantParamsError, load_plant_params
        names = check_names(args.params.split(','))
        if args.max_evaluations < 1:
            raise CalibrationError(f'--max-evaluations must be a positive integer, got {args.max_evaluations}')
        if not pathlib.Path(args.bag).exists():
            raise CalibrationError(f'{args.bag}: bag not found')
        rec = read_recording(args.bag)
        base = load_plant_params(args.plant_params_file or rec.variant)
        result = calibrate(rec, base, names, source=f'bag {pathlib.Path(args.bag).name}',
                           max_nfev=args.max_evaluations)
        out = pathlib.Path(args.output or f'plant_{base.variant}_calibrated.yaml')
        result.params.to_yaml(out, header=f'Plant parameters calibrated by `calibrate` to {args.bag}\n'
                                          f'fitted: {", ".join(names)}; coolant RMSE {result.rmse_k:.3f} K, '
                                          f'max error {result.max_error_k:.3f} K')
    except (CalibrationError, PlantParamsError, BagError, ValueError) as exc:
        print(f'calibrate: {exc}', file=sys.stderr)
        return 1
    except OSError as exc:
        print(f'calibrate: {exc.filename or ""}: {exc.strerror or exc}', file=sys.stderr)
        return 1
    print(f'bag {args.bag}: {len(rec.trace)} vehicle samples, {len(rec.measured_coolant_degc)} coolant readings, '
          f'variant {rec.variant}')
    print(f'before: RMSE {result.rmse_before_k:.3f} K, max error {result.max_error_before_k:.3f} K')
    print(f'after:  RMSE {result.rmse_k:.3f} K, max error {result.max_error_k:.3f} K '
          f'({result.evaluations} evaluations: {result.status})')
    for n in names:
        print(f'  {n}: {result.initial_values[n]:.6g} -> {result.fitted_values[n]:.6g}')
    print(f'wrote {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
