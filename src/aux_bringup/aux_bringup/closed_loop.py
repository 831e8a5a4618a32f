"""
The closed loop in one process: road -> prediction -> controller -> plant, and the run's figures.

One loop (:func:`simulate`) over the protocols of ``aux_common.interfaces``: every step the
controller sees the plant's last state (a ``PlantSnapshot``) and, every ``prediction_period_s``, a
new ``Prediction``; its command drives the plant over the step. :func:`run_closed_loop` composes it:
the controller from ``aux_controller.factory`` (which also says which plant variant it drives), the
plant, and the prediction source.

* plant ``'truth'``: ``aux_plant.plant.Plant``, the cooling and electrical truth model, against which the
  controller plans with the constants fitted to it (aux_controller ``config/control_model.yaml``);
* plant ``'model'`` (the default of this function; ``run_route`` defaults to the truth): a STAND-IN, the
  control-design model (1) itself run as the plant (``aux_bringup.model_plant.ModelPlant``), with the
  model's default constants (a 10 kW generator on a 1 kWh buffer) unless others are given.

Prediction: ``'oracle'`` (the paper's exact knowledge: the road's own future, fuel assumed injected
past the route's end) or ``'map'`` (aux_predictor's map forecast from the true position and speed;
map matching of GPS fixes is the predictor node's business). Energy from the engine is the plant's
own count (``PlantOutput.energy_from_engine_j``): pump, fan and generator power taken from the engine
while fuel is injected, for every controller alike.
"""
from __future__ import annotations

import dataclasses
import json
import math
import pathlib

import numpy as np

from aux_common.interfaces import Controller, PlantModel, PlantSnapshot, Prediction, VehicleSample
from aux_common.signals import external_variables, ExternalSeries, V4, VehicleTrace
from aux_common.summary import summarize_run
from aux_controller.model import ControlModelParams, DEFAULT_GENERATOR_MAX_POWER_W
from aux_controller.settings import ControllerSettings


class RouteError(ValueError):
    """A road bag that lacks what the closed loop needs."""


@dataclasses.dataclass(frozen=True)
class RoadData:
    """
    A road on the controller's grid, time and distance from 0.
    The vehicle samples the plant is driven with and the true external variables (the oracle's).
    """

    trace: VehicleTrace
    external: ExternalSeries

    @classmethod
    def from_trace(cls, trace: VehicleTrace) -> 'RoadData':
        t = np.asarray(trace.time_s, dtype=float)
        trace = dataclasses.replace(trace, time_s=t - t[0])
        v, delta = external_variables(trace)
        ambient = float(np.mean(np.asarray(trace.ambient_temp_degc, dtype=float)))
        speed = np.asarray(trace.engine_speed_rad_per_s, dtype=float)
        return cls(trace, ExternalSeries(v, delta, ambient, braking_power_w(trace), speed))

    def __len__(self) -> int:
        return len(self.trace)

    @property
    def time_s(self) -> np.ndarray:
        return self.trace.time_s

    @property
    def distance_m(self) -> np.ndarray:
        return np.asarray(self.trace.distance_m, dtype=float)

    @property
    def ambient_degc(self) -> np.ndarray:
        return np.asarray(self.trace.ambient_temp_degc, dtype=float)

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0] + (self.time_s[1] - self.time_s[0]))

    def sample(self, k: int) -> VehicleSample:
        return VehicleSample.from_trace(self.trace, k)

    def slice(self, start: int, stop: int) -> 'RoadData':  # noqa: A003 - public name, kept
        """
        Samples start..stop-1, time counted from the first.

        The distance stays the route's, where the map forecaster finds the truck.
        """
        return RoadData.from_trace(self.trace.slice(start, stop))


