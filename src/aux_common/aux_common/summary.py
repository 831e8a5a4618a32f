"""
One summary of a closed-loop run, shared by the in-process `run_route` and the graph's `run_graph`.
So both report the same figures computed the same way.
"""
from __future__ import annotations

import numpy as np

LHV_J_PER_KG = 42.7e6          # [J/kg] diesel lower heating value (VECTO FuelTypes.csv, doc/sources.md)
DIESEL_DENSITY_KG_PER_L = 0.833  # [kg/l] diesel, within 0.832-0.836 (estimate, doc/sources.md)
# Marginal (Willans-line) efficiency of the engine: slope of the VECTO generic 40 t truck's fuel map
# (40t_Long_Haul_Truck.vmap) over torque at 1000-1200 rpm, 300-2000 N m, gives 0.474-0.478 (fitted,
# doc/sources.md).
ENGINE_MARGINAL_EFFICIENCY = 0.475

SUMMARY_FIELDS = ('duration_s', 'distance_km', 'ledger', 'energy_from_engine_kwh', 'fuel_l',
                  'energy_from_engine_paper_kwh', 'fuel_paper_l', 'coolant_temp_c', 'soc',
                  'constraint_violation_s', 'fallback_s', 'solve_time_ms')


def fuel_l_for_engine_energy(energy_j: float) -> float:
    """Fuel [l] the engine burns to deliver energy_j more at the crankshaft (marginal efficiency)."""
    return float(energy_j) / (ENGINE_MARGINAL_EFFICIENCY * LHV_J_PER_KG) / DIESEL_DENSITY_KG_PER_L


def energy_ledgers(time_s, aux_power_w, fuel_injected, braking_power_w) -> dict:
    """
    The auxiliaries' engine energy [J] under both ledgers, from per-step powers (held over each step).

    * ``paper``: free whenever no fuel is injected (the paper's delta = 0): sum of aux power x dt over
      the steps with fuel injected;
    * ``physical``: free only up to the braking power (retarder + service brakes) the vehicle would
      otherwise dissipate; the rest while no fuel is injected (load beyond the braking, any load
      while coasting on drag without braking) slows the truck and is paid later by the engine, so it
      counts like energy delivered while fuel is injected (at the same marginal efficiency).

    Returns paper_j, physical_j, free_paper_j (aux energy while no fuel is injected), free_physical_j
    (the part of it covered by braking) and coasting_paid_j (free_paper_j - free_physical_j).
    """
    t = np.asarray(time_s, dtype=float)
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2])) if t.size > 1 else np.ones_like(t)
    aux = np.asarray(aux_power_w, dtype=float)
    inj = np.asarray(fuel_injected, dtype=float) > 0.5
    brake = np.maximum(np.asarray(braking_power_w, dtype=float), 0.0)
    if not (aux.shape == inj.shape == brake.shape == t.shape):
        raise ValueError('energy_ledgers: time, aux power, fuel flag and braking power need the same length')
    paid = float(np.sum(np.where(inj, aux, 0.0) * dt))
    free_paper = float(np.sum(np.where(inj, 0.0, aux) * dt))
    free_physical = float(np.sum(np.where(inj, 0.0, np.minimum(aux, brake)) * dt))
    return {'paper_j': paid, 'physical_j': paid + free_paper - free_physical, 'free_paper_j': free_paper,
            'free_physical_j': free_physical, 'coasting_paid_j': free_paper - free_physical}


