"""
``sensitivity``: what the headline saving depends on.

The in-process closed loop (truth plant, oracle prediction) on one road with optimal, rule_based and
traditional control, once for the shipped settings and once per variation: the other electrical
variants, the generator's rating and the buffer's capacity scaled (variant files written into the
output directory, read by the plant and the controller alike), the controller's pump floor and the
coolant band. Per case the saving of optimal against rule_based and against traditional under the
physical and the paper ledger (both SOC-corrected), and the time each controller spent outside the
limits. Writes ``sensitivity.md`` (the table), ``sensitivity.json`` and ``sensitivity_tornado.png``.

:func:`run_sensitivity`, :func:`markdown_table` and :func:`tornado_figure` are the functions the
report can call.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys
import time

import yaml

CONTROLLERS = ('optimal', 'rule_based', 'traditional')
LEDGERS = {'physical': 'energy_from_engine_soc_corrected_kwh', 'paper': 'energy_from_engine_paper_soc_corrected_kwh'}


class SensitivityError(ValueError):
    """Bad input to the sensitivity study; the message names it."""


@dataclasses.dataclass(frozen=True)
class Case:
    """One variation: a label, its group (one bar of the tornado), controller settings and variant changes."""

    label: str
    group: str
    settings: tuple = ()            # ((flat setting name, value), ...)
    electrical: str | None = None   # variant name or file; None: the shipped one
    generator_scale: float = 1.0    # generator rating x this
    buffer_scale: float = 1.0       # buffer capacity x this


def default_cases(base_variant: str) -> list[Case]:
    """The shipped settings and one or two variations of each factor."""
    from aux_common.config import ELECTRICAL_VARIANTS
    cases = [Case('baseline', 'baseline')]
    cases += [Case(f'electrical {v}', 'electrical variant', electrical=v) for v in ELECTRICAL_VARIANTS
              if v != base_variant]
    cases += [Case(f'generator x{k:g}', 'generator rating', generator_scale=k) for k in (0.5, 1.5)]
    cases += [Case(f'buffer x{k:g}', 'buffer capacity', buffer_scale=k) for k in (0.5, 2.0)]
    cases += [Case(f'pump_min {k:g}', 'pump floor', settings=(('pump_min', k),)) for k in (0.1, 0.2)]
    cases += [Case('coolant 75-95 degC', 'coolant band', settings=(('coolant_min_degc', 75.0),)),
              Case('coolant 70-90 degC', 'coolant band', settings=(('coolant_max_degc', 90.0),))]
    return cases


def variant_file(base: str, case: Case, out_dir: pathlib.Path) -> str:
    """The case's electrical variant: the base variant, or a copy with the generator and buffer scaled."""
    from aux_common.config import DEFAULT_ELECTRICAL_VARIANT, electrical_variant_path, ELECTRICAL_VARIANTS
    name = case.electrical or base or DEFAULT_ELECTRICAL_VARIANT   # settings without a variant: the shipped one
    if case.generator_scale == 1.0 and case.buffer_scale == 1.0:
        return name
    src = electrical_variant_path(name) if name in ELECTRICAL_VARIANTS else pathlib.Path(name)
    data = yaml.safe_load(pathlib.Path(src).read_text())
    gen, buf = data['generator']['rated_power_w'], data['buffer']['capacity_j']
    gen['value'] = [float(w) * case.generator_scale for w in gen['value']]
    gen['source'] = f"{gen['source']} x {case.generator_scale:g} (sensitivity)"
    buf['value'] = float(buf['value']) * case.buffer_scale
    buf['source'] = f"{buf['source']} x {case.buffer_scale:g} (sensitivity)"
    data['name'] = f"{data['name']}_{case.label.replace(' ', '_')}"
    path = out_dir / 'variants' / f"{data['name']}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(path)


def savings(summaries: dict) -> dict:
    """Optimal's saving [%] against rule_based and traditional under both ledgers, and time outside the limits."""
    row = {}
    for ledger, key in LEDGERS.items():
        e = {c: float(summaries[c][key]) for c in CONTROLLERS}
        row[f'optimal_{ledger}_kwh'] = e['optimal']
        for ref in ('rule_based', 'traditional'):
            row[f'saving_vs_{ref}_{ledger}_pct'] = 100.0 * (e[ref] - e['optimal']) / e[ref]
    for c in CONTROLLERS:
        row[f'{c}_outside_s'] = float(summaries[c]['constraint_violation_s'])
    return row


def run_case(road, case: Case, settings, out_dir: pathlib.Path) -> dict:
    """The three controllers on the road for one case: {controller: summary}."""
    from aux_bringup.closed_loop import run_closed_loop
    s = settings.replace(**dict(case.settings)) if case.settings else settings
    electrical = variant_file(settings.problem.electrical, case, out_dir)
    return {c: run_closed_loop(road, c, s, plant='truth', electrical=electrical, record=False)['summary']
            for c in CONTROLLERS}