def _resample(trace: VehicleTrace, step_s: float) -> VehicleTrace:
    """
    The trace on a uniform grid of step_s from its first sample.
    Continuous signals interpolated, the fuel flag and the ambient held; the trace itself when it is
    on that grid already.
    """
    t = np.asarray(trace.time_s, dtype=float)
    if len(t) > 1 and np.allclose(np.diff(t), step_s, rtol=1e-9, atol=1e-9):
        return trace
    grid = t[0] + np.arange(0.0, t[-1] - t[0] + 0.5 * step_s, step_s)
    idx = np.clip(np.searchsorted(t, grid, side='right') - 1, 0, len(t) - 1)
    cols = {}
    for name, values in trace.as_dict().items():
        values = np.asarray(values, dtype=float)
        cols[name] = (values[idx] if name in ('fuel_injected', 'ambient_temp_degc', 'gear')
                      else np.interp(grid, t, values))
    cols['time_s'] = grid
    return VehicleTrace(route_name=trace.route_name, **cols)


def read_road(path, step_s: float = 1.0) -> RoadData:
    """A road bag (aux_common.road_bag) on the controller's grid of step_s."""
    from aux_common.bagio import BagError
    from aux_common.road_bag import read_road_bag
    path = pathlib.Path(path)
    if not path.exists():
        raise RouteError(f'{path}: road bag not found')
    try:
        bag = read_road_bag(path)
    except BagError as exc:
        raise RouteError(str(exc)) from None
    if len(bag.trace) < 2:
        raise RouteError(f'{path}: needs at least 2 messages on vehicle/state, found {len(bag.trace)}')
    trace = bag.trace
    if not np.all(np.isfinite(trace.electrical_load_w)):
        raise RouteError(f'{path}: vehicle/external_variables missing for some vehicle states (v4 unknown)')
    speed = np.asarray(trace.engine_speed_rad_per_s, dtype=float)
    if not np.all(np.isfinite(speed)) or np.any(speed < 0):
        raise RouteError(f'{path}: vehicle/state engine_speed_rad_per_s is not finite and >= 0 everywhere')
    return RoadData.from_trace(_resample(trace, step_s))


def road_from_route(name: str, ambient_degc: float = 20.0) -> RoadData:
    """A bundled route (or route file) driven by the truck's simulation."""
    from aux_truck.routes import load_route
    from aux_truck.simulation import simulate_route
    return RoadData.from_trace(simulate_route(load_route(name), ambient_temp_degc=ambient_degc))


# ------------------------------------------------------------------------------------------------
# Prediction sources: (k, t_s) -> Prediction or None

def oracle_predictions(road: RoadData, n_steps: int):
    """
    The road's own future (exact knowledge) as predictions, with the road's engine speed.
    Past the end of the route fuel is assumed injected (delta = 1), so the controller cannot bank on
    free charging after arrival; the engine speed is held at its last value.
    """
    def predict(k: int, t_s: float) -> Prediction:
        return Prediction(t_s, road.external.window(k, n_steps, pad_delta=1.0), 'oracle')
    return predict


