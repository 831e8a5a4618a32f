"""Closed loop in one process: road bag -> prediction -> controller -> plant, and the run's figures.

The plant: ``plant='truth'`` (default) is ``aux_plant.plant.Plant``, the cooling + electrical truth
model (electric variant for optimal, rule_based and clairvoyant, mechanical variant for
traditional), and the controller uses the control-model constants fitted to it
(``src/aux_plant/config/control_model.yaml``) and its generator rating. ``plant='model'`` is a
STAND-IN: the control-design model (1) itself (``ModelPlant``, the controller against its own
model), with a mechanical variant built from ``aux_plant.components``.

Energy from the engine counts pump + fan + generator mechanical power while delta = 1, for every
controller alike (the paper's lowest plot of Figures 14-15): in the electric variant only the
generator takes power from the engine (u3 P_gen / eta_gen); in the mechanical variant the pump, the
fan with its clutch slip and the generator.
"""
from __future__ import annotations

import dataclasses
import json
import math
import pathlib

import numpy as np

from aux_plant.components import ViscousClutch
from aux_plant.control_model import ControlModelParams
from aux_plant.run_summary import summarize_run
from aux_controller.baselines import PlantSnapshot, RuleBasedController, TraditionalController
from aux_controller.ocp import HorizonData, step_function
from aux_controller.receding_horizon import FaultInjection, OptimalController, Prediction
from aux_controller.settings import ControllerSettings

ENGINE_MAX_SPEED_RAD_PER_S = 2100 * 2 * math.pi / 60   # [rad/s] end of the VECTO fuel map (physics.md)
PUMP_MAX_POWER_W = 2.0e3      # [W] consistent with ControlModelParams.c10 default (estimate)
FAN_MAX_POWER_W = 12.0e3      # [W] consistent with ControlModelParams.c11 default (estimate)
FAN_DRIVE_RATIO = 1.3         # [-] fan input / engine speed in the mechanical truck (estimate)


class RouteError(ValueError):
    """A road bag that lacks what the closed loop needs."""


@dataclasses.dataclass(frozen=True)
class RoadData:
    """The road bag resampled to the controller grid."""

    time_s: np.ndarray
    data: HorizonData               # true external variables (v1..v4, delta, ambient)
    engine_speed_rad_per_s: np.ndarray
    distance_m: np.ndarray
    ambient_degc: np.ndarray
    samples: dict | None = None     # aux_plant.plant.SAMPLE_FIELDS -> arrays (for the truth plant)

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0] + (self.time_s[1] - self.time_s[0]))


