"""
`ros2 run aux_bringup report --results DIR...`: Markdown summary and Figure 14-15 style plots from results bags.

Each DIR is a results bag, or a folder whose sub-folders are results bags (as `run_graph --output`
writes them). Per controller: the headline energy, taken from the engine for pump, fan and generator
while fuel is injected (corrected for the buffer's charge at the end, as run_route's summaries, when
every run's stored inputs name its buffer and generator) plus the engine's extra friction while the
coolant is below its warm temperature (when every run has it; else the table says why and leaves it
out), its fuel, the saving against `traditional` and `rule_based` on it, the energy without the
friction and the friction beside it, coolant temperature and state-of-charge ranges, constraint-violation and fallback
time, solve times. Plots: temperature, pump and fan, state of charge, generator with the delta bar,
accumulated energy from the engine, each controller against `traditional`, in the layout of the
paper's Figures 14 and 15, against the distance along the route under the road's altitude. A note
says how long each run was outside the coolant and SOC limits and why. With ``--sensitivity DIR``
(a ``sensitivity --output`` directory) the report adds what the saving depends on: the sensitivity
table and its tornado plot.
"""
from __future__ import annotations

import json
import pathlib
import sys

import numpy as np

from aux_bringup.results import (controller_name, HEADLINE, limits_note, load_results, software_version,
                                 stored_run_inputs, summary_from_results)
from aux_common.summary import fuel_l_for_engine_energy


def find_bags(paths):
    bags = []
    for p in map(pathlib.Path, paths):
        if (p / 'metadata.yaml').is_file():
            bags.append(p)
        elif p.is_dir():
            bags += sorted(q for q in p.iterdir() if (q / 'metadata.yaml').is_file())
        else:
            raise ValueError(f'{p}: neither a results bag nor a folder of results bags')
    if not bags:
        raise ValueError(f'no results bags found in {", ".join(map(str, paths))}')
    return bags


def _fmt(x, digits=2):
    return '-' if x is None else f'{x:.{digits}f}'


TABLE_HEADER = ('run', 'energy from engine [kWh]', 'fuel for that energy [l]', 'saving vs traditional [%]',
                'saving vs rule_based [%]',
                'pump, fan, generator alone, SOC-corrected [kWh]', 'cold-running friction [kWh] / below [s]',
                'coolant [degC]', 'SOC [-]', 'outside limits [s]', 'fallback [s]', 'solve median / p99 [ms]')


CORRECTED = 'energy_from_engine_soc_corrected_kwh'
ENERGY_LABELS = {HEADLINE: 'energy from engine with cold running, SOC-corrected [kWh]',
                 CORRECTED: 'energy from engine, SOC-corrected [kWh]', 'energy_from_engine_kwh': TABLE_HEADER[1]}


def energy_key(rows) -> str:
    """
    The energy the table compares: the headline when every run has it, else the next figure every run has.

    The headline (``energy_headline_kwh``) is the SOC-corrected energy plus the engine's extra friction below its
    warm temperature (doc/truck.md 17). Without it for every run, the energy corrected for the buffer's charge at
    the end: a run that ends with more charge than it started with has bought it with engine energy; uncorrected,
    that charge would count against it, and a run that empties the buffer would look cheaper than it is.
    """
    for key in (HEADLINE, CORRECTED):
        if rows and all(r.get(key) is not None for r in rows):
            return key
    return 'energy_from_engine_kwh'


def table_header(rows) -> tuple[str, ...]:
    """TABLE_HEADER, its energy column named for the energy it holds."""
    return (TABLE_HEADER[0], ENERGY_LABELS[energy_key(rows)]) + TABLE_HEADER[2:]


def _saving(e, ref):
    return None if not ref else 100.0 * (1.0 - e / ref)


def savings(rows, key) -> list[tuple[str, float | None, float | None]]:
    """(run, saving vs traditional, saving vs rule_based) [%] of every run on the energy ``key``."""
    by = {r['controller']: r for r in rows}
    refs = [by.get(c, {}).get(key) for c in ('traditional', 'rule_based')]
    return [(r['run'], *(None if r.get(key) is None else _saving(r[key], ref) for ref in refs)) for r in rows]