class MapPredictions:
    """
    Predictions from aux_predictor's map forecast (a ``Forecaster``) from the true position and speed.

    On the controller's grid, with the engine speed of the forecast drive; past the end of the route
    the last sample is held with fuel injected and the end marked (ExternalSeries.end_step).

    ``estimate_mass`` (default on, as the predictor node's parameter of that name): before each forecast
    the road's vehicle states since the last one (the fields VehicleState carries) go into an
    aux_predictor ``MassEstimator`` on the forecaster's assumed vehicle, and the forecaster simulates
    with its estimate once it is trusted (``MassEstimate.mass_for_forecast_kg``, as the predictor does);
    off, the forecaster is never told a mass. ``mass_in_use_kg`` keeps (t_s, mass or NaN: the
    assumed) of each forecast; ``mass_summary()`` the estimate's figures for the run's summary.
    """

    def __init__(self, road: RoadData, route, step_s: float, n_steps: int, forecaster=None,
                 estimate_mass: bool = True, mass_config=None):
        if forecaster is None:
            from aux_predictor.forecast import MapForecaster
            forecaster = MapForecaster(route, dt_s=step_s)
        self.road, self.forecaster, self.n_steps = road, forecaster, int(n_steps)
        self.grid = np.arange(n_steps) * step_s
        self.mass_estimator = None
        if estimate_mass:
            vehicle = forecaster.assumed_vehicle()
            if vehicle is not None:      # a stand-in simulation without a vehicle has no mass to set
                from aux_predictor.mass_estimation import MassEstimator
                self.mass_estimator = MassEstimator(vehicle, config=mass_config)
        self._fed = 0                    # road samples given to the estimator so far
        self.mass_in_use_kg: list[tuple[float, float]] = []

    def __call__(self, k: int, t_s: float) -> Prediction | None:
        from aux_common.interfaces import ForecastError, ForecastStart
        road, forecaster, n_steps = self.road, self.forecaster, self.n_steps
        if self.mass_estimator is not None:
            self.mass_estimator.update_from_trace(road.trace, self._fed, k + 1)
            self._fed = max(self._fed, k + 1)
            mass = self.mass_estimator.estimate().mass_for_forecast_kg
            forecaster.set_mass_kg(mass)
            self.mass_in_use_kg.append((float(t_s), np.nan if mass is None else float(mass)))
        ambient = road.external.ambient_degc
        start = ForecastStart(stamp_s=t_s,
                              distance_m=float(np.clip(road.distance_m[k], 0.0, forecaster.route.length_m)),
                              speed_mps=max(float(road.trace.speed_mps[k]), 0.0), ambient_temp_degc=ambient,
                              time_s=float(road.time_s[k]))
        try:
            fc = forecaster.forecast(self.grid, start)
        except ForecastError:
            return None   # the controller reports 'no prediction' and falls back
        v, delta = fc.external_variables()
        data = ExternalSeries(v, delta, ambient, engine_speed_rad_per_s=fc.engine_speed_rad_per_s)
        # a forecast shorter than the horizon ends with the route: held, fuel injected, end_step marked
        data = data.window(0, n_steps, pad_delta=1.0 if len(delta) < n_steps else None)
        return Prediction(t_s, data,
                          'map', float(fc.confidence), float(fc.trusted_horizon_s))

    def mass_summary(self) -> dict | None:
        """The estimate at the end and since when the forecasts used it (None: not estimated)."""
        if self.mass_estimator is None:
            return None
        est = self.mass_estimator.estimate()
        used = [(t, m) for t, m in self.mass_in_use_kg if np.isfinite(m)]
        first_s = used[0][0] if used else None
        k_first = None if first_s is None else int(np.searchsorted(self.road.time_s, first_s - 1e-9))
        return {'assumed_kg': float(self.mass_estimator.prior_mass_kg), 'mass_kg': est.mass_kg, 'std_kg': est.std_kg,
                'windows': est.n_samples, 'states': est.n_states, 'trusted': est.trusted,
                'forecasts': len(self.mass_in_use_kg), 'forecasts_with_estimate': len(used),
                'in_use_from_s': first_s,
                'in_use_from_m': None if k_first is None else float(self.road.distance_m[k_first]),
                'in_use_kg': {'min': min(m for _, m in used), 'max': max(m for _, m in used)} if used else None}


def map_predictions(road: RoadData, route, step_s: float, n_steps: int, forecaster=None,
                    estimate_mass: bool = True, mass_config=None) -> MapPredictions:
    """The map predictions as a (k, t_s) -> Prediction or None source (MapPredictions)."""
    return MapPredictions(road, route, step_s, n_steps, forecaster, estimate_mass, mass_config)


# ------------------------------------------------------------------------------------------------
# The loop

# u1..u3: what the plant ran (after its pump floor, clutch and limits); command_u1..u3: what the controller
# commanded (NaN for the traditional truck, as its node publishes), which the results bag's controller/command holds
SERIES = ('coolant_temp_degc', 'soc', 'u1', 'u2', 'u3', 'command_u1', 'command_u2', 'command_u3', 'pump_w', 'fan_w',
          'generator_w', 'generator_input_w', 'engine_aux_w', 'energy_j', 'fallback')


