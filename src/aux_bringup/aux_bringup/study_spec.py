"""
A fleet study's specification: the YAML file, its checks, and the tasks it expands to.

A study is a grid (and/or a sampled mission profile) over routes, ambient temperature, payload,
electrical architecture, controller, predictor and horizon; each point is one closed-loop run (a
task). The file's keys, their meaning and the weights: doc/studies.md. Every problem with a spec
(a malformed file, an unknown key or route, an empty axis, a value out of range) raises
:class:`StudySpecError` with one line naming the file, the key and the problem, before any task
runs. Pure Python, no rclpy.
"""
from __future__ import annotations

import calendar
import dataclasses
import hashlib
import json
import math
import os
import pathlib

import numpy as np

TOP_KEYS = ('name', 'description', 'routes', 'ambient', 'payload', 'vehicle', 'driver', 'electrical', 'controllers',
            'baseline', 'predictor', 'horizons', 'plant', 'settings', 'road_cache')
CONTROLLERS = ('optimal', 'rule_based', 'traditional', 'clairvoyant')
USES_HORIZON = ('optimal', 'clairvoyant')     # the others ignore the prediction horizon and the predictor
PREDICTORS = ('oracle', 'map')
PLANTS = ('truth', 'model')
DRIVERS = ('paper', 'vecto')
AMBIENT_RANGE_DEGC = (-40.0, 50.0)    # within the simulation's -50..60 degC; beyond any European road climate
PAYLOAD_MAX_KG = 30000.0              # above any class-5 payload (full: 24 271 kg on the 8229 kg tractor)
HORIZON_RANGE_S = (10.0, 3600.0)
CLIMATE_YEAR = 2017


class StudySpecError(ValueError):
    """A study specification that cannot be run; the message is one line naming the file and key."""


@dataclasses.dataclass(frozen=True)
class RouteEntry:
    name: str          # label in the tables
    source: str        # bundled route name or an absolute file path
    mission: str       # long_haul | regional_delivery | urban_delivery (VECTO's missions: payloads)
    share: float       # weight of the route in the fleet [-], normalised over the routes


@dataclasses.dataclass(frozen=True)
class AmbientCase:
    degc: float
    weight: float      # normalised over the cases
    label: str
    month: int | None = None
    departure_hour: int | None = None


@dataclasses.dataclass(frozen=True)
class PayloadEntry:
    loading: str | float   # 'low' | 'reference' | 'full' | payload [kg]
    share: float


@dataclasses.dataclass(frozen=True)
class ElectricalVariant:
    """An electrical architecture: the plant's and the controller's parameter files (None: the shipped one)."""

    name: str
    plant_electric: str | None = None
    plant_mechanical: str | None = None
    control_model: str | None = None
    controller_config: str | None = None

    def files(self) -> dict:
        return {k: v for k, v in dataclasses.asdict(self).items() if k != 'name' and v is not None}


@dataclasses.dataclass(frozen=True)
class StudySpec:
    name: str
    path: str
    description: str
    routes: tuple[RouteEntry, ...]
    ambient: tuple[AmbientCase, ...]
    payloads: tuple[PayloadEntry, ...]
    vehicle: str
    driver: str
    electrical: tuple[ElectricalVariant, ...]
    controllers: tuple[str, ...]
    baseline: str
    predictors: tuple[str, ...]
    horizons: tuple[tuple[float, float], ...]
    plant: str
    settings: dict
    road_cache: str | None


# ------------------------------------------------------------------------------------------------
# Reading

def load_spec(path) -> StudySpec:
    """Read and check a study file; raises StudySpecError (one line) for anything that cannot run."""
    from aux_common.config import read_yaml
    path = pathlib.Path(path)
    data = read_yaml(path, 'study specification', StudySpecError)
    return parse_spec(data, path)