def read_road_bag(path, step_s: float = 1.0) -> RoadData:
    """Read ``vehicle/external_variables`` and ``vehicle/state`` from a road bag onto a uniform grid."""
    from aux_plant.bagio import BagError, read_messages, stamp_ns
    path = pathlib.Path(path)
    if not path.exists():
        raise RouteError(f'{path}: road bag not found')
    ext, veh = [], []
    try:
        for topic, t_ns, msg in read_messages(path, ['vehicle/external_variables', 'vehicle/state']):
            if topic == 'vehicle/external_variables':
                ext.append((stamp_ns(msg) * 1e-9, msg.v1_heat_to_coolant_w, msg.v2_charge_air_heat_w,
                            msg.v3_vehicle_speed_mps, msg.v4_electrical_load_w, float(msg.fuel_injected),
                            msg.ambient_temp_degc))
            else:
                veh.append((stamp_ns(msg) * 1e-9, msg.engine_speed_rad_per_s, msg.distance_m, msg.speed_mps,
                            msg.engine_heat_to_coolant_w, msg.retarder_heat_w, msg.charge_air_heat_w,
                            float(msg.fuel_injected)))
    except BagError as exc:
        raise RouteError(str(exc)) from None
    if len(ext) < 2:
        raise RouteError(f'{path}: needs at least 2 messages on vehicle/external_variables, found {len(ext)}')
    e = np.array(ext, dtype=float)
    e = e[np.argsort(e[:, 0], kind='stable')]
    t0 = e[0, 0]
    # (on relative times: at 1.7e9 s a 1e-9 margin is below float resolution and the last sample was lost)
    grid = t0 + np.arange(0.0, e[-1, 0] - t0 + 0.5 * step_s, step_s)
    cols = [np.interp(grid, e[:, 0], e[:, i]) for i in range(1, 5)]
    # delta and ambient: zero-order hold (index of the last sample at or before each grid time).
    idx = np.clip(np.searchsorted(e[:, 0], grid, side='right') - 1, 0, len(e) - 1)
    delta = (e[idx, 5] > 0.5).astype(float)
    ambient = e[idx, 6]
    samples = None
    if veh:
        vs = np.array(veh, dtype=float)
        vs = vs[np.argsort(vs[:, 0], kind='stable')]
        speed = np.interp(grid, vs[:, 0], vs[:, 1])
        dist = np.interp(grid, vs[:, 0], vs[:, 2])
        vidx = np.clip(np.searchsorted(vs[:, 0], grid, side='right') - 1, 0, len(vs) - 1)
        samples = {
            'speed_mps': np.interp(grid, vs[:, 0], vs[:, 3]),
            'engine_speed_rad_per_s': speed,
            'engine_heat_to_coolant_w': np.interp(grid, vs[:, 0], vs[:, 4]),
            'retarder_heat_w': np.interp(grid, vs[:, 0], vs[:, 5]),
            'charge_air_heat_w': np.interp(grid, vs[:, 0], vs[:, 6]),
            'fuel_injected': vs[vidx, 7] > 0.5,
            'ambient_temp_degc': ambient,
            'electrical_load_w': cols[3],
        }
    else:
        speed = np.full(len(grid), np.nan)
        dist = np.concatenate([[0.0], np.cumsum(cols[2][:-1] * step_s)])
    if not np.all(np.isfinite(np.column_stack(cols))):
        raise RouteError(f'{path}: non-finite external variables')
    data = HorizonData(np.column_stack(cols), delta, float(np.mean(ambient)))
    return RoadData(grid - t0, data, speed, dist, ambient, samples)


def road_from_trace(trace) -> RoadData:
    """RoadData straight from a VehicleTrace (aux_plant.vehicle.simulate_route), no bag needed."""
    from aux_plant.trace import external_variables
    v, delta = external_variables(trace)
    amb = np.asarray(trace.ambient_temp_degc, dtype=float)
    samples = {name: np.asarray(getattr(trace, name)) for name in
               ('speed_mps', 'engine_speed_rad_per_s', 'engine_heat_to_coolant_w', 'retarder_heat_w',
                'charge_air_heat_w', 'ambient_temp_degc', 'electrical_load_w')}
    samples['fuel_injected'] = np.asarray(trace.fuel_injected) > 0.5
    t = np.asarray(trace.time_s, dtype=float)
    return RoadData(t - t[0], HorizonData(v, delta, float(np.mean(amb))), samples['engine_speed_rad_per_s'],
                    np.asarray(trace.distance_m, dtype=float), amb, samples)


def road_from_route(name: str, ambient_degc: float = 20.0) -> RoadData:
    """Simulate a bundled route (aux_plant.routes) with the vehicle model and return its RoadData."""
    from aux_plant.routes import load_route
    from aux_plant.vehicle import simulate_route
    return road_from_trace(simulate_route(load_route(name), ambient_temp_degc=ambient_degc))


