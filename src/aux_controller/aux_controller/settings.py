"""Controller settings: one frozen dataclass, validated, loadable from ``config/controller.yaml``.

The ROS node reads its parameters into this dataclass; the pure code only ever sees the dataclass.
Limits: coolant 70-95 degC (the paper's Figure 14 names 70 degC as x1min; 95 degC is the top of the
normal band in physics.md, "coolant limits normal 74-95 C"), state of charge 0.2-0.9 (estimate: a
usable window that spares the buffer), fan minimum speed 0.1 (keeps model (1)'s f1 defined at
standstill: u2 + c3 v3 > 0), pump minimum 0.02 (model (1) is defined for u1 -> 0; the electric plant
has its thermostat locked open, so the pump must be able to throttle the flow the way a thermostat
would: with 0.1 the coolant fell to 40 degC on the Koblenz-Trier descents, with 0.02 it stayed above
73 degC under the rule-based controller).
"""
from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Any

SOLVERS = ('nlp', 'pmp')
NLP_BACKENDS = ('fatrop', 'ipopt')
STATE_CONSTRAINTS = ('hard_first', 'soft')


class SettingsError(ValueError):
    """Controller settings that are inconsistent or out of range; the message names the setting."""


@dataclasses.dataclass(frozen=True)
class ControllerSettings:
    solver: str = 'nlp'                     # 'nlp' (direct multiple shooting) or 'pmp' (the paper's method)
    nlp_backend: str = 'fatrop'             # NLP solver of the 'nlp' solver: 'fatrop' (IPOPT is the fallback) or 'ipopt'
    horizon_s: float = 600.0                # [s] prediction horizon tp (paper: 600 s)
    control_horizon_s: float = 100.0        # [s] control horizon tc (paper: 100 s)
    step_s: float = 1.0                     # [s] grid step of the optimisation
    coolant_min_degc: float = 70.0          # [degC] x1min + ambient (paper Fig. 14)
    coolant_max_degc: float = 95.0          # [degC] x1max + ambient (physics.md, normal band top)
    soc_min: float = 0.2                    # [-] x2min (estimate)
    soc_max: float = 0.9                    # [-] x2max (estimate)
    pump_min: float = 0.02                  # [-] u1min (estimate; the pump replaces the thermostat)
    fan_min: float = 0.1                    # [-] u2min (estimate; > 0 keeps f1 defined at standstill)
    terminal: str = 'soft'                  # terminal condition (3): 'soft' (exact L1 penalty, default) or 'exact' (equality, the paper)
    state_constraints: str = 'hard_first'   # state bounds: 'hard_first' (hard bounds; the L1-soft problem when that fails or x0 is outside) or 'soft' (always L1)
    time_budget_s: float = 1.0              # [s] wall-time budget per solve; a later solve triggers the fallback
    prediction_max_age_s: float = 25.0      # [s] a prediction older than this is stale (above twice the predictor's 10 s period)
    max_iterations: int = 200               # solver iteration limit
    solver_tolerance: float = 1e-4          # [-] fatrop's convergence tolerance (scaled KKT error); IPOPT, the fallback, uses min(this, 1e-6)
    coolant_margin_k: float = 1.0           # [K] the plan keeps this far inside the coolant limits (back-off for the model error; fitted on koblenz_trier)
    soc_margin: float = 0.0                 # [-] the same for the state of charge
    guard_band_k: float = 0.5               # [K] g: from 2 g to g off a coolant limit the plan's pump and fan are blended towards full cooling (top) or the least (bottom), measured and one step extrapolated, released slowly (receding_horizon.CoolantGuard; 0: off)
    guard_release_per_s: float = 0.1        # [1/s] how fast an engaged guard blend is let go (10 s from full; chosen on koblenz_trier, not fitted)
    guard_slew_zone_k: float = 3.0          # [K] this close to a coolant limit pump and fan move towards it only slowly (0: never; chosen on koblenz_trier)
    guard_slew_per_s: float = 0.1           # [1/s] their largest change per second there: rise at the bottom, fall at the top (chosen on koblenz_trier)
    resolve_coolant_error_k: float = 1.5    # [K] measured coolant this far from the plan's prediction -> solve now, not at tc (inf: the paper's fixed tc; chosen on koblenz_trier, see the YAML)
    resolve_soc_error: float = 0.02         # [-] the same for the state of charge
    barrier_init: float = 1e-3              # [-] fatrop's initial barrier parameter mu_init (1e-2: 8-9 warm iterations in the bench, 1e-3: 6; chosen on both bundled routes, see the YAML)
    warm_max_iterations: int = 60           # iteration limit of a warm-started fatrop solve and of every hard-problem solve; beyond it a cold start (soft) or the soft problem (hard) (measured: 90 % of warm soft solves need < 50)
    state_penalty: float = 100.0            # [1/(K s)] and scaled for SOC: L1 weight of state-bound violations
    terminal_penalty: float = 70.0          # [s per band width] L1 weight of the terminal residual: an economic terminal cost, half a full-price SOC-band recharge (140 s); fitted, see ocp.py
    electrical_regularisation: float = 1e-3  # [-] weight of pump+fan electrical energy in generator-seconds
    generator_max_power_w: float = 10e3     # [W] u3 = 1 (estimate consistent with ControlModelParams.c8 default)
    generator_efficiency: float = 0.7       # [-] mechanical -> electrical (VECTO ALT-Tech, physics.md)

    def __post_init__(self):
        def bad(name, why):
            raise SettingsError(f'controller setting {name}={getattr(self, name)!r}: {why}')
        if self.solver not in SOLVERS:
            bad('solver', f'must be one of {", ".join(SOLVERS)}')
        if self.nlp_backend not in NLP_BACKENDS:
            bad('nlp_backend', f'must be one of {", ".join(NLP_BACKENDS)}')
        if self.terminal not in ('exact', 'soft'):
            bad('terminal', "must be 'exact' or 'soft'")
        if self.state_constraints not in STATE_CONSTRAINTS:
            bad('state_constraints', f'must be one of {", ".join(STATE_CONSTRAINTS)}')
        for name in ('horizon_s', 'control_horizon_s', 'step_s', 'time_budget_s', 'prediction_max_age_s',
                     'state_penalty', 'terminal_penalty', 'generator_max_power_w', 'coolant_min_degc',
                     'coolant_max_degc', 'soc_min', 'soc_max', 'pump_min', 'fan_min', 'generator_efficiency',
                     'electrical_regularisation', 'solver_tolerance', 'coolant_margin_k', 'soc_margin', 'guard_band_k',
                     'guard_release_per_s', 'guard_slew_zone_k', 'guard_slew_per_s', 'barrier_init'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                bad(name, 'must be a finite number')
        for name in ('horizon_s', 'control_horizon_s', 'step_s', 'time_budget_s', 'prediction_max_age_s',
                     'state_penalty', 'terminal_penalty', 'generator_max_power_w', 'guard_release_per_s',
                     'guard_slew_per_s'):
            if getattr(self, name) <= 0:
                bad(name, 'must be > 0')
        for name in ('resolve_coolant_error_k', 'resolve_soc_error'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value) or value <= 0:
                bad(name, 'must be a number > 0 (inf: never re-solve early)')
        if not 1e-9 <= self.barrier_init <= 1.0:
            bad('barrier_init', 'must be in [1e-9, 1]')
        if not 1e-12 <= self.solver_tolerance <= 1e-1:
            bad('solver_tolerance', 'must be in [1e-12, 0.1]')
        if self.electrical_regularisation < 0:
            bad('electrical_regularisation', 'must be >= 0')
        if not 0 < self.generator_efficiency <= 1:
            bad('generator_efficiency', 'must be in (0, 1]')
        if self.control_horizon_s > self.horizon_s:
            bad('control_horizon_s', f'the control horizon must not exceed the prediction horizon ({self.horizon_s} s)')
        if self.step_s > self.control_horizon_s:
            bad('step_s', f'the grid step must not exceed the control horizon ({self.control_horizon_s} s)')
        for name in ('horizon_s', 'control_horizon_s'):
            ratio = getattr(self, name) / self.step_s
            if abs(ratio - round(ratio)) > 1e-9:
                bad(name, f'must be a whole number of grid steps ({self.step_s} s)')
        if not self.coolant_min_degc < self.coolant_max_degc:
            bad('coolant_min_degc', f'must be below coolant_max_degc ({self.coolant_max_degc})')
        if not 0 <= self.soc_min < self.soc_max <= 1:
            bad('soc_min', f'need 0 <= soc_min < soc_max <= 1 (soc_max={self.soc_max})')
        if not 0 <= 2 * self.coolant_margin_k < self.coolant_max_degc - self.coolant_min_degc:
            bad('coolant_margin_k', 'must be >= 0 and leave a band between the tightened limits')
        if not 0 <= 2 * self.soc_margin < self.soc_max - self.soc_min:
            bad('soc_margin', 'must be >= 0 and leave a band between the tightened limits')
        if not 0 <= 2 * self.guard_band_k < self.coolant_max_degc - self.coolant_min_degc:
            bad('guard_band_k', 'must be >= 0 (0: no guard) and below half the coolant band')
        if not 0 <= 2 * self.guard_slew_zone_k < self.coolant_max_degc - self.coolant_min_degc:
            bad('guard_slew_zone_k', 'must be >= 0 (0: no rate limit) and below half the coolant band')
        for name in ('pump_min', 'fan_min'):
            if not 0 < getattr(self, name) < 1:
                bad(name, 'must be in (0, 1): a zero minimum leaves model (1) undefined at standstill')
        for name in ('max_iterations', 'warm_max_iterations'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                bad(name, 'must be an integer >= 1')

    @property
    def n_steps(self) -> int:
        return int(round(self.horizon_s / self.step_s))

    @property
    def n_control_steps(self) -> int:
        return int(round(self.control_horizon_s / self.step_s))

    def replace(self, **changes) -> 'ControllerSettings':
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_mapping(cls, values: dict[str, Any], source: str = 'mapping') -> 'ControllerSettings':
        known = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - set(known))
        if unknown:
            raise SettingsError(f'{source}: unknown controller setting(s) {", ".join(unknown)}')
        converted = {}
        for key, value in values.items():
            default = known[key].default
            try:
                if isinstance(default, bool):
                    converted[key] = bool(value)
                elif isinstance(default, int):
                    converted[key] = int(value)
                elif isinstance(default, float):
                    converted[key] = float(value)
                else:
                    converted[key] = str(value)
            except (TypeError, ValueError):
                raise SettingsError(f'{source}: controller setting {key}={value!r} has the wrong type') from None
        try:
            return cls(**converted)
        except SettingsError as exc:
            raise SettingsError(f'{source}: {exc}') from None

    @classmethod
    def from_yaml(cls, path: str | pathlib.Path) -> 'ControllerSettings':
        """Load from a YAML file: either a flat mapping or the ROS form {node: {ros__parameters: {...}}}."""
        from aux_plant.yaml_util import read_yaml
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
    try:
        from ament_index_python.packages import get_package_share_directory
        path = pathlib.Path(get_package_share_directory('aux_controller')) / 'config' / 'controller.yaml'
        if path.is_file():
            return path
    except Exception:  # noqa: BLE001 - not installed: fall back to the source tree
        pass
    return pathlib.Path(__file__).resolve().parent.parent / 'config' / 'controller.yaml'
