"""``fit_control_model --output FILE``: identify c1..c11 of model (1) from plant runs."""
from __future__ import annotations

import datetime
import pathlib
import sys


def main(argv=None) -> int:
    """
    Fit c1..c11 and write FILE.

    FILE is YAML: ``constants: {c1: .., ..., c11: ..}`` as ``ControlModelParams.from_yaml`` reads it,
    plus the fit figures and the validation NRMSE; next to it (or in ``--figure-dir``) goes
    ``<stem>_validation.png`` in the style of the paper's Figure 11 (doc/plant.md). Exits 1 with one
    line on bad input and 2 if the validation NRMSE of x1 exceeds ``--max-nrmse``.
    """
    from aux_common.cli import deprecated_alias, parser
    ap = parser('aux_bringup', 'fit_control_model', "Identify c1..c11 of the paper's model (1) from plant runs and "
                "write them as YAML, with a validation figure in the style of the paper's Figure 11.")
    ap.add_argument('--output', required=True, help='YAML file to write the fitted constants to')
    ap.add_argument('--plant-params-file', default='electric',
                    help="plant physics file of the electric variant, or 'electric' for the shipped one")
    deprecated_alias(ap, '--params', '--plant-params-file')
    ap.add_argument('--figure-dir', default=None, help='directory for the PNG figures (default: next to --output)')
    ap.add_argument('--max-nrmse', type=float, default=0.10, help='validation bound on NRMSE of x1 (default 0.10)')
    args = ap.parse_args(argv)
    try:
        import yaml

        from aux_bringup import control_model_fit as fit
        from aux_plant.plant_params import load_plant_params
        params = load_plant_params(args.plant_params_file)
        if params.variant != 'electric':
            raise ValueError(f'{args.plant_params_file}: the control model is fitted to the electric variant, '
                             f'got {params.variant}')
        out = pathlib.Path(args.output)
        fig_dir = pathlib.Path(args.figure_dir) if args.figure_dir else out.parent
        fig_dir.mkdir(parents=True, exist_ok=True)
        out.parent.mkdir(parents=True, exist_ok=True)
        fit_runs, val_runs = fit.default_runs(params)
        constants, figures = fit.fit_constants(fit_runs)
        validation = {run.name: fit.run_figures(run, constants) for run in val_runs}
        png = fig_dir / f'{out.stem}_validation.png'
        fit.plot_validation(val_runs[0], constants, png)
        for run in val_runs[1:]:
            fit.plot_validation(run, constants, fig_dir / f'{out.stem}_validation_{run.name.split("@")[0]}.png')
        worst = max(v['nrmse_x1'] for v in validation.values())
        doc = {
            'constants': {f'c{i}': float(getattr(constants, f'c{i}')) for i in range(1, 12)},
            'fit': {
                'generated': datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%dT%H:%M:%SZ'),
                'plant_params': pathlib.Path(params.origin).name,
                'method': 'least_squares (output error on x1 for c1..c6, equation error on the soc rate for c7..c11)',
                'data': 'bundled routes through aux_truck.simulation.simulate_route '
                        f'({", ".join(f"{n} at {a:g} C" for n, a, _ in fit.FIT_ROUTES)}) and synthetic '
                        'hilly profiles (aux_truck.synthetic); electric variant, random piecewise-constant u1/u2/u3',
                'nrmse_definition': 'RMSE of x1 over (max - min) of the plant x1 on the run',
                'fit_runs': figures['x1'],
                'validation_runs': validation,
                'validation_figure': png.name,
                'soc_rate_rmse_per_s': figures['soc_rate_rmse_per_s'],
            },
        }
        out.write_text("# Constants c1..c11 of the paper's control-design model (1), fitted to the plant by\n"
                       '# fit_control_model (aux_bringup.control_model_fit). Units as in aux_controller.model.\n'
                       + yaml.safe_dump(doc, sort_keys=False, width=110))
    except (ValueError, OSError) as exc:
        print(f'fit_control_model: {exc}', file=sys.stderr)
        return 1
    for name, v in validation.items():
        print(f'validation {name}: NRMSE x1 {100 * v["nrmse_x1"]:.1f} %, RMSE {v["rmse_x1_k"]:.2f} K, '
              f'max error {v["max_abs_error_x1_k"]:.2f} K')
    print(f'wrote {out} and {png}')
    if worst > args.max_nrmse:
        print(f'fit_control_model: validation NRMSE {worst:.3f} exceeds --max-nrmse {args.max_nrmse}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