class ModelPlant:
    """STAND-IN plant: model (1) on a 1 s step (CasADi RK4), electric or mechanical variant."""

    def __init__(self, params: ControlModelParams, settings: ControllerSettings, variant: str = 'electric',
                 clutch: ViscousClutch | None = None):
        if variant not in ('electric', 'mechanical'):
            raise ValueError(f"plant variant must be 'electric' or 'mechanical', got {variant!r}")
        self.variant = variant
        self.params, self.settings = params, settings
        mech = dataclasses.replace(params, c10=0.0, c11=0.0)   # pump and fan off the buffer
        self.F = step_function(params if variant == 'electric' else mech, settings.step_s)
        self.clutch = clutch or ViscousClutch()
        self.engagement = 0.0

    def mechanical_inputs(self, coolant_degc: float, engine_speed: float):
        """Pump at engine speed; fan through the viscous clutch (engagement lags the temperature)."""
        n = float(np.clip(engine_speed / ENGINE_MAX_SPEED_RAD_PER_S, 0.0, 1.0)) if math.isfinite(engine_speed) else 0.5
        self.engagement = self.clutch.step_engagement(self.engagement, coolant_degc, self.settings.step_s)
        ratio = float(self.clutch.speed_ratio(self.engagement))
        u1 = max(n, self.settings.pump_min)
        u2 = max(min(n * FAN_DRIVE_RATIO * ratio, 1.0), self.settings.fan_min)
        fan_in_w = FAN_MAX_POWER_W * u2 ** 3 / ratio     # clutch: equal torques, P_in = P_fan / ratio
        return u1, u2, PUMP_MAX_POWER_W * u1 ** 3, fan_in_w

    def step(self, x, u, v):
        return np.array(self.F(x, u, v)).ravel()


class _ModelPlantAdapter:
    """Stand-in plant behind the shape the loop uses: reset(coolant, soc), step(k, command)."""

    label = 'STAND-IN: control model (1)'

    def __init__(self, road: RoadData, params, settings, variant):
        self.road, self.params, self.settings = road, params, settings
        self.plant = ModelPlant(params, settings, variant)
        self.amb = road.data.ambient_degc

    def reset(self, coolant_degc, soc):
        self.x = np.array([coolant_degc - self.amb, soc], dtype=float)

    def observe(self):
        return self.x[0] + self.amb, self.x[1]

    def step(self, k, cmd):
        s, p, data = self.settings, self.params, self.road.data
        if cmd is None:
            u1, u2, pump_w, fan_w = self.plant.mechanical_inputs(self.x[0] + self.amb, self.road.engine_speed_rad_per_s[k])
            u3 = float(np.clip(p.c9 * data.v[k, 3] / p.c8, 0.0, 1.0))   # regulator: supplies the load
            engine_pump_fan_w = pump_w + fan_w
        else:
            u1, u2, u3 = cmd
            pump_w, fan_w = PUMP_MAX_POWER_W * u1 ** 3, FAN_MAX_POWER_W * u2 ** 3
            engine_pump_fan_w = 0.0
        gen_w = u3 * s.generator_max_power_w
        gen_in_w = gen_w / s.generator_efficiency
        self.x = self.plant.step(self.x, np.array([u1, u2, u3]), data.v[k])
        return dict(u1=u1, u2=u2, u3=u3, pump_w=pump_w, fan_w=fan_w, generator_w=gen_w,
                    generator_input_w=gen_in_w, engine_aux_w=engine_pump_fan_w + gen_in_w)


class _TruthPlantAdapter:
    """aux_plant.plant.Plant (the truth model) behind the same shape."""

    label = 'aux_plant.plant.Plant (truth model)'

    def __init__(self, road: RoadData, variant: str, step_s: float):
        from aux_plant.plant import Plant, VehicleSample
        if road.samples is None:
            raise RouteError('the truth plant needs vehicle/state in the road bag (engine speed, heat flows)')
        self.road, self.step_s = road, step_s
        self.plant = Plant(variant)
        self.Sample = VehicleSample
        self.max_gen_w = self.plant.params['generator.max_power_w']

    def reset(self, coolant_degc, soc):
        self.plant.reset(coolant_degc, soc, float(self.road.ambient_degc[0]))
        self._obs = (coolant_degc, soc)

    def observe(self):
        return self._obs

    def step(self, k, cmd):
        smp = self.road.samples
        sample = self.Sample(**{name: (bool(smp[name][k]) if name == 'fuel_injected' else float(smp[name][k]))
                                for name in smp})
        out = self.plant.step(self.step_s, sample, cmd)
        self._obs = (out.coolant_temp_degc, out.soc)
        return dict(u1=out.pump_speed, u2=out.fan_speed, u3=out.generator_power_w / self.max_gen_w,
                    pump_w=out.pump_power_w, fan_w=out.fan_power_w, generator_w=out.generator_power_w,
                    generator_input_w=out.generator_input_power_w, engine_aux_w=out.aux_power_from_engine_w)