def parse_spec(data, path) -> StudySpec:
    """A study from its parsed YAML (``path`` names it in messages and anchors relative file paths)."""
    path = pathlib.Path(path)
    where = str(path)

    def bad(key, why):
        raise StudySpecError(f'{where}: {key}: {why}')

    if not isinstance(data, dict):
        raise StudySpecError(f'{where}: a study is a YAML mapping of {", ".join(TOP_KEYS)}; '
                             f'got {type(data).__name__}')
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        bad(unknown[0], f'unknown key (expected one of {", ".join(TOP_KEYS)})')
    base = path.resolve().parent
    routes = _routes(data.get('routes'), base, bad)
    ambient = _ambient(data.get('ambient', {'values_degc': [20.0]}), base, bad)
    payloads = _payloads(data.get('payload', [{'loading': 'full'}]), bad)
    vehicle = _vehicle(data.get('vehicle', 'generic_40t'), base, bad)
    driver = _choice(data.get('driver', 'paper'), DRIVERS, 'driver', bad)
    electrical = _electrical(data.get('electrical', ['default']), base, bad)
    controllers = tuple(_choice(c, CONTROLLERS, f'controllers[{i}]', bad)
                        for i, c in enumerate(_list(data.get('controllers', ['optimal']), 'controllers', bad)))
    baseline = _choice(data.get('baseline', 'traditional'), CONTROLLERS, 'baseline', bad)
    if baseline not in controllers:
        controllers = (baseline,) + controllers
    if len(set(controllers)) != len(controllers):
        bad('controllers', 'a controller appears more than once')
    predictors = tuple(_choice(p, PREDICTORS, f'predictor[{i}]', bad)
                       for i, p in enumerate(_list(data.get('predictor', ['oracle']), 'predictor', bad)))
    horizons = _horizons(data.get('horizons', [{'horizon_s': 600.0, 'control_horizon_s': 100.0}]), bad)
    plant = _choice(data.get('plant', 'truth'), PLANTS, 'plant', bad)
    settings = data.get('settings') or {}
    if not isinstance(settings, dict):
        bad('settings', 'must be a mapping of controller settings by their flat names')
    for name in ('horizon_s', 'control_horizon_s'):
        if name in settings:
            bad(f'settings.{name}', 'set the horizons under horizons:, not settings:')
    _check_settings(settings, electrical, bad)
    cache = data.get('road_cache')
    if cache is not None and not isinstance(cache, str):
        bad('road_cache', 'must be a directory path')
    name = data.get('name', path.stem)
    if not isinstance(name, str) or not name:
        bad('name', 'must be a non-empty string')
    return StudySpec(name=name, path=str(path.resolve()), description=str(data.get('description', '')),
                     routes=routes, ambient=ambient, payloads=payloads, vehicle=vehicle, driver=driver,
                     electrical=electrical, controllers=controllers, baseline=baseline, predictors=predictors,
                     horizons=horizons, plant=plant, settings=dict(settings),
                     road_cache=None if cache is None else str((base / cache).resolve()))


def _list(value, key, bad):
    if not isinstance(value, list):
        bad(key, f'must be a list, got {type(value).__name__}')
    if not value:
        bad(key, 'is empty: the study grid has no point along this axis')
    return value


def _choice(value, allowed, key, bad):
    if value not in allowed:
        bad(key, f'{value!r} is not one of {", ".join(allowed)}')
    return value


