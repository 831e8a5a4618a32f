"""
A fleet study's grid: the tasks a specification expands to, their physics (what a result depends on) and weights.

Every route x ambient x payload (a mission, with its fleet weight) x electrical variant x controller;
the optimal (and clairvoyant) controller also x predictor x horizon. doc/studies.md, section 2. Pure
Python, no rclpy.
"""
from __future__ import annotations

import hashlib
import json
import pathlib

from aux_bringup.study_spec import StudySpec, StudySpecError, USES_HORIZON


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