def _map_prediction(forecaster, road: RoadData, k: int, t: float, grid, ambient: float) -> Prediction:
    from aux_predictor.forecast import ForecastError, ForecastStart
    speed = float(road.samples['speed_mps'][k]) if road.samples is not None else float(road.data.v[k, 2])
    start = ForecastStart(stamp_s=t, distance_m=float(np.clip(road.distance_m[k], 0.0, forecaster.route.length_m)),
                          speed_mps=max(speed, 0.0), ambient_temp_degc=ambient, time_s=float(road.time_s[k]))
    try:
        fc = forecaster.forecast(grid, start)
    except ForecastError:
        return None   # the controller reports 'no prediction' and falls back
    v, delta = fc.external_variables()
    n = len(grid)
    if len(delta) < n:   # past the end of the route: hold, fuel assumed injected
        pad = n - len(delta)
        v = np.vstack([v, np.tile(v[-1], (pad, 1))])
        delta = np.concatenate([delta, np.ones(pad)])
    return Prediction(t, HorizonData(v[:n], delta[:n], ambient), 'map', float(fc.confidence))


def fitted_control_model() -> ControlModelParams:
    """The control-model constants fitted to the truth plant (aux_plant config/control_model.yaml)."""
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(pathlib.Path(get_package_share_directory('aux_plant')) / 'config' / 'control_model.yaml')
    except Exception:  # noqa: BLE001 - not installed: the source tree
        pass
    import aux_plant
    candidates.append(pathlib.Path(aux_plant.__file__).resolve().parent.parent / 'config' / 'control_model.yaml')
    for path in candidates:
        if path.is_file():
            return ControlModelParams.from_yaml(path)
    raise RouteError('cannot find aux_plant config/control_model.yaml (the fitted control-model constants)')


def truth_settings(settings: ControllerSettings) -> ControllerSettings:
    """Settings consistent with the truth plant: its generator rating (u3 = 1)."""
    from aux_plant.plant_params import load_plant_params
    p = load_plant_params('electric')
    return settings.replace(generator_max_power_w=float(p['generator.max_power_w']))


