"""
Controller settings, split by role and validated; loadable from ``config/controller.yaml``.

* :class:`ProblemSettings`: what is optimised (horizon and grid, limits, terminal condition,
  penalties, the generator the plan commands);
* :class:`SolverOptions`: how it is solved (method, NLP backend, iteration limits, tolerances);
* :class:`SupervisionSettings`: what runs around the solves (control horizon, time budget,
  prediction age, early re-solves, the coolant guard).

:class:`ControllerSettings` holds one of each. Outside the code a setting has one flat name (the ROS
parameter and YAML key, ``PARAMETERS``); ``from_mapping`` and ``replace`` take those names. The node
reads its parameters into these dataclasses; the pure code only ever sees the dataclasses. Where each
default comes from is in doc/controller.md and doc/sources.md.
"""
from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Any

from aux_common.config import package_file, read_yaml

SOLVERS = ('nlp', 'pmp')
NLP_BACKENDS = ('fatrop', 'ipopt')
STATE_CONSTRAINTS = ('hard_first', 'soft')
TERMINALS = ('soft', 'exact')
TERMINAL_SOC_VALUES = ('band_l1', 'recharge', 'lookahead', 'threshold')
FREE_ENERGY = ('paper', 'braking')
GRIDS = ('uniform', 'graded')


class SettingsError(ValueError):
    """Controller settings that are inconsistent or out of range; the message names the setting."""


# Fields whose flat name (the ROS parameter) differs from the field's.
_FLAT_NAMES = {'method': 'solver', 'tolerance': 'solver_tolerance'}


def _bad(name: str, value, why: str):
    raise SettingsError(f'controller setting {_FLAT_NAMES.get(name, name)}={value!r}: {why}')