def summarize_run(time_s, distance_m, coolant_temp_degc, soc, energy_from_engine_j, fallback_active,
                  solve_times_s=(), temp_limits_degc=(70.0, 95.0), soc_limits=(0.2, 0.9), inputs=None,
                  temp_tolerance_k=0.05, soc_tolerance=1e-4, coolant_side=None, aux_power_w=None,
                  fuel_injected=None, braking_power_w=None, cold_friction_w=None, cold_reference_degc=None) -> dict:
    """
    Summary figures of one run from its time series (one row per plant step).

    energy_from_engine_j is the plant's accumulated pump + fan + generator energy taken from the
    engine while fuel is injected (delta = 1), counted alike for every controller.
    constraint_violation_s counts the time the coolant temperature or the state of charge is outside
    its limits by more than the tolerances (``time_outside_s`` per side, with the ``limits``);
    fallback_s the time the fallback drove the auxiliaries.
    ``coolant_side`` (optional, see :func:`summarize_coolant_side`) adds the coolant-side limits.

    With ``aux_power_w``, ``fuel_injected`` and ``braking_power_w`` (per step) the headline
    ``energy_from_engine_kwh`` and ``fuel_l`` are the physical ledger (:func:`energy_ledgers`) and
    ``ledger`` says so; the paper's ledger stays as ``energy_from_engine_paper_kwh`` and
    ``fuel_paper_l``. Without them both are the paper's (``ledger``: 'paper').

    ``cold_friction_w`` (per step, with the three above and ``cold_reference_degc``): the engine's
    extra friction while it runs below its warm temperature (aux_truck.cold_running). It is not in
    ``energy_from_engine_kwh``: ``cold_running`` reports it beside it, the engine energy it costs under
    both ledgers (on top of the auxiliaries: what it adds to their energy in :func:`energy_ledgers`) and
    the time below the reference. The headline adds it to the SOC-corrected energy
    (aux_bringup.results.soc_correction, ``energy_headline_kwh``).
    """
    t = np.asarray(time_s, dtype=float)
    if t.size < 2:
        raise ValueError('a run summary needs at least two time steps')
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2]))
    temp = np.asarray(coolant_temp_degc, dtype=float)
    x2 = np.asarray(soc, dtype=float)
    sides = {'coolant_below_min': temp < temp_limits_degc[0] - temp_tolerance_k,
             'coolant_above_max': temp > temp_limits_degc[1] + temp_tolerance_k,
             'soc_below_min': x2 < soc_limits[0] - soc_tolerance, 'soc_above_max': x2 > soc_limits[1] + soc_tolerance}
    outside = sides['coolant_below_min'] | sides['coolant_above_max'] | sides['soc_below_min'] | sides['soc_above_max']
    paper_j = float(np.asarray(energy_from_engine_j, dtype=float)[-1])
    energy_j, ledger, extra = paper_j, 'paper', {}
    if aux_power_w is not None and fuel_injected is not None and braking_power_w is not None:
        books = energy_ledgers(t, aux_power_w, fuel_injected, braking_power_w)
        energy_j, ledger = paper_j + books['physical_j'] - books['paper_j'], 'physical'
        extra = {'free_energy_paper_kwh': books['free_paper_j'] / 3.6e6,
                 'free_energy_physical_kwh': books['free_physical_j'] / 3.6e6,
                 'coasting_paid_kwh': books['coasting_paid_j'] / 3.6e6}
        if cold_friction_w is not None:
            extra['cold_running'] = cold_running_summary(t, dt, temp, aux_power_w, fuel_injected, braking_power_w,
                                                         cold_friction_w, cold_reference_degc, books)
    solve_ms = np.asarray(list(solve_times_s), dtype=float) * 1e3
    return {
        'duration_s': float(t[-1] - t[0] + dt[-1]),
        'distance_km': float((np.asarray(distance_m, dtype=float)[-1] - np.asarray(distance_m, dtype=float)[0]) / 1e3),
        'ledger': ledger,
        'energy_from_engine_kwh': energy_j / 3.6e6,
        'fuel_l': fuel_l_for_engine_energy(energy_j),
        'energy_from_engine_paper_kwh': paper_j / 3.6e6,
        'fuel_paper_l': fuel_l_for_engine_energy(paper_j),
        **extra,
        'coolant_temp_c': {'min': float(temp.min()), 'max': float(temp.max())},
        'soc': {'min': float(x2.min()), 'max': float(x2.max())},
        'constraint_violation_s': float(dt[outside].sum()),
        'time_outside_s': {k: float(dt[v].sum()) for k, v in sides.items()},
        'limits': {'coolant_min_degc': float(temp_limits_degc[0]), 'coolant_max_degc': float(temp_limits_degc[1]),
                   'soc_min': float(soc_limits[0]), 'soc_max': float(soc_limits[1])},
        'fallback_s': float(dt[np.asarray(fallback_active, dtype=bool)].sum()),
        'solve_time_ms': ({'median': float(np.median(solve_ms)), 'p99': float(np.percentile(solve_ms, 99)),
                           'max': float(solve_ms.max())} if solve_ms.size
                          else {'median': None, 'p99': None, 'max': None}),
        'inputs': dict(inputs or {}),
        **({'coolant_side': summarize_coolant_side(dt, **coolant_side)} if coolant_side is not None else {}),
    }