def run_closed_loop(road: RoadData, controller_name: str, settings: ControllerSettings,
                    params: ControlModelParams | None = None, predictor: str = 'oracle',
                    x0=None, fault: FaultInjection | None = None, clairvoyant_step_s: float = 5.0,
                    record: bool = True, plant: str = 'model', clairvoyant_replan_s: float | None = None,
                    map_route=None, prediction_period_s: float = 10.0) -> dict:
    """Simulate the route; returns {'summary': JSON dict, 'series': arrays, ...}.

    ``plant``: 'truth' (aux_plant.plant.Plant; params default to the fitted constants) or 'model'
    (the stand-in, params default to ControlModelParams()). x0 = (coolant degC, soc)."""
    if plant not in ('truth', 'model'):
        raise ValueError(f"plant must be 'truth' or 'model', got {plant!r}")
    if plant == 'truth':
        params = params or fitted_control_model()
        settings = truth_settings(settings)
    params = params or ControlModelParams()
    data = road.data
    n = len(data)
    h = settings.step_s
    if predictor not in ('oracle', 'map'):
        raise ValueError(f"predictor must be 'oracle' or 'map', got {predictor!r}")
    forecaster = None
    if predictor == 'map':
        # aux_predictor's map forecast (vehicle + driver simulation on the digital map) from the true
        # position and speed (map matching of GPS fixes is the predictor node's business), made every
        # prediction_period_s and used by the controller from its stamp on.
        if map_route is None:
            raise ValueError('--predictor map needs the route (the road bag\'s route/profile or --route)')
        from aux_predictor.forecast import MapForecaster
        forecaster = MapForecaster(map_route, dt_s=h)
        grid = np.arange(settings.n_steps) * h
    # A new prediction every prediction_period_s (the predictor node's publish period, 10 s), used
    # from its stamp on, as the controller node sees them in the graph.
    every = max(1, int(round(prediction_period_s / h)))
    if controller_name == 'optimal':
        ctrl = OptimalController(settings, params, fault=fault)
    elif controller_name == 'rule_based':
        ctrl = RuleBasedController(settings, params)
    elif controller_name == 'traditional':
        ctrl = TraditionalController()
    elif controller_name == 'clairvoyant':
        from aux_controller.clairvoyant import ClairvoyantController
        replan = clairvoyant_replan_s if clairvoyant_replan_s is not None else (600.0 if plant == 'truth' else 0.0)
        ctrl = ClairvoyantController(data, settings, params, step_s=clairvoyant_step_s, replan_s=replan or None)
    else:
        raise ValueError(f'unknown controller {controller_name!r}')
    variant = 'mechanical' if controller_name == 'traditional' else 'electric'
    if plant == 'truth':
        pl = _TruthPlantAdapter(road, variant, h)
    else:
        pl = _ModelPlantAdapter(road, params, settings, variant)
    amb = data.ambient_degc
    coolant0, soc0 = (85.0, 0.55) if x0 is None else x0
    pl.reset(coolant0, soc0)
    cols = {k: np.zeros(n) for k in ('coolant_temp_degc', 'soc', 'u1', 'u2', 'u3', 'pump_w', 'fan_w',
                                     'generator_w', 'generator_input_w', 'engine_aux_w', 'energy_j',
                                     'fallback')}
    modes, statuses = [], []
    energy = 0.0
    s = settings
    for k in range(n):
        t = k * h
        temp, soc = pl.observe()
        snap = PlantSnapshot(t, temp, soc, amb, float(data.v[k, 3]))
        # Oracle: the true future; past the end of the route fuel is assumed injected (delta = 1), so
        # the controller cannot bank on free charging after arrival.
        if controller_name != 'optimal':
            pred = None
        elif k % every != 0:
            pass
        elif forecaster is None:
            pred = Prediction(t, data.window(k, s.n_steps, pad_delta=1.0), 'oracle')
        else:
            pred = _map_prediction(forecaster, road, k, t, grid, amb)
        n_solves = len(getattr(ctrl, 'solve_times_s', []))
        status = ctrl.update(t, snap, pred)
        solved = len(getattr(ctrl, 'solve_times_s', [])) > n_solves
        cmd = ctrl.command_at(t, snap)
        mode = 'traditional' if cmd is None else cmd.mode
        out = pl.step(k, None if cmd is None else (cmd.pump_speed, cmd.fan_speed, cmd.generator_power))
        if data.delta[k] > 0.5:
            energy += out['engine_aux_w'] * h
        cols['coolant_temp_degc'][k], cols['soc'][k] = temp, soc
        for key in ('u1', 'u2', 'u3', 'pump_w', 'fan_w', 'generator_w', 'generator_input_w', 'engine_aux_w'):
            cols[key][k] = out[key]
        cols['energy_j'][k] = energy
        cols['fallback'][k] = float(mode == 'fallback')
        if record:
            modes.append(mode)
            statuses.append(dict(dataclasses.asdict(status), solved=solved))
    solve_times = list(getattr(ctrl, 'solve_times_s', []))
    buffer_j = pl.plant.params['buffer.capacity_j'] if plant == 'truth' else s.generator_max_power_w / params.c8
    inputs = {'controller': controller_name, 'solver': s.solver if controller_name == 'optimal' else None,
              'predictor': predictor if controller_name == 'optimal' else None,
              'horizon_s': s.horizon_s, 'control_horizon_s': s.control_horizon_s, 'step_s': h,
              'plant': pl.label, 'initial_coolant_temp_degc': coolant0, 'initial_soc': soc0,
              'settings': dataclasses.asdict(s), 'model_constants': dataclasses.asdict(params)}
    summary = summarize_run(np.arange(n) * h, road.distance_m, cols['coolant_temp_degc'], cols['soc'], cols['energy_j'],
                            cols['fallback'] > 0.5, solve_times, (s.coolant_min_degc, s.coolant_max_degc),
                            (s.soc_min, s.soc_max), inputs)
    summary['soc_end'] = float(pl.observe()[1])   # extra: the buffer's charge left at the end
    # extra: energy_from_engine_kwh plus the engine energy to bring the buffer back to its initial charge
    summary['energy_from_engine_soc_corrected_kwh'] = (energy + (soc0 - float(pl.observe()[1])) * buffer_j
                                                       / s.generator_efficiency) / 3.6e6
    cols['time_s'] = np.arange(n) * h
    cols['delta'] = data.delta.copy()
    return {'summary': summary, 'series': cols, 'modes': modes, 'statuses': statuses, 'v': data.v, 'ambient': amb,
            'solve_times_s': solve_times}


