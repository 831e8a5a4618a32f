"""
Every bundled road bag under optimal, rule_based and traditional (doc/controller.md 11, "Every bundled route").

Runs what is missing, one ``run_route`` at a time (``nice -n 10``; optimal with ``--time-budget-s``), each to
``DIR/<electrical>/<route>_<controller>.json``, then tabulates every summary JSON found under DIR. With
``--from-json`` it only tabulates. Savings compare SOC-corrected energies: (optimal - reference) / reference, on
the headline (``energy_headline_kwh``: the physical ledger with the cold-running friction; '-' for a summary written
before it), under the physical ledger, the paper's ledger and the physical ledger with the cold-running friction.

    nice -n 10 python bench/bundled_routes.py --dir results/bundled [--electrical 48v_bsg_li_ion 24v_lundell_lfp]
    python bench/bundled_routes.py --from-json results/bundled [--json table.json]
"""
from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys

ROUTES = ('vecto_regional_delivery', 'vecto_urban_delivery', 'vecto339_long_haul', 'vecto_long_haul',
          'sodertalje_norrkoping', 'koblenz_trier', 'sodertalje_gothenburg')   # shortest first
CONTROLLERS = ('optimal', 'rule_based', 'traditional')
REFERENCES = ('rule_based', 'traditional')
LEDGERS = {'headline': ('energy_headline_kwh',),
           'physical': ('energy_from_engine_soc_corrected_kwh',),
           'paper': ('energy_from_engine_paper_soc_corrected_kwh',),
           'cold': ('cold_running', 'energy_soc_corrected_kwh')}


def _get(summary: dict, path: tuple):
    value = summary
    for name in path:
        value = value.get(name) if isinstance(value, dict) else None
    return None if value is None else float(value)


def run_figures(summary: dict) -> dict:
    """The figures of one run_route summary the tables show (None where the summary has no such figure)."""
    if not isinstance(summary, dict):
        raise ValueError('summary: not a JSON object (not a run_route --json summary)')
    inputs = summary.get('inputs') or {}
    missing = [k for k in ('route', 'controller') if not inputs.get(k)]
    if missing:
        raise ValueError(f'summary: inputs lack {", ".join(missing)} (not a run_route --json summary)')
    side = summary.get('coolant_side') or {}
    side = side if side.get('known') else {}
    el = summary.get('electrical') or {}
    return {
        'route': inputs['route'], 'controller': inputs['controller'],
        'electrical': inputs.get('electrical') or el.get('variant') or '',
        **{f'{ledger}_kwh': _get(summary, path) for ledger, path in LEDGERS.items()},
        'cold_friction_kwh': _get(summary, ('cold_running', 'extra_friction_kwh')),
        'outside_s': float(summary['constraint_violation_s']),
        'outside_by_limit_s': {k: float(v) for k, v in (summary.get('time_outside_s') or {}).items() if v > 0},
        'coolant_degc': (_get(summary, ('coolant_temp_c', 'min')), _get(summary, ('coolant_temp_c', 'max'))),
        'soc_min': _get(summary, ('soc', 'min')), 'soc_end': _get(summary, ('soc_end',)),
        'rise_max_k': _get(side, ('rise_k', 'max')), 'rise_limit_k': _get(side, ('rise_limit_k',)),
        'rise_above_s': _get(side, ('time_above_rise_limit_s',)),
        'flow_min_kg_per_s': _get(side, ('flow_kg_per_s', 'min')),
        'flow_below_s': _get(side, ('time_below_flow_floor_s',)),
        'retarder_refused_low_flow_kwh': _get(side, ('retarder_energy_refused_low_flow_kwh',)),
        'generator_max_kw': _kw(_get(el, ('generator_power_w', 'max'))),
        'generator_rating_kw': _kw(_get(el, ('generator_max_power_w',))),
        'generator_at_rating_s': _get(el, ('generator_at_rating_s',)),
        'generator_overridden_s': _get(el, ('generator_overridden_s',)),
        'buffer_kw': (_kw(_get(el, ('buffer_power_w', 'min'))), _kw(_get(el, ('buffer_power_w', 'max')))),
        'buffer_limits_kw': (_kw(_get(el, ('buffer_power_w', 'discharge_limit'))),
                             _kw(_get(el, ('buffer_power_w', 'charge_limit')))),
        'buffer_at_limit_s': _get(el, ('buffer_at_power_limit_s',)),
        'unserved_kwh': _get(el, ('unserved_energy_kwh',)),
        'fallback_s': _get(summary, ('fallback_s',)),
    }