def table_rows(rows) -> list[tuple[str, ...]]:
    """The cells of the summary table, one tuple per run (savings against traditional and rule_based)."""
    key = energy_key(rows)
    out = []
    for r, (_, vs_t, vs_r) in zip(rows, savings(rows, key)):
        st = r['solve_time_ms']
        cold = r.get('cold_running')
        # the fuel of the energy the row compares (fuel_l is that of the raw energy, at the same marginal efficiency)
        fuel = fuel_l_for_engine_energy(r[key] * 3.6e6)
        out.append((r['run'], f'{r[key]:.3f}', f'{fuel:.2f}', _fmt(vs_t, 1), _fmt(vs_r, 1),
                    _fmt(r.get(CORRECTED), 3),
                    f"{cold['extra_friction_kwh']:.3f} / {cold['time_below_reference_s']:.0f}" if cold else '-',
                    f"{r['coolant_temp_c']['min']:.1f}-{r['coolant_temp_c']['max']:.1f}",
                    f"{r['soc']['min']:.2f}-{r['soc']['max']:.2f}", f"{r['constraint_violation_s']:.0f}",
                    f"{r['fallback_s']:.0f}", f"{_fmt(st['median'], 1)} / {_fmt(st['p99'], 1)}"))
    return out


def _savings_text(rows, key) -> str:
    """The savings on ``key`` of each run but traditional against the other references, as one clause."""
    parts = []
    for r, (run, vs_t, vs_r) in zip(rows, savings(rows, key)):
        cells = [f'{v:.1f} % vs {ref}' for v, ref in ((vs_t, 'traditional'), (vs_r, 'rule_based'))
                 if v is not None and r['controller'] not in ('traditional', ref)]
        if cells:
            parts.append(f"{run} {', '.join(cells)}")
    return '; '.join(parts)


def cold_running_note(rows) -> str:
    """
    A paragraph under the table: which energy the savings use, and the savings on the other figures.

    On the headline: the savings without the cold-running friction and under the paper's ledger. When a run lacks
    the headline: which runs and why, so that the whole table uses the next figure, and the energy with the
    friction of the runs that have it (doc/truck.md, section 17).
    """
    cold = [r for r in rows if r.get('cold_running')]
    key = energy_key(rows)
    paper = 'energy_from_engine_paper_soc_corrected_kwh'
    if key == HEADLINE:
        ref = cold[0]['cold_running']['reference_degc']
        text = ('\nThe energy column and both savings are the headline: the energy from the engine for pump, fan '
                "and generator, SOC-corrected, physical ledger, plus the engine's extra friction while the coolant is "
                f'below {ref:g} degC (the warm engine of the fuel map; estimated, doc/truck.md section 17).')
        without = _savings_text(rows, CORRECTED)
        if without:
            text += f' Without the cold-running friction: {without}.'
        if all(r.get(paper) is not None for r in rows) and _savings_text(rows, paper):
            text += f" Under the paper's ledger (no cold-running term): {_savings_text(rows, paper)}."
        return text + '\n'
    lacking = [r['run'] + (' (no cold-running figure: a results bag without engine speeds)' if not r.get('cold_running')
                           else ' (no SOC correction: a bag without its run inputs, or the control model as the plant)')
               for r in rows if r.get(HEADLINE) is None]
    text = ("\nThe energy column and the savings do not count the engine's extra friction below its warm temperature "
            '(doc/truck.md section 17), the headline figure, because ' + ', '.join(lacking)
            + (' lack' if len(lacking) > 1 else ' lacks') + ' it; the whole table uses the figure every run has.')
    if cold:
        parts = [f"{r['run']} {r[key] + r['cold_running']['extra_friction_kwh']:.3f} kWh" for r in cold]
        text += ' With it: ' + ', '.join(parts) + '.'
    return text + '\n'


