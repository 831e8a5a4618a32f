"""
VECTO's declaration tables, as far as the truck needs them: segment, trailer, tyres, loadings, cross wind.

Files in ``aux_truck/data/vecto_declaration/`` (EUPL, see the NOTICE there): the segment table and the
body/trailer weights of the current regulation tables (VECTO 3.3+), the tyre and rim tables, the
declaration driver's acceleration limits (``Truck.vacc``) and the cross-wind parameters of VECTO 3.0.1.
What each value means and how it is used: doc/truck.md ("A second truck: the VECTO class-5 tractor").
"""
from __future__ import annotations

import csv
import dataclasses
import functools
import math
import pathlib

import numpy as np

DECLARATION_DIR = pathlib.Path(__file__).resolve().parent / 'data' / 'vecto_declaration'
MISSIONS = ('long_haul', 'regional_delivery', 'urban_delivery')
LOADINGS = ('low', 'reference', 'full')
# [kg] gross mass of the fully loaded tractor-semitrailer (Body_Trailers_Weights.csv, ST1's remark: "relevant
# for fully loaded is GVM of tractor semitrailer combination = 40000kg")
FULL_GROSS_MASS_KG = 40000.0
# The segment table's column of each mission (payload "low/reference" [kg]).
_MISSION_COLUMNS = {'long_haul': 'Long haul', 'regional_delivery': 'Regional delivery',
                    'urban_delivery': 'Urban delivery'}
# VECTO declaration cross-wind correction: reference wind 3 m/s at 4 m, Hellmann exponent 0.2, vehicle
# speeds 60-130 km/h in 5 km/h steps, yaw angles 0-180 deg in 10 deg steps, heights in ten slices.
CROSSWIND_WIND_MPS = 3.0
CROSSWIND_REFERENCE_HEIGHT_M = 4.0
CROSSWIND_HELLMANN = 0.2


class DeclarationError(ValueError):
    """A declaration table that lacks what is asked of it; the message names the table and the key."""


def _rows(name: str, encoding: str = 'utf-8-sig') -> list[list[str]]:
    path = DECLARATION_DIR / name
    with path.open(encoding=encoding, errors='replace', newline='') as fh:
        return [[cell.strip() for cell in row] for row in csv.reader(fh) if row and not row[0].startswith('#')]


@dataclasses.dataclass(frozen=True)
class Segment:
    """One row of the segment table (HDV class, body, trailer, axle load shares and payloads by mission)."""

    hdv_class: int
    height_m: float
    trailer: str
    crosswind_long_haul: str
    crosswind_other: str
    truck_axle_shares: dict          # mission group 'long_haul' | 'other' -> tuple of shares [-]
    trailer_axle_share: dict         # the same -> share of the load on the trailer's axles [-]
    payload_kg: dict                 # mission -> (low, reference) [kg]

    def group(self, mission: str) -> str:
        return 'long_haul' if mission == 'long_haul' else 'other'


@functools.lru_cache(maxsize=8)
def segment(vehicle_category: str, axle_configuration: str, gross_vehicle_mass_t: float) -> Segment:
    """The valid segment-table row of a vehicle (SegmentTable.csv: category, axles, GVW range)."""
    rows = _rows('SegmentTable.csv')
    header = rows[0]
    col = {name: i for i, name in enumerate(header)}
    for row in rows[1:]:
        if len(row) < len(header) or row[col['Valid']] != '1':
            continue
        if row[col['Vehicle Category']] != vehicle_category or row[col['Axle Conf.']] != axle_configuration:
            continue
        if not float(row[col['GVW_Min']]) < gross_vehicle_mass_t <= float(row[col['GVW_Max']]):
            continue

        def shares(text):
            return tuple(float(x) / 100.0 for x in text.split('/'))

        payload = {}
        for mission, column in _MISSION_COLUMNS.items():
            cell = row[col[column]]
            if '/' in cell:
                low, ref = (float(x) for x in cell.split('/'))
                payload[mission] = (low, ref)
        return Segment(
            hdv_class=int(row[col['HDV class']]), height_m=float(row[col['Height']]),
            trailer=row[col['Trailer']],
            crosswind_long_haul=row[col['Cross Wind Correction - Long haul']],
            crosswind_other=row[col['Cross Wind Correction - Other']],
            truck_axle_shares={'long_haul': shares(row[col['Truck Axles - Long haul']]),
                               'other': shares(row[col['Truck Axles - Other']])},
            trailer_axle_share={'long_haul': float(row[col['Trailer Axles - Long haul']]) / 100.0,
                                'other': float(row[col['Trailer Axles - Other']]) / 100.0},
            payload_kg=payload)
    raise DeclarationError(f'SegmentTable.csv: no valid row for {vehicle_category} {axle_configuration} '
                           f'at {gross_vehicle_mass_t:g} t')


@dataclasses.dataclass(frozen=True)
class Trailer:
    name: str
    curb_mass_kg: float
    max_gross_mass_kg: float | None
    axles: int
    wheels: str


@functools.lru_cache(maxsize=8)
def trailer(name: str) -> Trailer:
    """A body or trailer of Body_Trailers_Weights.csv."""
    for row in _rows('Body_Trailers_Weights.csv')[1:]:
        if row[0] == name:
            gross = None if row[2] in ('-', '') else float(row[2])
            return Trailer(name, float(row[1]), gross, int(row[4]), row[5])
    raise DeclarationError(f'Body_Trailers_Weights.csv: no trailer {name!r}')