def write_results_bag(out_dir, run: dict, wall_times: bool = True) -> None:
    """Time series as a bag: plant/state, controller/command, controller/status, plant/external_variables.

    With wall_times False the measured solve times are written as NaN, so the same inputs give a
    bit-identical bag (the solve times are the only wall-clock quantity in it)."""
    from aux_plant import bagio
    from aux_plant.bagio import BagWriter, make_header
    out = pathlib.Path(out_dir)
    with BagWriter(out, overwrite=True) as bag:
        st = bag.store
        T = st.types
        bag.add_topic('plant/state', 'aux_msgs/msg/PlantState')
        bag.add_topic('controller/command', 'aux_msgs/msg/AuxCommand')
        bag.add_topic('controller/status', 'aux_msgs/msg/ControllerStatus')
        bag.add_topic('plant/external_variables', 'aux_msgs/msg/ExternalVariables')
        c = run['series']
        nan = float('nan')
        variant = 'mechanical' if run['summary']['inputs']['controller'] == 'traditional' else 'electric'
        for k in range(len(c['time_s'])):
            t_ns = int(round(c['time_s'][k] * 1e9))
            hdr = make_header(st, t_ns)
            v = run['v'][k]
            bag.write('plant/state', t_ns, T['aux_msgs/msg/PlantState'](
                header=hdr, drive_variant=variant, coolant_temp_degc=float(c['coolant_temp_degc'][k]),
                soc=float(c['soc'][k]), engine_block_temp_degc=nan, retarder_temp_degc=nan, radiator_temp_degc=nan,
                thermostat_opening=nan, coolant_flow_kg_per_s=nan, radiator_coolant_flow_kg_per_s=nan,
                air_flow_kg_per_s=nan, heat_to_coolant_w=float(v[0]), radiator_heat_w=nan,
                pump_speed=float(c['u1'][k]), fan_speed=float(c['u2'][k]), fan_clutch_engagement=nan,
                pump_power_w=float(c['pump_w'][k]), fan_power_w=float(c['fan_w'][k]),
                generator_power_w=float(c['generator_w'][k]), generator_input_power_w=float(c['generator_input_w'][k]),
                electrical_load_w=float(v[3]), buffer_power_w=nan, aux_power_from_engine_w=float(c['engine_aux_w'][k]),
                energy_from_engine_j=float(c['energy_j'][k]), fallback_active=False, fallback_reason=''))
            bag.write('controller/command', t_ns, bagio.aux_command(st, hdr, c['u1'][k], c['u2'][k], c['u3'][k],
                                                                    run['modes'][k]))
            s = run['statuses'][k]
            bag.write('controller/status', t_ns, T['aux_msgs/msg/ControllerStatus'](
                header=hdr, controller=s['controller'], solver=s['solver'], status=s['status'][:200],
                solved=bool(s.get('solved', False)), success=bool(s['success']), iterations=int(s['iterations']), solve_time_s=float(s['solve_time_s']) if wall_times else nan,
                predicted_cost_j=float(s['predicted_cost_j']), fallback_active=bool(s['fallback_active']),
                fallback_reason=s['fallback_reason']))
            bag.write('plant/external_variables', t_ns, T['aux_msgs/msg/ExternalVariables'](
                header=hdr, v1_heat_to_coolant_w=float(v[0]), v2_charge_air_heat_w=float(v[1]),
                v3_vehicle_speed_mps=float(v[2]), v4_electrical_load_w=float(v[3]),
                fuel_injected=bool(c['delta'][k] > 0.5), ambient_temp_degc=float(run['ambient'])))