def _kw(w):
    return None if w is None else w / 1e3


def savings(rows: list[dict]) -> list[dict]:
    """
    Per electrical variant and route: optimal against each reference, in percent of the reference, per ledger.

    None where a run or a ledger's figure is missing. Rows as run_figures gives them; a route and controller
    twice for one variant is an error.
    """
    runs = {}
    for r in rows:
        key = (r['electrical'], r['route'], r['controller'])
        if key in runs:
            files = ' and '.join(x['file'] for x in (runs[key], r) if x.get('file'))
            raise ValueError(f'runs: {key[1]} {key[2]} ({key[0]}) twice' + (f': {files}' if files else ''))
        runs[key] = r
    out = []
    for el, route in sorted({(k[0], k[1]) for k in runs}, key=lambda k: (k[0], _order(k[1]))):
        opt = runs.get((el, route, 'optimal'))
        entry = {'electrical': el, 'route': route}
        for ref_name in REFERENCES:
            ref = runs.get((el, route, ref_name))
            for ledger in LEDGERS:
                a = opt and opt[f'{ledger}_kwh']
                b = ref and ref[f'{ledger}_kwh']
                entry[f'{ledger}_vs_{ref_name}_percent'] = (None if a is None or b is None or b == 0
                                                            else 100.0 * (a - b) / b)
        out.append(entry)
    return out


def _order(route: str) -> int:
    return ROUTES.index(route) if route in ROUTES else len(ROUTES)


def _f(value, fmt='.3f'):
    return '-' if value is None else format(value, fmt)


def _pct(value):
    return '-' if value is None else f'{value:+.1f} %'


def markdown(rows: list[dict]) -> str:
    """The energy table, the savings table and the operating-point table (markdown), per electrical variant."""
    order = {c: i for i, c in enumerate(CONTROLLERS)}
    rows = sorted(rows, key=lambda r: (r['electrical'], _order(r['route']), order.get(r['controller'], 9)))
    lines = []
    for el in sorted({r['electrical'] for r in rows}):
        these = [r for r in rows if r['electrical'] == el]
        lines += [f'{el}: SOC-corrected energy from the engine [kWh]', '',
                  '| route | controller | headline | physical | paper | physical with cold running | cold friction | '
                  'outside |',
                  '|---|---|---|---|---|---|---|---|']
        for r in these:
            by = ', '.join(f'{k} {v:.0f} s' for k, v in r['outside_by_limit_s'].items())
            lines.append(f"| {r['route']} | {r['controller']} | {_f(r['headline_kwh'])} | {_f(r['physical_kwh'])} | "
                         f"{_f(r['paper_kwh'])} | {_f(r['cold_kwh'])} | {_f(r['cold_friction_kwh'])} | "
                         f"{r['outside_s']:.0f} s{' (' + by + ')' if by else ''} |")
        lines += ['', f'{el}: optimal against rule_based and traditional '
                  '(headline / physical / paper / with cold running)', '',
                  '| route | vs rule_based | vs traditional |', '|---|---|---|']
        for s in savings(these):
            cells = [' / '.join(_pct(s[f'{ledger}_vs_{ref}_percent']) for ledger in LEDGERS) for ref in REFERENCES]
            lines.append(f"| {s['route']} | {cells[0]} | {cells[1]} |")
        lines += ['', f'{el}: operating points', '',
                  '| route, controller | coolant [degC] | SOC min / end | rise max [K], s above | '
                  'flow min [kg/s], s below | retarder refused low flow [kWh] | generator max / rating [kW], '
                  's at rating | buffer min / max [kW] (limits) | fallback [s] |',
                  '|---|---|---|---|---|---|---|---|---|']
        for r in these:
            lo, hi = r['coolant_degc']
            lines.append(
                f"| {r['route']}, {r['controller']} | {_f(lo, '.1f')}-{_f(hi, '.1f')} | {_f(r['soc_min'])} / "
                f"{_f(r['soc_end'])} | {_f(r['rise_max_k'], '.2f')}, {_f(r['rise_above_s'], '.0f')} | "
                f"{_f(r['flow_min_kg_per_s'], '.2f')}, {_f(r['flow_below_s'], '.0f')} | "
                f"{_f(r['retarder_refused_low_flow_kwh'], '.2f')} | {_f(r['generator_max_kw'], '.2f')} / "
                f"{_f(r['generator_rating_kw'], '.1f')}, {_f(r['generator_at_rating_s'], '.0f')} | "
                f"{_f(r['buffer_kw'][0], '.1f')} / {_f(r['buffer_kw'][1], '+.1f')} "
                f"({_f(r['buffer_limits_kw'][0], '.1f')} / {_f(r['buffer_limits_kw'][1], '+.1f')}) | "
                f"{_f(r['fallback_s'], '.0f')} |")
        lines.append('')
    return '\n'.join(lines)