def markdown_table(rows) -> str:
    """The summary table as Markdown, its columns padded so that it also reads as plain text."""
    cells = [table_header(rows)] + table_rows(rows)
    width = [max(len(c[i]) for c in cells) for i in range(len(cells[0]))]

    def line(c):
        return '| ' + ' | '.join(v.ljust(w) for v, w in zip(c, width)) + ' |'
    rule = '|' + '|'.join('-' * (w + 2) for w in width) + '|'
    return '\n'.join([line(cells[0]), rule] + [line(c) for c in cells[1:]])


def _distance_km(res) -> np.ndarray:
    """The plant states' distance along the route [km] (time in hours when the bag has no vehicle states)."""
    p, v = res['plant'], res['vehicle']
    t = np.asarray(p['t_s'], dtype=float)
    if len(v['t_s']) > 1:
        return np.interp(t, v['t_s'], v['distance_m']) / 1e3
    return (t - t[0]) / 3600.0


def _limit(ax, value, text):
    ax.axhline(value, color='tab:red', ls='--', lw=0.8)
    ax.annotate(text, xy=(1.0, value), xycoords=('axes fraction', 'data'), xytext=(3, 0), textcoords='offset points',
                va='center', ha='left', fontsize=7, color='tab:red')


def plot_comparison(res, ref, title, path, temp_limits_degc=(70.0, 95.0), soc_limits=(0.2, 0.9)):
    """comparison_figure written to path (PNG)."""
    import matplotlib.pyplot as plt
    fig = comparison_figure(res, ref, title, temp_limits_degc, soc_limits)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def comparison_figure(res, ref, title, temp_limits_degc=(70.0, 95.0), soc_limits=(0.2, 0.9)):
    """
    Figure 14/15 layout against the distance along the route: res (thick) against ref (thin black).

    Both load_results dicts (ref may be None). Panels: road altitude, coolant temperature with its
    limits, pump and fan speed, state of charge with its limits, generator power with the fuel flag
    delta, energy taken from the engine. Legends sit right of the panels, off the data.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(6, 1, figsize=(11, 13), sharex=True,
                           gridspec_kw={'height_ratios': [0.7, 1, 1, 1, 1, 1]})
    p, e, v = res['plant'], res['external'], res['vehicle']
    x = _distance_km(res)
    by_distance = len(v['t_s']) > 1
    xr = _distance_km(ref) if ref is not None else None
    rp = ref['plant'] if ref is not None else None
    thin = {'lw': 0.8, 'color': 'k'}

    def legend(a):
        a.legend(loc='upper left', bbox_to_anchor=(1.12, 1.0), fontsize=7, frameon=False)

    if by_distance:
        ax[0].plot(np.asarray(v['distance_m']) / 1e3, v['altitude_m'], color='tab:brown', lw=1.0, label='road')
        ax[0].set_ylabel('altitude [m]')
        legend(ax[0])
    ax[1].plot(x, p['coolant_temp_degc'], lw=2.0, label=res['name'])
    if ref is not None:
        ax[1].plot(xr, rp['coolant_temp_degc'], **thin, label=ref['name'])
    _limit(ax[1], temp_limits_degc[0], f'min {temp_limits_degc[0]:g} degC')
    _limit(ax[1], temp_limits_degc[1], f'max {temp_limits_degc[1]:g} degC')
    ax[1].set_ylabel('coolant [degC]')
    legend(ax[1])
    every = max(1, len(x) // 40)
    ax[2].plot(x, p['pump_speed'], lw=2.0, label=f'pump ({res["name"]})')
    ax[2].plot(x, p['fan_speed'], lw=2.0, marker='*', markevery=every, label=f'fan ({res["name"]})')
    if ref is not None:
        ax[2].plot(xr, rp['pump_speed'], **thin, label=f'pump ({ref["name"]})')
        ax[2].plot(xr, rp['fan_speed'], **thin, marker='*', markevery=max(1, len(xr) // 40),
                   label=f'fan ({ref["name"]})')
    ax[2].set_ylabel('speed [-]')
    legend(ax[2])
    ax[3].plot(x, p['soc'], lw=2.0, label=res['name'])
    if ref is not None:
        ax[3].plot(xr, rp['soc'], **thin, label=ref['name'])
    _limit(ax[3], soc_limits[0], f'min {soc_limits[0]:g}')
    _limit(ax[3], soc_limits[1], f'max {soc_limits[1]:g}')
    ax[3].set_ylabel('SOC [-]')
    legend(ax[3])
    gen_kw = np.asarray(p['generator_power_w'], dtype=float) / 1e3
    ax[4].plot(x, gen_kw, lw=2.0, label=res['name'])
    if ref is not None:
        ax[4].plot(xr, np.asarray(rp['generator_power_w'], dtype=float) / 1e3, **thin, label=ref['name'])
    if len(e['t_s']):
        xe = (np.interp(e['t_s'], v['t_s'], v['distance_m']) / 1e3 if by_distance
              else (np.asarray(e['t_s']) - p['t_s'][0]) / 3600.0)
        delta = np.asarray(e['fuel_injected'], dtype=bool)
        ymin = -0.08 * max(1.0, float(np.nanmax(np.concatenate([gen_kw, [1.0]]))))
        ax[4].fill_between(xe, ymin, 0.0, where=delta, step='post', color='tab:red', alpha=0.6, lw=0,
                           label='delta = 1 (fuel injected)')
    ax[4].set_ylabel('generator [kW]')
    legend(ax[4])
    ax[5].plot(x, np.asarray(p['energy_from_engine_j']) / 3.6e6, lw=2.0, label=res['name'])
    if ref is not None:
        ax[5].plot(xr, np.asarray(rp['energy_from_engine_j']) / 3.6e6, **thin, label=ref['name'])
    ax[5].set_ylabel('energy from engine\n(paper ledger) [kWh]')
    ax[5].set_xlabel('distance along the route [km]' if by_distance else 'time [h]')
    legend(ax[5])
    fig.suptitle(title)
    fig.tight_layout()
    return fig


SOLVING = ('optimal', 'clairvoyant')     # the kinds the solver settings apply to


def _route_line(rows) -> str:
    """The route, its length and duration, the settings and the software versions, as Markdown lines."""
    inputs = next((r['inputs'] for r in rows if r['inputs'].get('route')), rows[0]['inputs'])
    route = inputs.get('route', 'unknown route')
    length = inputs.get('route_length_km', rows[0]['distance_km'])
    lines = [f"Route **{route}**: {length:.1f} km, {rows[0]['duration_s'] / 3600.0:.2f} h."]
    for r in rows:
        i, st = r['inputs'], r['inputs'].get('settings') or {}
        keys = [f'{k} {st[k]}' for k in ('solver', 'horizon_s', 'control_horizon_s', 'time_budget_s', 'electrical')
                if k in st]
        lines.append(f"- {r['run']}: controller {r['controller']}"
                     + (f", predictor {i['predictor']}" if i.get('predictor') else '')
                     + (f", {i['mode']}" if i.get('mode') else '')
                     + (f"; settings: {', '.join(keys)}" if keys and r['controller'] in SOLVING else '')
                     + f"; software {i.get('software_version', 'unknown')}")
    lines.append(f'- report: software {software_version()}')
    return '\n'.join(lines)


def sensitivity_section(source, output_dir: pathlib.Path) -> tuple[str, pathlib.Path]:
    """
    The report's sensitivity section from a ``sensitivity --output`` directory (or its JSON).

    Its Markdown (what was run, the table, the marks of cases outside the limits) and the tornado
    plot, drawn again from the rows into ``output_dir``. Bad input: a ValueError with one line.
    """
    from aux_bringup.sensitivity import (describe, headline_note, load_result, markdown_table as sensitivity_table,
                                         tornado_figure)
    doc = load_result(source)
    fig = output_dir / 'sensitivity_tornado.png'
    tornado_figure(doc['rows'], fig)
    outside = [r['label'] for r in doc['rows'] if r['status'] == 'ok' and r['outside']]
    marks = ('Cases where a controller left the limits (a saving against it is not like-for-like): '
             + ', '.join(outside) + '.' if outside else 'Every controller stayed inside the limits in every case.')
    text = ('\n## What the saving depends on (sensitivity)\n\n' + describe(doc) + '\n\n'
            + sensitivity_table(doc['rows']) + '\n' + headline_note(doc['rows']) + '\n' + marks + '\n')
    return text, fig


def build_report(paths, output_dir, sensitivity=None) -> tuple[str, list[pathlib.Path]]:
    """
    summary.md, summary.json (one row per run, with its inputs and limits note) and one PNG per controller.

    ``sensitivity``: a ``sensitivity --output`` directory; its table and tornado plot are added.
    """
    output_dir = pathlib.Path(output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    # the sensitivity result first: a bad one ends the report before the bags are read
    section, tornado = sensitivity_section(sensitivity, output_dir) if sensitivity is not None else ('', None)
    rows, loaded = [], {}
    for bag in find_bags(paths):
        res = load_results(bag)
        res['name'] = bag.name
        row = summary_from_results(bag, inputs=stored_run_inputs(bag), res=res)
        row['controller'] = controller_name(res, bag)
        row['run'] = bag.name
        row['limits_note'] = limits_note(res, row, row['controller'])
        row['inputs'].setdefault('software_version', 'unknown (bag without run inputs)')
        row['report_software_version'] = software_version()
        rows.append(row)
        loaded[bag.name] = res
    ref = next((loaded[r['run']] for r in rows if r['controller'] == 'traditional'), None)
    route = next((r['inputs']['route'] for r in rows if r['inputs'].get('route')), None)
    figures = []
    for r in rows:
        if r['controller'] == 'traditional' and len(rows) > 1:
            continue
        fig = output_dir / f'{r["run"]}.png'
        lim = r['limits']
        title = (f'{route}: ' if route else '') + r['run'] + (' against traditional' if ref is not None else '')
        plot_comparison(loaded[r['run']], ref if ref is not loaded[r['run']] else None, title, fig,
                        (lim['coolant_min_degc'], lim['coolant_max_degc']), (lim['soc_min'], lim['soc_max']))
        figures.append(fig)
    notes = [r['limits_note'] for r in rows if r['limits_note']]
    text = (f'# Results: {route or "unknown route"}\n\n' + _route_line(rows) + '\n\n' + markdown_table(rows) + '\n'
            + cold_running_note(rows)
            + ('\n## Time outside the limits\n\n' + '\n\n'.join(notes) + '\n' if notes else ''))
    if tornado is not None:
        text += section
        figures.append(tornado)
    (output_dir / 'summary.md').write_text(text + '\n' + '\n'.join(f'![{f.stem}]({f.name})' for f in figures) + '\n')
    (output_dir / 'summary.json').write_text(json.dumps(rows, indent=2))
    return text, figures


def main(argv=None):
    from aux_common.cli import parser as cli_parser
    parser = cli_parser('aux_bringup', 'report', __doc__)
    parser.add_argument('--results', nargs='+', required=True, help='results bags or folders of them')
    parser.add_argument('--output', default=None,
                        help='where summary.md, summary.json and the PNGs go (default: the first --results folder)')
    parser.add_argument('--sensitivity', default=None, metavar='DIR',
                        help='add the table and tornado plot of a `sensitivity --output DIR` result (default: none)')
    args = parser.parse_args(argv)
    out = args.output or (args.results[0] if pathlib.Path(args.results[0]).is_dir() else '.')
    try:
        text, figures = build_report(args.results, out, sensitivity=args.sensitivity)
    except ValueError as exc:
        print(f'report: {exc}', file=sys.stderr)
        return 2
    print(text)
    print(f'summary: {pathlib.Path(out) / "summary.md"}, {pathlib.Path(out) / "summary.json"}')
    print('plots:   ' + ', '.join(map(str, figures)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