@functools.lru_cache(maxsize=16)
def wheel(dimension: str) -> tuple[float, float, str]:
    """(inertia [kg m^2] per wheel, diameter [m], size class 'a'|'b') of a tyre dimension (Wheels.csv)."""
    for row in _rows('Wheels.csv')[1:]:
        if row[0] == dimension:
            return float(row[1]), float(row[2]) / 1000.0, row[3]
    raise DeclarationError(f'Wheels.csv: no tyre {dimension!r}')


def dynamic_radius_m(dimension: str, rim: str) -> float:
    """Dynamic tyre radius: diameter x the rim's circumference factor / (2 pi) (Wheels.csv, Rims.csv)."""
    _, diameter_m, size_class = wheel(dimension)
    rows = _rows('Rims.csv')
    column = rows[0].index(f'F({size_class})')
    for row in rows[1:]:
        if row[0] == rim:
            return diameter_m * float(row[column]) / (2.0 * math.pi)
    raise DeclarationError(f'Rims.csv: no rim {rim!r}')


@functools.lru_cache(maxsize=1)
def vacc() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The declaration driver's limits (Truck.vacc): speed [km/h], acceleration and deceleration [m/s^2]."""
    data = np.array([[float(x) for x in row] for row in _rows('Truck.vacc', 'latin-1')[1:]])
    return data[:, 0], data[:, 1], data[:, 2]


def crosswind_cda_curve(cda0_m2: float, height_m: float, parameters: str,
                        coefficients: tuple[float, float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """
    The declaration cross-wind correction of VECTO: the yaw-averaged CdA over vehicle speed.

    The wind (CROSSWIND_WIND_MPS at the reference height, Hellmann profile) blows from every yaw
    angle alike; at each of ten height slices of the vehicle and each angle the air meets the
    vehicle at the yaw angle beta of the resultant speed, where the CdA is cda0 + a1 beta + a2 beta^2
    + a3 beta^3 (beta in degrees, a1..a3 from VCDV_parameters.csv). The drag force, averaged over
    angles and heights and divided by the force at the vehicle speed alone, gives the effective CdA.
    Returns (speed [m/s], CdA [m^2]); held at the 60 km/h value below it (and at 130 km/h above).
    ``coefficients`` (a1, a2, a3) replace the table's.
    """
    rows = _rows('VCDV_parameters.csv')
    coef = coefficients or next((tuple(float(x) for x in row[1:4]) for row in rows[1:] if row[0] == parameters),
                                None)
    if coef is None:
        raise DeclarationError(f'VCDV_parameters.csv: no parameters {parameters!r}')
    a1, a2, a3 = coef
    speeds_mps = np.arange(60.0, 130.1, 5.0) / 3.6
    angles = np.radians(np.arange(0.0, 180.1, 10.0))
    weights = np.where((angles == 0.0) | (angles == angles[-1]), 5.0, 10.0) / 180.0
    heights = (np.arange(10) + 0.5) / 10.0 * height_m
    cda = []
    for v in speeds_mps:
        total = 0.0
        for h in heights:
            vw = CROSSWIND_WIND_MPS * (h / CROSSWIND_REFERENCE_HEIGHT_M) ** CROSSWIND_HELLMANN
            vx = v + vw * np.cos(angles)
            vy = vw * np.sin(angles)
            beta = np.degrees(np.arctan(vy / vx))
            delta = a1 * beta + a2 * beta ** 2 + a3 * beta ** 3
            total += float(np.sum(weights * (cda0_m2 + delta) * (vx ** 2 + vy ** 2) / v ** 2)) / len(heights)
        cda.append(total)
    return np.concatenate([[0.0], speeds_mps]), np.array([cda[0]] + cda)


def vecto_rolling_resistance(mass_kg: float, axles, exponent: float) -> float:
    """
    The load-dependent rolling resistance of the combination by VECTO's formula [-].

    ``axles`` are (load share, RRC_ISO, Fz_ISO [N], number of wheels): RRC = sum share_i RRC_i
    (share_i m g / (wheels_i Fz_ISO_i))^(exponent - 1).
    """
    from aux_common.units import G_MPS2
    return float(sum(share * rrc * (share * mass_kg * G_MPS2 / (wheels * fz)) ** (exponent - 1.0)
                     for share, rrc, fz, wheels in axles))


def gross_mass_kg(curb_mass_kg: float, seg: Segment, mission: str, loading: str | float) -> float:
    """
    Gross combination mass [kg]: tractor curb + the segment's trailer + the payload of a loading.

    ``loading`` is 'low' or 'reference' (the segment table's payload of the mission), 'full' (the
    40 t combination) or a payload in kg.
    """
    if loading == 'full':
        return FULL_GROSS_MASS_KG
    base = curb_mass_kg + trailer(seg.trailer).curb_mass_kg
    if isinstance(loading, (int, float)) and not isinstance(loading, bool):
        return base + float(loading)
    if loading not in LOADINGS:
        raise DeclarationError(f'unknown loading {loading!r}; expected low, reference, full or a payload in kg')
    if mission not in seg.payload_kg:
        raise DeclarationError(f'SegmentTable.csv: class {seg.hdv_class} has no {mission} payloads; '
                               'give the payload in kg')
    low, ref = seg.payload_kg[mission]
    return base + (low if loading == 'low' else ref)