def simulate(road: RoadData, plant: PlantModel, controller: Controller, step_s: float, predict=None,
             prediction_period_s: float = 10.0, x0=(85.0, 0.55), record: bool = True, progress=None) -> dict:
    """
    Run the loop over the road.
    Returns the series (the state seen before each step and the step's outputs), the modes and
    statuses, the solve times and the final state. ``progress(done, total, t_s)``, if given, is
    called after every step.
    """
    n = len(road)
    every = max(1, int(round(prediction_period_s / step_s)))
    coolant0, soc0 = x0
    plant.reset(coolant0, soc0, float(road.ambient_degc[0]))
    temp, soc = coolant0, soc0
    cols = {k: np.zeros(n) for k in SERIES}
    modes, statuses, outputs = [], [], []
    amb = road.external.ambient_degc
    v4 = road.external.v[:, V4]
    pred = None
    out = None
    for k in range(n):
        t = k * step_s
        snap = PlantSnapshot(t, temp, soc, amb, float(v4[k]))
        if predict is not None and controller.uses_prediction and k % every == 0:
            pred = predict(k, t)
        n_solves = len(controller.solve_times_s)
        status = controller.update(t, snap, pred)
        solved = len(controller.solve_times_s) > n_solves
        cmd = controller.command_at(t, snap)
        mode = 'traditional' if cmd is None else cmd.mode
        out = plant.step(step_s, road.sample(k), None if cmd is None else (cmd.pump_speed, cmd.fan_speed,
                                                                           cmd.generator_power))
        cols['coolant_temp_degc'][k], cols['soc'][k] = temp, soc
        cols['u1'][k], cols['u2'][k], cols['u3'][k] = out.pump_speed, out.fan_speed, out.generator_command
        cols['command_u1'][k], cols['command_u2'][k], cols['command_u3'][k] = (
            (math.nan,) * 3 if cmd is None else (cmd.pump_speed, cmd.fan_speed, cmd.generator_power))
        cols['pump_w'][k], cols['fan_w'][k] = out.pump_power_w, out.fan_power_w
        cols['generator_w'][k], cols['generator_input_w'][k] = out.generator_power_w, out.generator_input_power_w
        cols['engine_aux_w'][k], cols['energy_j'][k] = out.aux_power_from_engine_w, out.energy_from_engine_j
        cols['fallback'][k] = float(mode == 'fallback')
        temp, soc = out.coolant_temp_degc, out.soc
        if record:
            modes.append(mode)
            statuses.append(dict(dataclasses.asdict(status), solved=solved))
            outputs.append(out)
        if progress is not None:
            progress(k + 1, n, t + step_s)
    cols['time_s'] = np.arange(n) * step_s
    cols['delta'] = road.external.delta.copy()
    return {'series': cols, 'modes': modes, 'statuses': statuses, 'outputs': outputs_as_arrays(outputs),
            'solve_times_s': list(controller.solve_times_s), 'final': (temp, soc),
            'energy_j': out.energy_from_engine_j if out is not None else 0.0}


def outputs_as_arrays(outputs) -> dict:
    """The PlantOutput of each step as {field: array} (drive_variant and fallback_reason as lists)."""
    if not outputs:
        return {}
    names = [f.name for f in dataclasses.fields(outputs[0])]
    return {name: ([getattr(o, name) for o in outputs] if name in ('drive_variant', 'fallback_reason')
                   else np.array([getattr(o, name) for o in outputs])) for name in names}