def _number(value, key, bad, low=-math.inf, high=math.inf, unit=''):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        bad(key, f'must be a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value) or not low <= value <= high:
        bad(key, f'{value:g}{unit} is out of range ({low:g}..{high:g}{unit})')
    return value


def _share(entry, key, bad):
    share = entry.get('share', 1.0) if isinstance(entry, dict) else 1.0
    return _number(share, f'{key}.share', bad, 0.0, 1e9) or bad(f'{key}.share', 'must be > 0')


def _mission_of(name: str) -> str:
    low = name.lower()
    if 'regional' in low:
        return 'regional_delivery'
    if 'urban' in low:
        return 'urban_delivery'
    return 'long_haul'


def _routes(value, base, bad):
    from aux_truck.declaration import MISSIONS
    from aux_truck.routes import bundled_routes, load_route, RouteError
    if value is None:
        bad('routes', 'missing: a study needs at least one route')
    entries = []
    for i, item in enumerate(_list(value, 'routes', bad)):
        key = f'routes[{i}]'
        if isinstance(item, str):
            item = {'route': item}
        if not isinstance(item, dict) or 'route' not in item:
            bad(key, 'must be a route name or file, or a mapping with route: (and mission:, share:, name:)')
        extra = sorted(set(item) - {'route', 'mission', 'share', 'name'})
        if extra:
            bad(f'{key}.{extra[0]}', 'unknown key (expected route, mission, share, name)')
        text = str(item['route'])
        source = text if text in bundled_routes() else str((base / text).resolve())
        try:
            route = load_route(source)
        except RouteError as exc:
            bad(key, str(exc))
        mission = _choice(item.get('mission', _mission_of(route.name)), MISSIONS, f'{key}.mission', bad)
        entries.append(RouteEntry(str(item.get('name', route.name)), source, mission, _share(item, key, bad)))
    names = [e.name for e in entries]
    if len(set(names)) != len(names):
        bad('routes', 'two routes have the same name; give one of them name:')
    return tuple(entries)


def _ambient(value, base, bad):
    if not isinstance(value, dict):
        bad('ambient', 'must be a mapping with values_degc: [...] or climate: {...}')
    extra = sorted(set(value) - {'values_degc', 'weights', 'climate'})
    if extra:
        bad(f'ambient.{extra[0]}', 'unknown key (expected values_degc, weights or climate)')
    if ('values_degc' in value) == ('climate' in value):
        bad('ambient', 'give exactly one of values_degc: (fixed temperatures) or climate: (from the climate file)')
    if 'values_degc' in value:
        temps = [_number(t, f'ambient.values_degc[{i}]', bad, *AMBIENT_RANGE_DEGC, ' degC')
                 for i, t in enumerate(_list(value['values_degc'], 'ambient.values_degc', bad))]
        weights = value.get('weights', [1.0] * len(temps))
        if not isinstance(weights, list) or len(weights) != len(temps):
            bad('ambient.weights', f'must be a list of {len(temps)} weights, one per value')
        weights = [_number(w, f'ambient.weights[{i}]', bad, 0.0, 1e9) for i, w in enumerate(weights)]
        if sum(weights) <= 0.0:
            bad('ambient.weights', 'must not all be 0')
        total = sum(weights)
        return tuple(AmbientCase(t, w / total, f'{t:g} degC') for t, w in zip(temps, weights))
    return _climate(value['climate'], base, bad)


CLIMATE_SOURCE = ('https://github.com/TUMFTM/TruckBatteryDesign, '
                  'Step4_lifetime_simulation/Inputs/Climate_Germany_2017.csv')


def climate_file_default() -> pathlib.Path | None:
    """
    The hourly Germany 2017 climate file where this machine has it, else None.

    It is not redistributed with the workspace (its repository names no licence): $AUX_CLIMATE_FILE, or
    the copy in a `shared/data` folder beside the workspace.
    """
    env = os.environ.get('AUX_CLIMATE_FILE')
    if env:
        return pathlib.Path(env)
    root = os.environ.get('AUX_STACK_ROOT')
    if root:
        path = (pathlib.Path(root).parent / 'shared' / 'data' / 'TUMFTM-TruckBatteryDesign'
                / 'Step4_lifetime_simulation' / 'Inputs' / 'Climate_Germany_2017.csv')
        if path.is_file():
            return path
    return None


def read_climate(path) -> np.ndarray:
    """The hourly temperatures [degC] of a climate file (columns t [s from 1 Jan 00:00], T [degC]; 8760 rows)."""
    path = pathlib.Path(path)
    try:
        data = np.loadtxt(path, delimiter=',', skiprows=1, ndmin=2, encoding='utf-8-sig')
    except (OSError, ValueError) as exc:
        raise StudySpecError(f'{path}: cannot read the climate file (columns t,T): {exc}') from None
    if data.shape[1] < 2 or data.shape[0] < 8760:
        raise StudySpecError(f'{path}: a climate file holds 8760 hourly rows of t,T; found {data.shape[0]}')
    t, temp = data[:8760, 0], data[:8760, 1]
    if not np.all(np.isfinite(temp)) or not np.allclose(np.diff(t), 3600.0):
        raise StudySpecError(f'{path}: climate rows must be finite and 3600 s apart')
    return temp


def _climate(value, base, bad):
    if not isinstance(value, dict):
        bad('ambient.climate', 'must be a mapping (file, months, departure_hours, samples, seed)')
    extra = sorted(set(value) - {'file', 'months', 'departure_hours', 'samples', 'seed'})
    if extra:
        bad(f'ambient.climate.{extra[0]}', 'unknown key (expected file, months, departure_hours, samples, seed)')
    months = [int(_number(m, f'ambient.climate.months[{i}]', bad, 1, 12))
              for i, m in enumerate(_list(value.get('months', list(range(1, 13))), 'ambient.climate.months', bad))]
    hours = [int(_number(h, f'ambient.climate.departure_hours[{i}]', bad, 0, 23))
             for i, h in enumerate(_list(value.get('departure_hours', [8]), 'ambient.climate.departure_hours', bad))]
    path = climate_file_default() if 'file' not in value else (base / str(value['file'])).resolve()
    if path is None:
        bad('ambient.climate.file', f'no climate file given and none found (set AUX_CLIMATE_FILE); the Germany 2017 '
                                    f'hourly file: {CLIMATE_SOURCE}')
    temps = read_climate(path)
    days = [calendar.monthrange(CLIMATE_YEAR, m)[1] for m in range(1, 13)]
    first_day = np.cumsum([0] + days)
    if 'samples' in value:
        # A sampled mission profile: departure days drawn by the calendar (every day of the chosen
        # months alike), hours from the departure hours alike; each sample weighs the same.
        n = int(_number(value['samples'], 'ambient.climate.samples', bad, 1, 100000))
        rng = np.random.default_rng(int(_number(value.get('seed', 0), 'ambient.climate.seed', bad, 0, 2 ** 31)))
        pool = [(m, d) for m in months for d in range(days[m - 1])]
        cases = []
        for k in range(n):
            m, d = pool[int(rng.integers(len(pool)))]
            h = hours[int(rng.integers(len(hours)))]
            degc = float(temps[(first_day[m - 1] + d) * 24 + h])
            cases.append(AmbientCase(round(degc, 3), 1.0 / n, f'{CLIMATE_YEAR}-{m:02d}-{d + 1:02d} {h:02d}h', m, h))
        return tuple(cases)
    # The grid: each month and departure hour at that hour's mean over the month, weighted by its days.
    cases = []
    total = sum(days[m - 1] for m in months) * len(hours)
    for m in months:
        rows = temps[first_day[m - 1] * 24:first_day[m] * 24].reshape(-1, 24)
        for h in hours:
            cases.append(AmbientCase(round(float(np.mean(rows[:, h])), 3), days[m - 1] / total,
                                     f'{calendar.month_abbr[m]} {h:02d}h', m, h))
    return tuple(cases)


def _payloads(value, bad):
    from aux_truck.declaration import LOADINGS
    entries = []
    for i, item in enumerate(_list(value, 'payload', bad)):
        key = f'payload[{i}]'
        if not isinstance(item, dict):
            item = {'loading': item}
        extra = sorted(set(item) - {'loading', 'share'})
        if extra or 'loading' not in item:
            bad(f'{key}', 'must be low, reference, full, a payload in kg, or {loading: ..., share: ...}')
        loading = item['loading']
        if isinstance(loading, str):
            _choice(loading, LOADINGS, f'{key}.loading', bad)
        else:
            loading = _number(loading, f'{key}.loading', bad, 0.0, PAYLOAD_MAX_KG, ' kg')
        entries.append(PayloadEntry(loading, _share(item, key, bad)))
    return tuple(entries)


def _vehicle(value, base, bad):
    from aux_truck.vehicle import VEHICLE_CONFIGS
    if value in VEHICLE_CONFIGS:
        return value
    candidate = (base / str(value)).resolve()
    if not candidate.is_dir():
        bad('vehicle', f'{value!r} is neither a bundled vehicle ({", ".join(VEHICLE_CONFIGS)}) nor a directory')
    return str(candidate)


def _resolve_file(text, package, pattern, base, key, bad):
    """A parameter file: an existing path (relative to the spec), or a name in the package's config/."""
    from aux_common.config import package_file
    candidate = (base / str(text)).resolve()
    if candidate.is_file():
        return str(candidate)
    import importlib
    named = package_file(package, f'config/{pattern.format(text)}', importlib.import_module(package).__file__)
    if pathlib.Path(named).is_file():
        return str(pathlib.Path(named).resolve())
    bad(key, f'{text!r}: no such file, nor {pattern.format(text)} in {package} config/')


def _electrical(value, base, bad):
    variants = []
    for i, item in enumerate(_list(value, 'electrical', bad)):
        key = f'electrical[{i}]'
        if item == 'default':
            variants.append(ElectricalVariant('default'))
            continue
        if isinstance(item, str):
            item = {'name': pathlib.Path(item).stem, 'plant_electric': item}
        if not isinstance(item, dict) or 'name' not in item:
            bad(key, "must be 'default', a plant parameter file (name), or a mapping with name: and the files")
        extra = sorted(set(item) - {'name', 'plant_electric', 'plant_mechanical', 'control_model',
                                    'controller_config'})
        if extra:
            bad(f'{key}.{extra[0]}', 'unknown key (expected name, plant_electric, plant_mechanical, control_model, '
                                     'controller_config)')
        files = {}
        for field, package, pattern in (('plant_electric', 'aux_plant', '{}.yaml'),
                                        ('plant_mechanical', 'aux_plant', '{}.yaml'),
                                        ('control_model', 'aux_controller', '{}.yaml'),
                                        ('controller_config', 'aux_controller', '{}.yaml')):
            if field in item:
                files[field] = _resolve_file(item[field], package, pattern, base, f'{key}.{field}', bad)
        variant = ElectricalVariant(str(item['name']), **files)
        _check_electrical(variant, key, bad)
        variants.append(variant)
    names = [v.name for v in variants]
    if len(set(names)) != len(names):
        bad('electrical', 'two variants have the same name')
    return tuple(variants)


def _check_electrical(variant, key, bad):
    from aux_plant.plant_params import load_plant_params, PlantParamsError
    for field, want in (('plant_electric', 'electric'), ('plant_mechanical', 'mechanical')):
        path = getattr(variant, field)
        if path is None:
            continue
        try:
            params = load_plant_params(path)
        except PlantParamsError as exc:
            bad(f'{key}.{field}', str(exc))
        if params.variant != want:
            bad(f'{key}.{field}', f'{path} is a {params.variant} plant, expected {want}')
    if variant.control_model is not None:
        from aux_controller.factory import fitted_model
        from aux_controller.model import ControlModelParamsError
        try:
            fitted_model(variant.control_model)
        except ControlModelParamsError as exc:
            bad(f'{key}.control_model', str(exc))


def _check_settings(settings, electrical, bad):
    from aux_controller.factory import load_settings
    from aux_controller.settings import SettingsError
    for variant in electrical:
        try:
            load_settings(variant.controller_config, **settings)
        except SettingsError as exc:
            bad('settings', str(exc))


def _horizons(value, bad):
    out = []
    for i, item in enumerate(_list(value, 'horizons', bad)):
        key = f'horizons[{i}]'
        if not isinstance(item, dict):
            item = {'horizon_s': item}
        extra = sorted(set(item) - {'horizon_s', 'control_horizon_s'})
        if extra or 'horizon_s' not in item:
            bad(key, 'must be a horizon in s or {horizon_s: ..., control_horizon_s: ...}')
        tp = _number(item['horizon_s'], f'{key}.horizon_s', bad, *HORIZON_RANGE_S, ' s')
        tc = _number(item.get('control_horizon_s', min(100.0, tp)), f'{key}.control_horizon_s', bad, 1.0, tp, ' s')
        out.append((tp, tc))
    if len(set(out)) != len(out):
        bad('horizons', 'a horizon appears more than once')
    return tuple(out)


# ------------------------------------------------------------------------------------------------
# Expansion into tasks

def file_sha256(path) -> str:
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


def route_file(source: str) -> pathlib.Path:
    """The file behind a route source (a bundled name or a path)."""
    from aux_truck.routes import ROUTES_DIR
    path = pathlib.Path(source)
    if path.is_file():
        return path
    for suffix in ('.csv', '.vdri'):
        if (ROUTES_DIR / (source + suffix)).is_file():
            return ROUTES_DIR / (source + suffix)
    raise StudySpecError(f'{source}: route file not found')


def gross_mass_kg(spec: StudySpec, mission: str, loading) -> float:
    """The combination's gross mass [kg] for a loading (aux_truck.declaration; the class-5 tractor's segment)."""
    from aux_truck import declaration as decl
    from aux_truck.vehicle import load_vehicle
    vehicle = load_vehicle() if spec.vehicle == 'generic_40t' else load_vehicle(spec.vehicle)
    seg = decl.segment('Tractor', '4x2', 18.0)
    return decl.gross_mass_kg(vehicle.curb_mass_kg, seg, mission, loading)


def canonical_json(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(',', ':'), default=str)


def expand_tasks(spec: StudySpec) -> list[dict]:
    """
    The study's tasks, in a stable order: one dict of inputs per closed-loop run.

    Every route x ambient x payload (a mission, with its fleet weight) x electrical variant x
    controller; the optimal (and clairvoyant) controller also x predictor x horizon. ``physics`` holds
    what the result depends on (it makes the task key with the code version); the rest are labels.
    """
    from aux_truck import declaration as decl
    tasks = []
    route_hash = {r.source: file_sha256(route_file(r.source)) for r in spec.routes}
    route_total = sum(r.share for r in spec.routes)
    payload_total = sum(p.share for p in spec.payloads)
    electrical_files = {v.name: {k: [pathlib.Path(p).name, file_sha256(p)] for k, p in v.files().items()}
                        for v in spec.electrical}
    vehicle_id = spec.vehicle if not pathlib.Path(spec.vehicle).is_dir() else _dir_sha256(spec.vehicle)
    unladen_kg = gross_mass_kg(spec, 'long_haul', 0.0)
    for r in spec.routes:
        for a in spec.ambient:
            for p in spec.payloads:
                try:
                    mass = gross_mass_kg(spec, r.mission, p.loading)
                except decl.DeclarationError as exc:
                    raise StudySpecError(f'{spec.path}: payload {p.loading!r} on route {r.name} '
                                         f'({r.mission}): {exc}') from None
                weight = r.share / route_total * a.weight * p.share / payload_total
                mission = {'route': r.name, 'mission': r.mission, 'ambient_label': a.label, 'month': a.month,
                           'departure_hour': a.departure_hour,
                           'loading': p.loading if isinstance(p.loading, str) else 'kg',
                           'payload_kg': mass - unladen_kg, 'weight': weight}
                mission['mission_id'] = hashlib.sha256(canonical_json(
                    [r.name, a.label, a.degc, p.loading]).encode()).hexdigest()[:12]
                for e in spec.electrical:
                    for c in spec.controllers:
                        variants = ([(pr, tp, tc) for pr in spec.predictors for tp, tc in spec.horizons]
                                    if c in USES_HORIZON else [(None, None, None)])
                        for pr, tp, tc in variants:
                            physics = {
                                'route_source': r.source if not pathlib.Path(r.source).is_file()
                                else pathlib.Path(r.source).name,
                                'route_sha256': route_hash[r.source], 'mission': r.mission,
                                'ambient_degc': a.degc, 'gross_mass_kg': mass, 'vehicle': vehicle_id,
                                'driver': spec.driver, 'electrical': electrical_files[e.name],
                                'controller': c, 'predictor': pr, 'horizon_s': tp, 'control_horizon_s': tc,
                                'plant': spec.plant, 'settings': spec.settings,
                            }
                            task = dict(mission)
                            task.update({'electrical': e.name, 'controller': c, 'predictor': pr, 'horizon_s': tp,
                                         'control_horizon_s': tc, 'ambient_degc': a.degc, 'gross_mass_kg': mass,
                                         'vehicle': spec.vehicle, 'driver': spec.driver, 'plant': spec.plant,
                                         'route_source': r.source, 'electrical_files': e.files(),
                                         'settings': spec.settings, 'physics': physics})
                            tasks.append(task)
    return tasks


def _dir_sha256(directory) -> str:
    h = hashlib.sha256()
    for f in sorted(pathlib.Path(directory).rglob('*')):
        if f.is_file():
            h.update(f.name.encode())
            h.update(f.read_bytes())
    return h.hexdigest()