def run_sensitivity(road, settings, cases: list[Case], out_dir, progress=None) -> list[dict]:
    """Every case on the road; one row per case (label, group and :func:`savings`)."""
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for i, case in enumerate(cases):
        t0 = time.perf_counter()
        row = {'label': case.label, 'group': case.group, **savings(run_case(road, case, settings, out_dir))}
        rows.append(row)
        if progress is not None:
            progress(f'sensitivity: {i + 1}/{len(cases)} {case.label}: saving vs rule_based '
                     f"{row['saving_vs_rule_based_physical_pct']:.1f} % (physical), "
                     f'{time.perf_counter() - t0:.0f} s')
    return rows


def markdown_table(rows: list[dict]) -> str:
    """The rows as a Markdown table (savings in %, energies in kWh, time outside the limits in s)."""
    head = ('| case | optimal kWh (physical) | vs rule_based physical | vs traditional physical | '
            'vs rule_based paper | vs traditional paper | outside limits s (opt / rb / trad) |')
    lines = [head, '|' + '---|' * 7]
    for r in rows:
        lines.append(f"| {r['label']} | {r['optimal_physical_kwh']:.3f} "
                     f"| {r['saving_vs_rule_based_physical_pct']:.1f} % "
                     f"| {r['saving_vs_traditional_physical_pct']:.1f} % | {r['saving_vs_rule_based_paper_pct']:.1f} % "
                     f"| {r['saving_vs_traditional_paper_pct']:.1f} % | {r['optimal_outside_s']:.0f} / "
                     f"{r['rule_based_outside_s']:.0f} / {r['traditional_outside_s']:.0f} |")
    return '\n'.join(lines) + '\n'


def tornado_figure(rows: list[dict], path, key: str = 'saving_vs_rule_based_physical_pct') -> None:
    """A tornado plot: per factor the range of ``key`` over its cases around the baseline."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    base = next(r[key] for r in rows if r['group'] == 'baseline')
    groups: dict[str, list[float]] = {}
    for r in rows:
        if r['group'] != 'baseline':
            groups.setdefault(r['group'], []).append(r[key])
    order = sorted(groups, key=lambda g: max(abs(v - base) for v in groups[g]))
    fig, ax = plt.subplots(figsize=(7, 0.6 * len(order) + 1.5))
    for i, g in enumerate(order):
        lo, hi = min(groups[g] + [base]), max(groups[g] + [base])
        ax.barh(i, hi - lo, left=lo, color='tab:blue')
    ax.axvline(base, color='k', lw=1)
    ax.set_yticks(range(len(order)), order)
    ax.set_xlabel(f'{key.replace("_", " ")} [%] (line: baseline {base:.1f} %)')
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def build_parser() -> argparse.ArgumentParser:
    from aux_common.cli import parser
    ap = parser('aux_bringup', 'sensitivity', __doc__)
    ap.add_argument('--bag', required=True, help='road bag directory')
    ap.add_argument('--output', required=True, help='output directory (table, JSON, tornado PNG, variant files)')
    ap.add_argument('--config', default=None, help='controller settings YAML (default: the shipped one)')
    ap.add_argument('--start-s', type=float, default=0.0, help='first second of the road to run')
    ap.add_argument('--end-s', type=float, default=None, help='last second of the road to run (default: its end)')
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    from aux_bringup.closed_loop import read_road, RouteError
    from aux_controller.factory import load_settings
    from aux_controller.settings import SettingsError
    try:
        road = read_road(args.bag)
        if not 0 <= args.start_s < (args.end_s if args.end_s is not None else len(road)) <= len(road):
            raise SensitivityError(f'--start-s {args.start_s} / --end-s {args.end_s}: need 0 <= start < end <= '
                                   f'{len(road)} s (the road)')
        if args.start_s > 0 or args.end_s is not None:
            road = road.slice(int(args.start_s), int(args.end_s if args.end_s is not None else len(road)))
        settings = load_settings(args.config)
        out = pathlib.Path(args.output)
        rows = run_sensitivity(road, settings, default_cases(settings.problem.electrical), out,
                               progress=lambda m: print(m, file=sys.stderr, flush=True))
    except (RouteError, SensitivityError, SettingsError, ValueError, OSError) as exc:
        print(f'sensitivity: error: {exc}', file=sys.stderr)
        return 2
    (out / 'sensitivity.md').write_text(markdown_table(rows))
    (out / 'sensitivity.json').write_text(json.dumps(rows, indent=2))
    tornado_figure(rows, out / 'sensitivity_tornado.png')
    print(markdown_table(rows))
    return 0


if __name__ == '__main__':
    sys.exit(main())