def run_closed_loop(road: RoadData, controller_name: str, settings: ControllerSettings,
                    params: ControlModelParams | None = None, predictor: str = 'oracle',
                    x0=None, fault=None, clairvoyant_step_s: float | None = None,
                    record: bool = True, plant: str = 'model', clairvoyant_replan_s: float | None = None,
                    map_route=None, prediction_period_s: float = 10.0, plant_params=None,
                    electrical: str | None = None, reuse_solver: bool = False, forecaster=None,
                    progress=None, estimate_mass: bool = True, mass_config=None) -> dict:
    """
    Simulate the route; returns {'summary': JSON dict, 'series': arrays, ...}.

    ``plant``: 'truth' (params default to the constants fitted to it) or 'model' (the stand-in, params
    default to ControlModelParams() and its generator rating). x0 = (coolant degC, soc).
    ``plant_params``: the truth plant's parameters (an aux_plant PlantParams or a parameter file) for
    another electrical architecture; None: the shipped file of the controller's drive variant. Its
    variant must be the one the controller drives.
    ``electrical``: an electrical variant (name or file, aux_common.config) for the plant and the
    controller alike; None: the controller setting ``electrical`` (truth plant) or none (model plant).
    ``reuse_solver``: the optimal controller's solver is this process's one of its formulation
    (aux_controller.factory.shared_solver), built once for many runs; the same results.
    ``forecaster``: with predictor 'map', the map forecaster to use (default: aux_predictor's
    MapForecaster on map_route with its defaults). ``estimate_mass`` (default on, as the predictor node)
    and ``mass_config`` (an aux_predictor MassConfig; None: its defaults): with predictor 'map', the
    forecaster simulates at the online mass estimate once trusted (MapPredictions); the summary's
    ``mass_estimate`` holds its figures.
    ``progress(done, total, t_s)``: called after every simulated step (simulate).
    """
    from aux_controller.factory import apply_electrical, build_controller, fitted_model
    from aux_truck.cold_running import summary_arguments
    if plant not in ('truth', 'model'):
        raise ValueError(f"plant must be 'truth' or 'model', got {plant!r}")
    if predictor not in ('oracle', 'map'):
        raise ValueError(f"predictor must be 'oracle' or 'map', got {predictor!r}")
    if plant == 'truth':
        params = params or fitted_model()
    else:
        if params is None:
            params = ControlModelParams()
            settings = settings.replace(generator_max_power_w=DEFAULT_GENERATOR_MAX_POWER_W)
    if electrical is None:
        electrical = settings.problem.electrical if plant == 'truth' else ''
    settings, params = apply_electrical(settings, params, electrical)
    settings = settings.replace(electrical=electrical)
    s = settings
    h = s.problem.step_s
    if clairvoyant_replan_s is None:
        clairvoyant_replan_s = 600.0 if plant == 'truth' else 0.0
    ctrl = build_controller(controller_name, s, params, fault=fault, route=road.external,
                            clairvoyant_step_s=clairvoyant_step_s, clairvoyant_replan_s=clairvoyant_replan_s or None,
                            reuse_solver=reuse_solver)
    if plant_params is not None and plant != 'truth':
        raise ValueError("plant_params are the truth plant's; use plant='truth'")
    if plant == 'truth':
        from aux_plant.plant import Plant
        from aux_plant.plant_params import load_plant_params
        pl = Plant(load_plant_params(ctrl.drive_variant, electrical=electrical or None) if plant_params is None
                   else plant_params)
        if pl.variant != ctrl.drive_variant:
            raise ValueError(f'plant parameters of the {pl.variant} plant given for {controller_name}, which drives '
                             f'the {ctrl.drive_variant} plant')
        label = 'aux_plant.plant.Plant (truth model)'
    else:
        from aux_bringup.model_plant import ModelPlant
        pl, label = ModelPlant(params, s, ctrl.drive_variant), 'STAND-IN: control model (1)'
    # the predictions' length: the horizon, and with terminal_soc_value 'lookahead' or 'threshold' the look-ahead
    n_predicted = int(round(s.problem.prediction_horizon_s / h))
    if predictor == 'map':
        if map_route is None:
            raise ValueError("--predictor map needs the route (the road bag's route/profile or --route)")
        predict = map_predictions(road, map_route, h, n_predicted, forecaster=forecaster,
                                  estimate_mass=estimate_mass, mass_config=mass_config)
    else:
        predict = oracle_predictions(road, n_predicted)
    coolant0, soc0 = (85.0, 0.55) if x0 is None else x0
    try:
        run = simulate(road, pl, ctrl, h, predict, prediction_period_s, (coolant0, soc0), record, progress)
    finally:
        if hasattr(ctrl, 'close'):   # a solve started ahead, and its worker thread
            ctrl.close()
    cols = run['series']
    inputs = {'controller': controller_name, 'solver': s.solver.method if controller_name == 'optimal' else None,
              'predictor': predictor if controller_name == 'optimal' else None,
              'estimate_mass': bool(estimate_mass) if controller_name == 'optimal' and predictor == 'map' else None,
              'horizon_s': s.problem.horizon_s, 'control_horizon_s': s.supervision.control_horizon_s, 'step_s': h,
              'plant': label, 'drive_variant': ctrl.drive_variant, 'electrical': electrical,
              'initial_coolant_temp_degc': coolant0,
              'initial_soc': soc0, 'settings': s.parameters(), 'model_constants': dataclasses.asdict(params)}
    p = s.problem
    summary = summarize_run(cols['time_s'], road.distance_m, cols['coolant_temp_degc'], cols['soc'], cols['energy_j'],
                            cols['fallback'] > 0.5, run['solve_times_s'], (p.coolant_min_degc, p.coolant_max_degc),
                            (p.soc_min, p.soc_max), inputs, coolant_side=coolant_side_series(run['outputs'], pl),
                            aux_power_w=cols['engine_aux_w'],
                            fuel_injected=road.external.delta, braking_power_w=braking_power_w(road.trace),
                            **summary_arguments(road.trace.engine_speed_rad_per_s, cols['coolant_temp_degc']))
    summary['braking_power_source'] = ('retarder + service brakes' if np.all(np.isfinite(road.trace.brake_power_w))
                                       else 'retarder only (no service-brake power in the road bag)')
    # extras: the buffer's charge left at the end, and the energies plus the engine energy to bring the buffer
    # back to its initial charge, and the headline: that energy plus the cold-running friction
    from aux_bringup.results import soc_correction
    summary.update(soc_correction(summary, soc0, float(run['final'][1]), pl.buffer_capacity_j, p.generator_efficiency))
    if predictor == 'map' and controller_name == 'optimal':
        summary['mass_estimate'] = predict.mass_summary()   # extra: None when not estimated
    if getattr(ctrl, 'bound', None) is not None:
        summary['clairvoyant_bound'] = ctrl.bound   # extra: the whole-route optimum on model (1) (doc/controller.md, 9)
    if plant == 'truth' and record:
        summary['electrical'] = electrical_operating_points(pl, road, run['outputs'], h)
    return {'summary': summary, 'series': cols, 'modes': run['modes'], 'statuses': run['statuses'],
            'outputs': run['outputs'], 'road': road, 'drive_variant': ctrl.drive_variant,
            'initial_state': (coolant0, soc0), 'solve_times_s': run['solve_times_s'],
            'bound': getattr(ctrl, 'bound', None),
            'solves_ahead': (getattr(ctrl, 'ahead_taken', 0), getattr(ctrl, 'ahead_discarded', 0),
                             getattr(ctrl, 'ahead_wait_s', 0.0), getattr(ctrl, 'ahead_solve_s', 0.0))}