def read_summaries(folder) -> list[dict]:
    """run_figures of every summary JSON under folder (recursively)."""
    folder = pathlib.Path(folder)
    if not folder.is_dir():
        raise ValueError(f'--from-json {folder}: not a directory')
    rows = []
    for path in sorted(folder.rglob('*.json')):
        try:
            rows.append({**run_figures(json.loads(path.read_text())), 'file': str(path)})
        except (json.JSONDecodeError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(f'{path}: {exc}'.splitlines()[0]) from None
    if not rows:
        raise ValueError(f'--from-json {folder}: no summary JSON files')
    return rows


def run_missing(folder, routes, electricals, bags, budget_s: float) -> None:
    """Each missing run, one at a time, as ``nice -n 10 ros2 run aux_bringup run_route ...``."""
    for el in electricals:
        for route in routes:
            for controller in CONTROLLERS:
                out = pathlib.Path(folder) / el / f'{route}_{controller}.json'
                if out.exists():
                    continue
                out.parent.mkdir(parents=True, exist_ok=True)
                cmd = ['nice', '-n', '10', 'ros2', 'run', 'aux_bringup', 'run_route', '--bag', f'{bags}/{route}',
                       '--controller', controller, '--electrical', el, '--json', f'{out}.part', '--no-figure',
                       '--no-progress'] + (['--time-budget-s', str(budget_s)] if controller == 'optimal' else [])
                print(' '.join(cmd), file=sys.stderr, flush=True)
                subprocess.run(cmd, check=True)
                pathlib.Path(f'{out}.part').rename(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument('--dir', help='run what is missing into this folder, then tabulate it')
    where.add_argument('--from-json', help='only tabulate the run_route summary JSON files under this folder')
    parser.add_argument('--routes', nargs='+', default=list(ROUTES), choices=ROUTES)
    parser.add_argument('--electrical', nargs='+', default=['48v_bsg_li_ion'])
    parser.add_argument('--bags', default='bags', help='folder of the road bags (default: bags)')
    parser.add_argument('--time-budget-s', type=float, default=60.0, help='per solve for optimal (default 60 s)')
    parser.add_argument('--json', help='also write the rows and the savings as JSON to this file')
    args = parser.parse_args(argv)
    if args.time_budget_s <= 0:
        parser.error(f'--time-budget-s {args.time_budget_s}: must be > 0')
    try:
        if args.dir:
            run_missing(args.dir, args.routes, args.electrical, args.bags, args.time_budget_s)
        rows = read_summaries(args.dir or args.from_json)
        table = markdown(rows)
    except subprocess.CalledProcessError as exc:
        print(f'bundled_routes: run_route failed (exit {exc.returncode}): {" ".join(exc.cmd)}', file=sys.stderr)
        return 1
    except ValueError as exc:
        print(f'bundled_routes: {exc}', file=sys.stderr)
        return 2
    print(table)
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps({'runs': rows, 'savings': savings(rows)}, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