def _check_numbers(obj, names, positive=()):
    for name in names:
        value = getattr(obj, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            _bad(name, value, 'must be a finite number')
    for name in positive:
        if getattr(obj, name) <= 0:
            _bad(name, getattr(obj, name), 'must be > 0')


def _check_choice(obj, name, choices):
    if getattr(obj, name) not in choices:
        _bad(name, getattr(obj, name), f'must be one of {", ".join(choices)}')


def _check_integers(obj, names):
    for name in names:
        value = getattr(obj, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            _bad(name, value, 'must be an integer >= 1')


@dataclasses.dataclass(frozen=True)
class ProblemSettings:
    """Problem (2)-(3): horizon and grid, limits, terminal condition, penalties, the generator."""

    horizon_s: float = 600.0                # [s] prediction horizon tp (paper: 600 s)
    step_s: float = 1.0                     # [s] grid step of the optimisation
    coolant_min_degc: float = 70.0          # [degC] x1min + ambient (paper Fig. 14)
    coolant_max_degc: float = 95.0          # [degC] x1max + ambient (top of the normal band, doc/sources.md)
    soc_min: float = 0.2                    # [-] x2min (estimate)
    soc_max: float = 0.9                    # [-] x2max (estimate)
    pump_min: float = 0.02                  # [-] u1min (estimate; the pump replaces the thermostat)
    fan_min: float = 0.1                    # [-] u2min (estimate; > 0 keeps f1 defined at standstill)
    pump_floor_min: float = 0.0             # [-] least pump speed with the engine running (its flow floor); 0: none
    pump_rise_heat_w: float = 0.0           # [W] heat the full pump flow carries at the rise limit; 0: no such floor
    terminal: str = 'soft'                  # (3): 'soft' (L1 penalty) or 'exact' (the paper's equality)
    coolant_margin_k: float = 1.0           # [K] plan this far inside the coolant limits (fitted, doc/controller.md)
    soc_margin: float = 0.0                 # [-] the same for the state of charge
    state_penalty: float = 100.0            # [1/(K s)] L1 weight of bound violations, per band width for SOC
    terminal_penalty: float = 70.0          # [s per band width] terminal L1 weight (fitted, doc/controller.md)
    # [s per coolant band width] the coolant part of the soft terminal term: the same fitted 70 s, which a variant
    # scales by its generator power only (an energy per band), not by its buffer as terminal_penalty
    terminal_coolant_penalty: float = 70.0
    # The soft terminal term's SOC part (doc/controller.md 4): 'band_l1' (terminal_penalty's L1 off mid-band) or
    # 'recharge' (the charge off mid-band at the SOC correction's price, a surplus credited at terminal_surplus_credit)
    # or 'lookahead' (that price scaled per solve by the free energy predicted in terminal_lookahead_s past the horizon)
    # or 'threshold' (the full price below the lowest end state that the free energy after the horizon overflows)
    terminal_soc_value: str = 'band_l1'
    terminal_surplus_credit: float = 1.0   # [-] 'recharge': a surplus's credit over the shortfall's price (1: linear)
    terminal_lookahead_s: float = 600.0    # [s] 'lookahead', 'threshold': the window after the horizon (doc 4)
    electrical_regularisation: float = 1e-3  # [-] weight of pump + fan energy in generator-seconds (estimate)
    generator_max_power_w: float = 10e3     # [W] generator electrical output at u3 = 1
    generator_efficiency: float = 0.7       # [-] mechanical -> electrical (VECTO ALT-Tech, doc/sources.md)
    # The electrical variant (aux_common.config; '' = none: the generator above, no buffer power limits);
    # aux_controller.factory.apply_electrical sets the five settings below and c7..c11 from it.
    electrical: str = ''
    generator_command_max: float = 1.0      # [-] u3 bound: the rating at cruise speed over generator_max_power_w
    buffer_charge_power_max_w: float = 1e6     # [W] largest buffer terminal power, charging (1e6: no limit)
    buffer_discharge_power_max_w: float = 1e6  # [W] largest buffer terminal power, discharging (1e6: no limit)
    fan_commanded: bool = True              # false: the fan stays on its viscous clutch; u2 is held at fan_min
    free_energy: str = 'paper'              # 'paper': free when delta = 0; 'braking': free up to the predicted braking
    cold_running: bool = False              # the engine's extra friction below its warm temperature in the cost (2)
    # The NLP's grid (doc/controller.md, "The graded grid"): 'uniform' (step_s throughout) or 'graded'
    # (step_s over the first grid_fine_s, then stages growing by grid_growth up to grid_max_step_s).
    # solver pmp always solves on the uniform grid (ControllerSettings sets grid 'uniform' with it).
    grid: str = 'graded'
    grid_fine_s: float = 200.0              # [s] the graded grid's fine part (step_s stages); >= control_horizon_s
    grid_max_step_s: float = 10.0           # [s] its longest stage (measured, doc/controller.md 17)
    grid_growth: float = 2.0                # [-] each coarse stage this many times the one before (up to the longest)

    def __post_init__(self):
        _check_choice(self, 'terminal', TERMINALS)
        _check_choice(self, 'terminal_soc_value', TERMINAL_SOC_VALUES)
        _check_numbers(self, ('terminal_surplus_credit',))
        if not 0.0 <= self.terminal_surplus_credit <= 1.0:
            _bad('terminal_surplus_credit', self.terminal_surplus_credit, 'must be in [0, 1]')
        if self.terminal_soc_value == 'threshold' and self.terminal_surplus_credit != 1.0:
            _bad('terminal_surplus_credit', self.terminal_surplus_credit,
                 "only 1 with terminal_soc_value threshold, which sets the surplus's value from the road")
        _check_numbers(self, ('terminal_lookahead_s',), positive=('terminal_lookahead_s',))
        _check_choice(self, 'grid', GRIDS)
        _check_numbers(self, ('grid_fine_s', 'grid_max_step_s', 'grid_growth'),
                       positive=('grid_fine_s', 'grid_max_step_s'))
        if not 1.0 <= self.grid_growth <= 10.0:
            _bad('grid_growth', self.grid_growth, 'must be in [1, 10]')
        _check_choice(self, 'free_energy', FREE_ENERGY)
        if not isinstance(self.electrical, str):
            _bad('electrical', self.electrical, 'must be a variant name or file (text)')
        if not isinstance(self.fan_commanded, bool):
            _bad('fan_commanded', self.fan_commanded, 'must be true or false')
        if not isinstance(self.cold_running, bool):
            _bad('cold_running', self.cold_running, 'must be true or false')
        _check_numbers(self, ('generator_command_max', 'buffer_charge_power_max_w', 'buffer_discharge_power_max_w'),
                       positive=('generator_command_max', 'buffer_charge_power_max_w', 'buffer_discharge_power_max_w'))
        if self.generator_command_max > 1:
            _bad('generator_command_max', self.generator_command_max, 'must be in (0, 1]')
        _check_numbers(self, ('horizon_s', 'step_s', 'coolant_min_degc', 'coolant_max_degc', 'soc_min', 'soc_max',
                              'pump_min', 'fan_min', 'coolant_margin_k', 'soc_margin', 'state_penalty',
                              'terminal_penalty', 'terminal_coolant_penalty', 'electrical_regularisation',
                              'generator_max_power_w', 'generator_efficiency'),
                       positive=('horizon_s', 'step_s', 'state_penalty', 'terminal_penalty', 'terminal_coolant_penalty',
                                 'generator_max_power_w'))
        if not (math.isfinite(self.pump_rise_heat_w) and 0 <= self.pump_rise_heat_w <= 1e7):
            _bad('pump_rise_heat_w', self.pump_rise_heat_w, 'must be in [0, 1e7] W (0: no heat-dependent pump floor)')
        if not (math.isfinite(self.pump_floor_min) and 0 <= self.pump_floor_min <= 1):
            _bad('pump_floor_min', self.pump_floor_min, 'must be in [0, 1] (0: no pump speed floor)')
        if self.electrical_regularisation < 0:
            _bad('electrical_regularisation', self.electrical_regularisation, 'must be >= 0')
        if not 0 < self.generator_efficiency <= 1:
            _bad('generator_efficiency', self.generator_efficiency, 'must be in (0, 1]')
        for name in ('horizon_s', 'terminal_lookahead_s'):
            ratio = getattr(self, name) / self.step_s
            if abs(ratio - round(ratio)) > 1e-9:
                _bad(name, getattr(self, name), f'must be a whole number of grid steps ({self.step_s} s)')
        for name in ('grid_fine_s', 'grid_max_step_s'):
            ratio = getattr(self, name) / self.step_s
            if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
                _bad(name, getattr(self, name), f'must be a whole number (>= 1) of grid steps ({self.step_s} s)')
        if not self.coolant_min_degc < self.coolant_max_degc:
            _bad('coolant_min_degc', self.coolant_min_degc, f'must be below coolant_max_degc ({self.coolant_max_degc})')
        if not 0 <= self.soc_min < self.soc_max <= 1:
            _bad('soc_min', self.soc_min, f'need 0 <= soc_min < soc_max <= 1 (soc_max={self.soc_max})')
        if not 0 <= 2 * self.coolant_margin_k < self.coolant_max_degc - self.coolant_min_degc:
            _bad('coolant_margin_k', self.coolant_margin_k,
                 'must be >= 0 and leave a band between the tightened limits')
        if not 0 <= 2 * self.soc_margin < self.soc_max - self.soc_min:
            _bad('soc_margin', self.soc_margin, 'must be >= 0 and leave a band between the tightened limits')
        for name in ('pump_min', 'fan_min'):
            if not 0 < getattr(self, name) < 1:
                _bad(name, getattr(self, name),
                     'must be in (0, 1): a zero minimum leaves model (1) undefined at standstill')

    @property
    def n_steps(self) -> int:
        """Stages of the horizon."""
        return int(round(self.horizon_s / self.step_s))

    @property
    def lookahead_steps(self) -> int:
        """Prediction steps wanted past the horizon: terminal_lookahead_s with 'lookahead' or 'threshold', else 0."""
        if self.terminal_soc_value not in ('lookahead', 'threshold'):
            return 0
        return int(round(self.terminal_lookahead_s / self.step_s))

    @property
    def prediction_horizon_s(self) -> float:
        """The prediction's length the controller uses [s]: the horizon, plus the look-ahead (lookahead_steps)."""
        return self.horizon_s + self.lookahead_steps * self.step_s

    @property
    def stage_steps(self) -> tuple[int, ...]:
        """The NLP's stage lengths in grid steps (all 1 on the uniform grid); they sum to n_steps."""
        n = self.n_steps
        if self.grid == 'uniform':
            return (1,) * n
        fine = min(int(round(self.grid_fine_s / self.step_s)), n)
        longest = int(round(self.grid_max_step_s / self.step_s))
        steps, left, length = [1] * fine, n - fine, 1.0
        while left > 0:
            length = min(length * self.grid_growth, longest)
            steps.append(min(max(int(round(length)), 1), left))
            left -= steps[-1]
        return tuple(steps)

    @property
    def coolant_band_k(self) -> float:
        return self.coolant_max_degc - self.coolant_min_degc


@dataclasses.dataclass(frozen=True)
class SolverOptions:
    """How problem (2)-(3) is solved."""

    method: str = 'nlp'                     # 'nlp' (direct multiple shooting) or 'pmp' (the paper's method)
    nlp_backend: str = 'fatrop'             # NLP solver: 'fatrop' (IPOPT is the fallback) or 'ipopt'
    state_constraints: str = 'hard_first'   # 'hard_first' (soft when infeasible) or 'soft' (doc/controller.md)
    max_iterations: int = 1000              # solver iteration limit (cold solves; doc/controller.md, 5)
    warm_max_iterations: int = 60           # limit of warm fatrop solves and hard-problem solves (measured)
    tolerance: float = 1e-4                 # [-] fatrop's scaled KKT tolerance; IPOPT min(this, 1e-6) (measured)
    barrier_init: float = 1e-3              # [-] fatrop's initial barrier parameter mu_init (measured)
    soft_barrier_init: float = 1e-1         # [-] the same for the soft problem (measured, doc/controller.md 5)
    compiled_functions: bool = False        # the NLP's stage functions as compiled C (aux_controller.compiled)

    def __post_init__(self):
        _check_choice(self, 'method', SOLVERS)
        _check_choice(self, 'nlp_backend', NLP_BACKENDS)
        _check_choice(self, 'state_constraints', STATE_CONSTRAINTS)
        _check_numbers(self, ('tolerance', 'barrier_init', 'soft_barrier_init'))
        for name in ('barrier_init', 'soft_barrier_init'):
            if not 1e-9 <= getattr(self, name) <= 1.0:
                _bad(name, getattr(self, name), 'must be in [1e-9, 1]')
        if not 1e-12 <= self.tolerance <= 1e-1:
            _bad('tolerance', self.tolerance, 'must be in [1e-12, 0.1]')
        _check_integers(self, ('max_iterations', 'warm_max_iterations'))
        if not isinstance(self.compiled_functions, bool):
            _bad('compiled_functions', self.compiled_functions, 'must be true or false')


@dataclasses.dataclass(frozen=True)
class SupervisionSettings:
    """The receding horizon around the solves: when to solve, when to fall back, the coolant guard."""

    control_horizon_s: float = 100.0        # [s] control horizon tc (paper: 100 s)
    time_budget_s: float = 1.0              # [s] wall time per solve; a later solve triggers the fallback
    prediction_max_age_s: float = 25.0      # [s] a prediction older than this is stale (2.5 publish periods)
    resolve_coolant_error_k: float = 1.5    # [K] coolant this far off the plan -> solve now (inf: never; measured)
    resolve_soc_error: float = 0.02         # [-] the same for the state of charge
    guard_band_k: float = 0.5               # [K] g: the guard blends pump and fan from 2 g to g off a limit (0: off)
    guard_release_per_s: float = 0.1        # [1/s] release rate of an engaged guard blend (chosen on koblenz_trier)
    guard_slew_zone_k: float = 3.0          # [K] this close to a limit pump and fan are rate-limited (0: never)
    guard_slew_per_s: float = 0.1           # [1/s] their largest change per second there (chosen on koblenz_trier)
    solve_ahead_s: float = 0.0              # [s] start the next scheduled solve this long before it is due (0: off)

    def __post_init__(self):
        _check_numbers(self, ('control_horizon_s', 'time_budget_s', 'prediction_max_age_s', 'guard_band_k',
                              'guard_release_per_s', 'guard_slew_zone_k', 'guard_slew_per_s', 'solve_ahead_s'),
                       positive=('control_horizon_s', 'time_budget_s', 'prediction_max_age_s', 'guard_release_per_s',
                                 'guard_slew_per_s'))
        if self.solve_ahead_s < 0:
            _bad('solve_ahead_s', self.solve_ahead_s, 'must be >= 0 (0: off)')
        for name in ('resolve_coolant_error_k', 'resolve_soc_error'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value) or value <= 0:
                _bad(name, value, 'must be a number > 0 (inf: never re-solve early)')


# The flat name of every setting (ROS parameter and YAML key) -> (group, field).
PARAMETERS: dict[str, tuple[str, str]] = {
    **{f.name: ('problem', f.name) for f in dataclasses.fields(ProblemSettings)},
    **{f.name: ('solver', f.name) for f in dataclasses.fields(SolverOptions)},
    **{f.name: ('supervision', f.name) for f in dataclasses.fields(SupervisionSettings)},
}
for _field, _flat in _FLAT_NAMES.items():
    PARAMETERS[_flat] = PARAMETERS.pop(_field)
_GROUPS = {'problem': ProblemSettings, 'solver': SolverOptions, 'supervision': SupervisionSettings}

# What each flat name means to a user (the ROS parameter descriptors and --help): unit ('-' for a
# fraction, '' for a count or a word), meaning, and the widest range the validation above accepts
# (inclusive; the cross-checks between settings stay in __post_init__) or the allowed words.
INF = math.inf
PARAMETER_INFO: dict[str, tuple[str, str, Any]] = {
    'horizon_s': ('s', 'prediction horizon tp (paper: 600 s)', (1.0, 7200.0)),
    'step_s': ('s', 'grid step of the optimisation', (0.01, 600.0)),
    'coolant_min_degc': ('degC', 'lower coolant limit (paper Fig. 14)', (-40.0, 150.0)),
    'coolant_max_degc': ('degC', 'upper coolant limit (top of the normal band)', (-40.0, 150.0)),
    'soc_min': ('-', 'lower limit of the buffer state of charge', (0.0, 1.0)),
    'soc_max': ('-', 'upper limit of the buffer state of charge', (0.0, 1.0)),
    'pump_min': ('-', 'least pump speed u1min (exclusive of 0 and 1)', (1e-6, 0.999999)),
    'fan_min': ('-', 'least fan speed u2min (exclusive of 0 and 1)', (1e-6, 0.999999)),
    'pump_floor_min': ('-', 'least pump speed with the engine running, the flow floor (u1 below it is bypassed)',
                       (0.0, 1.0)),
    'pump_rise_heat_w': ('W', 'heat the full pump flow carries within the coolant rise limit (pump >= v1 / it; 0: off)',
                         (0.0, 1e7)),
    'terminal': ('', "terminal condition (3): soft (L1 penalty) or exact (the paper's equality)", TERMINALS),
    'coolant_margin_k': ('K', 'plan this far inside the coolant limits', (0.0, 95.0)),
    'soc_margin': ('-', 'plan this far inside the state-of-charge limits', (0.0, 0.5)),
    'state_penalty': ('1/(K s)', 'L1 weight of bound violations (per band width for the state of charge)',
                      (1e-9, 1e9)),
    'terminal_penalty': ('s per band width', 'L1 weight of the soft terminal condition', (1e-9, 1e9)),
    'terminal_coolant_penalty': ('s per band width', "L1 weight of the soft terminal condition's coolant part",
                                 (1e-9, 1e9)),
    'terminal_soc_value': ('', "the soft terminal term's state of charge: band_l1 (terminal_penalty's L1 off mid-band) "
                           "or recharge (the charge off mid-band at the price of the run's SOC correction) or "
                           'lookahead (that price scaled by the free energy predicted in terminal_lookahead_s after '
                           'the horizon) or threshold (that price below the lowest end state the free energy after the '
                           'horizon overflows, nothing above)',
                           TERMINAL_SOC_VALUES),
    'terminal_surplus_credit': ('-', 'recharge: credit of a charge above mid-band over the price of a shortfall '
                                '(1: linear)', (0.0, 1.0)),
    'terminal_lookahead_s': ('s', 'lookahead, threshold: the window after the horizon whose predicted free energy '
                             'sets the price of the charge at its end (the predictions are this much longer)',
                             (0.01, 7200.0)),
    'electrical_regularisation': ('-', 'weight of pump + fan energy in generator-seconds', (0.0, 1e3)),
    'generator_max_power_w': ('W', 'generator electrical output at u3 = 1', (1.0, 1e6)),
    'generator_efficiency': ('-', 'generator efficiency, mechanical to electrical', (1e-6, 1.0)),
    'electrical': ('', "electrical variant (name or file; '' = the generator above, no buffer power limits)", None),
    'generator_command_max': ('-', 'u3 bound: the rating at cruise speed over generator_max_power_w', (0.0, 1.0)),
    'buffer_charge_power_max_w': ('W', 'largest buffer terminal power, charging (1e6: no limit)', (0.0, 1e9)),
    'buffer_discharge_power_max_w': ('W', 'largest buffer terminal power, discharging (1e6: no limit)', (0.0, 1e9)),
    'fan_commanded': ('', 'false: the fan stays on its viscous clutch (u2 held at fan_min)', None),
    'free_energy': ('', 'free generation: paper (whenever no fuel is injected) or braking (up to the braking power)',
                    FREE_ENERGY),
    'cold_running': ('', "the engine's extra friction below its warm temperature (84 degC) in the cost, paid "
                     'while fuel is injected', None),
    'grid': ('', "the NLP's grid: uniform (step_s throughout) or graded (fine, then growing stages; nlp only: "
             'solver pmp is always uniform)',
             GRIDS),
    'grid_fine_s': ('s', 'graded grid: the first this many seconds in step_s stages (>= control_horizon_s)',
                    (0.01, 7200.0)),
    'grid_max_step_s': ('s', 'graded grid: its longest stage', (0.01, 7200.0)),
    'grid_growth': ('-', 'graded grid: each coarse stage this many times the one before', (1.0, 10.0)),
    'solver': ('', "nlp (direct multiple shooting) or pmp (the paper's method)", SOLVERS),
    'nlp_backend': ('', 'NLP solver: fatrop (IPOPT is its fallback) or ipopt', NLP_BACKENDS),
    'state_constraints': ('', 'hard_first (soft when infeasible) or soft', STATE_CONSTRAINTS),
    'max_iterations': ('', 'solver iteration limit', (1, 100000)),
    'warm_max_iterations': ('', 'iteration limit of warm fatrop solves and hard-problem solves', (1, 100000)),
    'solver_tolerance': ('-', "fatrop's scaled KKT tolerance (IPOPT: min(this, 1e-6))", (1e-12, 0.1)),
    'barrier_init': ('-', "fatrop's initial barrier parameter mu_init", (1e-9, 1.0)),
    'soft_barrier_init': ('-', "fatrop's mu_init for the problem with soft state bounds", (1e-9, 1.0)),
    'compiled_functions': ('', "the NLP's stage functions and their derivatives as compiled C, cached "
                           '(false: CasADi SX, expanded)', None),
    'control_horizon_s': ('s', 'control horizon tc: a solve every tc (paper: 100 s)', (0.01, 7200.0)),
    'time_budget_s': ('s', 'wall time per solve; a later solve switches to the rule-based fallback', (1e-3, 3600.0)),
    'prediction_max_age_s': ('s', 'sim time after which a prediction is stale (fallback)', (1e-3, 86400.0)),
    'resolve_coolant_error_k': ('K', 'coolant this far off the plan: solve before tc (inf: never)', (1e-6, INF)),
    'resolve_soc_error': ('-', 'state of charge this far off the plan: solve before tc (inf: never)', (1e-9, INF)),
    'guard_band_k': ('K', 'guard g: pump and fan blend to full / least cooling from 2 g to g off a limit (0: off)',
                     (0.0, 50.0)),
    'guard_release_per_s': ('1/s', 'release rate of an engaged guard blend', (1e-6, 100.0)),
    'guard_slew_zone_k': ('K', 'pump and fan are rate-limited this close to a limit (0: never)', (0.0, 50.0)),
    'guard_slew_per_s': ('1/s', 'largest change of pump and fan per second in the slew zone', (1e-6, 100.0)),
    'solve_ahead_s': ('s', "start the next scheduled solve this long before it is due, from the plan's predicted "
                      'state, in a worker thread (0: off)', (0.0, 3600.0)),
}
# Read at every step or solve, so a change takes effect at once (the node's set-parameters callback);
# the others are built into the problem and the solver at start.
RUNTIME_PARAMETERS = frozenset(name for name, (group, _) in PARAMETERS.items() if group == 'supervision')


# The problem settings solver pmp runs with whatever is set, and why (ControllerSettings.not_as_set names them).
PMP_FIXED = {'grid': ('uniform', 'solver pmp solves on the step_s grid'),
             'terminal_soc_value': ('band_l1', 'solver pmp ends every horizon at mid-band SOC')}


@dataclasses.dataclass(frozen=True)
class ControllerSettings:
    problem: ProblemSettings = dataclasses.field(default_factory=ProblemSettings)
    solver: SolverOptions = dataclasses.field(default_factory=SolverOptions)
    supervision: SupervisionSettings = dataclasses.field(default_factory=SupervisionSettings)

    def __post_init__(self):
        if self.solver.method == 'pmp':
            # The paper's method runs its own problem settings, whatever was set (PMP_FIXED).
            fixed = {name: value for name, (value, _) in PMP_FIXED.items()}
            object.__setattr__(self, 'problem', dataclasses.replace(self.problem, **fixed))
        p, v = self.problem, self.supervision
        if v.control_horizon_s > p.horizon_s:
            _bad('control_horizon_s', v.control_horizon_s,
                 f'the control horizon must not exceed the prediction horizon ({p.horizon_s} s)')
        if p.step_s > v.control_horizon_s:
            _bad('step_s', p.step_s, f'the grid step must not exceed the control horizon ({v.control_horizon_s} s)')
        ratio = v.control_horizon_s / p.step_s
        if abs(ratio - round(ratio)) > 1e-9:
            _bad('control_horizon_s', v.control_horizon_s, f'must be a whole number of grid steps ({p.step_s} s)')
        if p.grid == 'graded' and v.control_horizon_s > p.grid_fine_s + 1e-9:
            _bad('control_horizon_s', v.control_horizon_s,
                 f'the graded grid applies step_s stages only: at most grid_fine_s ({p.grid_fine_s} s)')
        if not 0 <= 2 * v.guard_band_k < p.coolant_band_k:
            _bad('guard_band_k', v.guard_band_k, 'must be >= 0 (0: no guard) and below half the coolant band')
        if not 0 <= 2 * v.guard_slew_zone_k < p.coolant_band_k:
            _bad('guard_slew_zone_k', v.guard_slew_zone_k,
                 'must be >= 0 (0: no rate limit) and below half the coolant band')

    def not_as_set(self, requested: dict[str, Any]) -> list[str]:
        """One line per setting of ``requested`` (flat names) that these settings run with another value."""
        running = self.parameters()
        why = {name: reason for name, (_, reason) in PMP_FIXED.items()}
        return [f'{name} {value!r} not applied: {running[name]!r} runs ({why.get(name, "adjusted")})'
                for name, value in requested.items() if name in running and running[name] != value]

    @property
    def n_control_steps(self) -> int:
        return int(round(self.supervision.control_horizon_s / self.problem.step_s))

    def parameters(self) -> dict[str, Any]:
        """Every setting by its flat name (the ROS parameters)."""
        return {name: getattr(getattr(self, group), field) for name, (group, field) in PARAMETERS.items()}

    def replace(self, **changes) -> 'ControllerSettings':
        """A copy with settings changed by their flat names; raises SettingsError for an unknown name."""
        return self.from_mapping({**self.parameters(), **changes}, source='replace', convert=False)

    @classmethod
    def from_mapping(cls, values: dict[str, Any], source: str = 'mapping',
                     convert: bool = True) -> 'ControllerSettings':
        """Settings by flat name; missing ones keep their defaults; unknown names and wrong types are refused."""
        unknown = sorted(set(values) - set(PARAMETERS), key=str)
        if unknown:
            raise SettingsError(f'{source}: unknown controller setting(s) {", ".join(map(str, unknown))}')
        groups: dict[str, dict[str, Any]] = {g: {} for g in _GROUPS}
        defaults = cls().parameters()
        for key, value in values.items():
            group, field = PARAMETERS[key]
            if convert:
                default = defaults[key]
                try:
                    if isinstance(default, bool):
                        value = bool(value)
                    elif isinstance(default, int):
                        value = int(value)
                    elif isinstance(default, float):
                        value = float(value)
                    else:
                        value = str(value)
                except (TypeError, ValueError):
                    raise SettingsError(f'{source}: controller setting {key}={value!r} has the wrong type') from None
            groups[group][field] = value
        try:
            return cls(**{g: _GROUPS[g](**kw) for g, kw in groups.items()})
        except SettingsError as exc:
            if source == 'replace':
                raise
            raise SettingsError(f'{source}: {exc}') from None

    @classmethod
    def from_yaml(cls, path: str | pathlib.Path) -> 'ControllerSettings':
        """Load from a YAML file: either a flat mapping or the ROS form {node: {ros__parameters: {...}}}."""
        path = pathlib.Path(path)
        data = read_yaml(path, 'controller settings', SettingsError)
        if not isinstance(data, dict):
            raise SettingsError(f'{path}: expected a mapping of controller settings')
        if len(data) == 1:
            inner = next(iter(data.values()))
            if isinstance(inner, dict) and isinstance(inner.get('ros__parameters'), dict):
                data = inner['ros__parameters']
        return cls.from_mapping(data, source=str(path))


def default_config_path() -> pathlib.Path:
    """The package's ``config/controller.yaml`` (installed share dir, else the source tree)."""
    return package_file('aux_controller', 'config/controller.yaml', __file__)