def coolant_side_series(outputs: dict, plant) -> dict | None:
    """The coolant-side arrays summarize_run reports (None when the plant has no coolant side)."""
    if not outputs or 'engine_coolant_rise_k' not in outputs or not hasattr(plant, 'cooling'):
        return None
    refused = np.asarray(outputs['service_brake_power_w'], dtype=float)
    derating = np.asarray(outputs['retarder_derating'], dtype=float)
    oil_share = np.divide(np.asarray(outputs['retarder_oil_derating'], dtype=float), derating,
                          out=np.zeros_like(derating), where=derating > 1e-9)
    return {'rise_k': outputs['engine_coolant_rise_k'], 'rise_limit_k': plant.params['engine.max_coolant_rise_k'],
            'flow_kg_per_s': outputs['coolant_flow_kg_per_s'],
            'flow_floor_kg_per_s': outputs['coolant_flow_floor_kg_per_s'],
            'retarder_refused_w': refused, 'retarder_oil_refused_w': refused * np.minimum(oil_share, 1.0)}


def braking_power_w(trace: VehicleTrace) -> np.ndarray:
    """
    [W] the power the vehicle dissipates in brakes: retarder + service brakes (the physical ledger's free part).
    A road bag carries no service-brake power (aux_msgs/VehicleState has no such field): there the
    retarder's alone, a lower bound (long-haul braking is mostly the retarder's, doc/sources.md).
    """
    service = np.asarray(trace.brake_power_w, dtype=float)
    return np.asarray(trace.retarder_power_w, dtype=float) + np.where(np.isfinite(service), service, 0.0)