def cold_running_summary(t, dt, temp, aux_power_w, fuel_injected, braking_power_w, cold_friction_w,
                         reference_degc, books) -> dict:
    """
    The cold-running group of :func:`summarize_run`: the extra friction's energy beyond the auxiliaries'.
    ``books``: :func:`energy_ledgers` of the auxiliaries alone (summarize_run's).
    """
    cold = np.asarray(cold_friction_w, dtype=float)
    if cold.shape != t.shape or not np.all(np.isfinite(cold)) or np.any(cold < 0.0):
        raise ValueError('cold running: the extra friction power needs one finite value >= 0 W per step')
    if reference_degc is None or not np.isfinite(reference_degc):
        raise ValueError('cold running: the reference temperature is missing')
    both = energy_ledgers(t, np.asarray(aux_power_w, dtype=float) + cold, fuel_injected, braking_power_w)
    below = temp < reference_degc
    return {'reference_degc': float(reference_degc),
            'time_below_reference_s': float(dt[below].sum()),
            'extra_friction_kwh': (both['physical_j'] - books['physical_j']) / 3.6e6,
            'extra_friction_paper_kwh': (both['paper_j'] - books['paper_j']) / 3.6e6,
            'extra_friction_power_w': {'max': float(cold.max()),
                                       'mean_below_reference': float(cold[below].mean()) if below.any() else 0.0}}


def summarize_coolant_side(dt_s, rise_k, rise_limit_k, flow_kg_per_s, flow_floor_kg_per_s, retarder_refused_w,
                           retarder_oil_refused_w, rise_tolerance_k=0.05, flow_tolerance_kg_per_s=1e-3) -> dict:
    """
    The coolant-side limits of a run, one row per plant step (NaN rows, e.g. a model plant, are skipped).

    rise_k: engine outlet minus inlet; flow_floor_kg_per_s: the least flow the engine needs at each
    step; retarder_refused_w: braking heat the retarder refused (derating), of which
    retarder_oil_refused_w for its oil temperature (too little flow through its exchanger).
    """
    dt = np.asarray(dt_s, dtype=float)
    rise = np.asarray(rise_k, dtype=float)
    flow = np.asarray(flow_kg_per_s, dtype=float)
    floor = np.asarray(flow_floor_kg_per_s, dtype=float)
    refused = np.nan_to_num(np.asarray(retarder_refused_w, dtype=float))
    oil = np.nan_to_num(np.asarray(retarder_oil_refused_w, dtype=float))
    known = np.isfinite(rise) & np.isfinite(flow) & np.isfinite(floor)
    if not known.any():
        return {'known': False}
    return {
        'known': True,
        'rise_limit_k': float(rise_limit_k),
        'rise_k': {'median': float(np.median(rise[known])), 'p99': float(np.percentile(rise[known], 99)),
                   'max': float(rise[known].max())},
        'time_above_rise_limit_s': float(dt[known & (rise > rise_limit_k + rise_tolerance_k)].sum()),
        'flow_kg_per_s': {'min': float(flow[known].min()), 'median': float(np.median(flow[known]))},
        'time_below_flow_floor_s': float(dt[known & (flow < floor - flow_tolerance_kg_per_s)].sum()),
        'retarder_energy_refused_kwh': float((refused * dt).sum() / 3.6e6),
        'retarder_energy_refused_low_flow_kwh': float((oil * dt).sum() / 3.6e6),
    }