def plot_run(run: dict, path, reference: dict | None = None, settings: ControllerSettings | None = None) -> None:
    """Figure in the layout of the paper's Figures 14-15 (thick: this run, thin: the reference)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    c = run['series']
    t = c['time_s']
    fig, ax = plt.subplots(5, 1, figsize=(8, 11), sharex=True)
    name = run['summary']['inputs']['controller']
    ax[0].plot(t, c['coolant_temp_degc'], lw=2, label=name)
    if settings is not None:
        for lim in (settings.coolant_min_degc, settings.coolant_max_degc):
            ax[0].axhline(lim, color='grey', ls=':', lw=1)
    ax[1].plot(t, c['u1'], lw=2, label=f'pump ({name})')
    ax[1].plot(t, c['u2'], lw=2, marker='*', markevery=max(1, len(t) // 40), label=f'fan ({name})')
    ax[2].plot(t, c['soc'], lw=2)
    ax[3].plot(t, c['u3'], lw=2)
    on = c['delta'] > 0.5
    ax[3].fill_between(t, -0.08, -0.02, where=on, color='k', step='post', label='delta = 1')
    ax[4].plot(t, c['energy_j'] / 3.6e6, lw=2, label=name)
    if reference is not None:
        r = reference['series']
        rn = reference['summary']['inputs']['controller']
        ax[0].plot(r['time_s'], r['coolant_temp_degc'], lw=0.8, label=rn)
        ax[1].plot(r['time_s'], r['u1'], lw=0.8, label=f'pump ({rn})')
        ax[1].plot(r['time_s'], r['u2'], lw=0.8, marker='*', markevery=max(1, len(t) // 40), label=f'fan ({rn})')
        ax[4].plot(r['time_s'], r['energy_j'] / 3.6e6, lw=0.8, label=rn)
    ax[0].set_ylabel('coolant [degC]')
    ax[1].set_ylabel('pump, fan [-]')
    ax[2].set_ylabel('SOC [-]')
    ax[3].set_ylabel('generator u3 [-]')
    ax[4].set_ylabel('energy from\nengine [kWh]')
    ax[4].set_xlabel('time [s]')
    for a in (ax[0], ax[1], ax[3], ax[4]):
        a.legend(fontsize=7, loc='best')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def horizon_study(road: RoadData, settings: ControllerSettings, params: ControlModelParams | None = None,
                  horizons_s=(60, 120, 300, 600, 900), plant: str = 'model') -> list[dict]:
    """Energy from the engine of optimal control for several prediction horizons, and the savings
    against traditional and rule_based: as counted (energy_from_engine_kwh) and corrected for the
    charge left in the buffer at the end (energy_from_engine_soc_corrected_kwh). The corrected figures
    compare horizons fairly: a longer horizon sees the route's last descents and ends fuller (koblenz_trier:
    SOC 0.90 at tp 900 s against 0.78 at 600 s), which the raw count books as cost and never as credit."""
    raw, corrected = 'energy_from_engine_kwh', 'energy_from_engine_soc_corrected_kwh'

    def saving(summary, base, key):
        return 1 - summary[key] / base[key] if base[key] else float('nan')

    base = {name: run_closed_loop(road, name, settings, params, plant=plant)['summary']
            for name in ('traditional', 'rule_based')}
    rows = []
    for tp in horizons_s:
        tc = min(settings.control_horizon_s, float(tp))
        s = settings.replace(horizon_s=float(tp), control_horizon_s=tc)
        opt = run_closed_loop(road, 'optimal', s, params, plant=plant)['summary']
        rows.append({'horizon_s': float(tp), raw: opt[raw], corrected: opt[corrected], 'soc_end': opt['soc_end'],
                     'saving_vs_traditional': saving(opt, base['traditional'], raw),
                     'saving_vs_rule_based': saving(opt, base['rule_based'], raw),
                     'saving_vs_traditional_soc_corrected': saving(opt, base['traditional'], corrected),
                     'saving_vs_rule_based_soc_corrected': saving(opt, base['rule_based'], corrected)})
    return rows


def dump_json(summary: dict, path) -> None:
    pathlib.Path(path).write_text(json.dumps(summary, indent=2, default=float))