def electrical_operating_points(plant, road: RoadData, outputs: dict, step_s: float) -> dict:
    """
    The electrical operating points of a truth-plant run.
    Generator power against its rating at the engine speed, bus currents at the variant's voltage,
    buffer power against its limits, time at a limit and unserved energy.
    """
    from aux_common.config import load_electrical_variant
    from aux_plant.plant import drive_split
    p = plant.params
    name = p.electrical or ''
    voltage = load_electrical_variant(name)['bus.voltage_v'] if name else float('nan')
    gen = np.asarray(outputs['generator_power_w'], dtype=float)
    rated = np.asarray(plant.electrical.generator.available_power_w(road.trace.engine_speed_rad_per_s), dtype=float)
    buf = np.asarray(outputs['buffer_power_w'], dtype=float)
    chg, dis = p['buffer.charge_power_max_w'], p['buffer.discharge_power_max_w']
    at_rating = gen >= rated - 1.0
    on_bus, _ = drive_split(p, np.asarray(outputs['pump_power_w'], dtype=float),
                            np.asarray(outputs['fan_power_w'], dtype=float))
    return {
        'variant': name or 'plant file', 'bus_voltage_v': voltage,
        'generator_max_power_w': float(plant.generator_max_power_w),
        'generator_power_w': {'mean': float(gen.mean()), 'max': float(gen.max())},
        'generator_rating_at_speed_w': {'min': float(rated.min()), 'median': float(np.median(rated))},
        'generator_at_rating_s': float(step_s * np.count_nonzero(at_rating & (rated > 0))),
        'generator_current_a': {'max': float(gen.max() / voltage) if name else None},
        'pump_fan_current_a': {'max': float(np.max(on_bus) / voltage) if name else None},
        'buffer_power_w': {'min': float(buf.min()), 'max': float(buf.max()),
                           'charge_limit': float(chg), 'discharge_limit': float(-dis)},
        'buffer_at_power_limit_s': float(step_s * np.count_nonzero((buf >= chg - 1.0) | (buf <= -dis + 1.0))),
        'generator_overridden_s': float(step_s * np.count_nonzero(np.asarray(outputs['generator_overridden']))),
        'unserved_energy_kwh': float(np.sum(outputs['unserved_power_w']) * step_s / 3.6e6),
    }


def write_run_bag(out_dir, run: dict, wall_times: bool = True) -> None:
    """The run's results bag (aux_common.results_bag): vehicle states, plant states, commands, statuses."""
    from aux_common.results_bag import write_results_bag
    c = run['series']
    write_results_bag(out_dir, run['road'].trace, run['outputs'], run['drive_variant'], run['initial_state'],
                      commands=np.column_stack([c['command_u1'], c['command_u2'], c['command_u3']]), modes=run['modes'],
                      statuses=run['statuses'], wall_times=wall_times)


def dump_json(summary: dict, path) -> None:
    pathlib.Path(path).write_text(json.dumps(summary, indent=2, default=float))
