"""
The driver of the paper's section 2.1, as far as it is a speed reference; and VECTO's declaration driver.
The speed limiter, the cruise set speed, the look-ahead braking profile for lower limits and
stops, the retarder's reference 6 km/h above the active limit, VECTO's declaration acceleration
limits, and the gear choice's constants. The simulation (aux_truck.simulation) drives after it;
doc/truck.md says why.

:class:`DriverOptions` switches the behaviours in which VECTO's declaration driver differs from the
paper's (``VECTO_DRIVER``): overspeed only downhill, braking back to the target after a dip,
deceleration after ``Truck.vacc``, look-ahead coasting, and two driveline details VECTO models
(traction interruption at each shift, engine inertia). ``PAPER_DRIVER``, the default everywhere,
changes nothing.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from aux_common.signals import Route, route_at

DECEL_MPS2 = 0.5           # [m/s^2] planned deceleration for limits and stops (VECTO Truck.vacc above 60 km/h)
SPEED_LIMITER_MPS = 89.0 / 3.6
RETARDER_OFFSET_MPS = 6.0 / 3.6
CRUISE_TAU_S = 3.0         # [s] speed-error time constant of cruise control and retarder control (estimate)
SHIFT_HOLD_S = 3.0         # [s] minimum time between shifts (estimate)
MIN_CRUISE_RPM = 1000.0    # gear choice: lowest engine speed in the economy band (estimate)
DOWNSHIFT_RPM = 900.0
UPPER_RPM = 1800.0
TORQUE_RESERVE = 0.20      # .vgbx TqReserve 20 %
CREEP_MPS = 1.5            # [m/s] creep speed when arriving at a stop


def max_accel_mps2(v_mps: float) -> float:
    """VECTO declaration driver acceleration (Truck.vacc): 1 m/s^2 to 25 km/h, 0.5 from 60 km/h."""
    kmh = v_mps * 3.6
    if kmh <= 25.0:
        return 1.0
    if kmh >= 60.0:
        return 0.5
    return float(np.interp(kmh, [25.0, 50.0, 60.0], [1.0, 0.642857143, 0.5]))


# VECTO 3.x declaration driver (doc/truck.md, doc/sources.md)
LAC_MIN_SPEED_MPS = 50.0 / 3.6          # look-ahead coasting only before drops from above 50 km/h
LAC_DF_OFFSET, LAC_DF_SCALING = 2.5, 1.5  # decision factor DF = offset - scaling f(v_target) g(v_drop)
LAC_DF_VTARGET = ((0.0, 48.0, 52.0, 100.0), (0.0, 0.0, 1.0, 1.0))    # LAC-DF-Vtarget.csv [km/h, -]
LAC_DF_VDROP = ((-100.0, 9.0, 11.0, 100.0), (1.0, 1.0, 0.0, 0.0))    # LAC-DF-Vdrop.csv [km/h, -]
LAC_FLOOR_BELOW_PROFILE_MPS = 3.0       # coasting reference at most this far below the braking profile (estimate)


@dataclasses.dataclass(frozen=True)
class DriverOptions:
    """
    How the driver drives; the defaults are the paper's driver (PAPER_DRIVER).

    overspeed_kmh: the retarder's (brake) reference above the active limit. overspeed_downhill_only:
    VECTO 3.x (2017) ``OverspeedAllowed``: overspeed only while the grade is negative and the limit is
    above overspeed_min_speed_kmh; elsewhere an excess speed is braked back to the target at the
    deceleration limit. deceleration: 'constant' (DECEL_MPS2) or 'vacc' (Truck.vacc's dec column) for
    the planned decelerations. look_ahead_coasting: VECTO's LAC before speed drops. shift_interruption:
    no traction for the vehicle's traction_interruption_s after each shift while moving. engine_inertia:
    the engine's inertia (vehicle engine_inertia_kg_m2) in the accelerated mass of each gear.
    """

    name: str = 'paper'
    overspeed_kmh: float = 6.0
    overspeed_downhill_only: bool = False
    overspeed_min_speed_kmh: float = 0.0
    deceleration: str = 'constant'
    look_ahead_coasting: bool = False
    shift_interruption: bool = False
    engine_inertia: bool = False

    def __post_init__(self):
        if self.deceleration not in ('constant', 'vacc'):
            raise ValueError(f"driver deceleration must be 'constant' or 'vacc', got {self.deceleration!r}")

    @property
    def is_paper(self) -> bool:
        return self == PAPER_DRIVER


PAPER_DRIVER = DriverOptions()
# Class5_Tractor_DECL.vecto OverSpeedEcoRoll: Overspeed, MinSpeed 50 km/h, OverSpeed 5 km/h.
VECTO_DRIVER = DriverOptions(name='vecto', overspeed_kmh=5.0, overspeed_downhill_only=True,
                             overspeed_min_speed_kmh=50.0, deceleration='vacc', look_ahead_coasting=True,
                             shift_interruption=True, engine_inertia=True)
DRIVERS = {'paper': PAPER_DRIVER, 'vecto': VECTO_DRIVER}


def driver_options(name_or_options) -> DriverOptions:
    """A driver by name ('paper', 'vecto') or the options themselves; None is the paper's driver."""
    if name_or_options is None:
        return PAPER_DRIVER
    if isinstance(name_or_options, DriverOptions):
        return name_or_options
    if name_or_options not in DRIVERS:
        raise ValueError(f'unknown driver {name_or_options!r}; expected one of {", ".join(DRIVERS)}')
    return DRIVERS[name_or_options]


def vacc_deceleration_mps2(v_mps: float) -> float:
    """VECTO declaration driver deceleration (Truck.vacc, positive) at a speed [m/s^2]."""
    from aux_truck.declaration import vacc
    kmh, _, dec = vacc()
    return float(-np.interp(v_mps * 3.6, kmh, dec))


@dataclasses.dataclass(frozen=True)
class SpeedProfile:
    s_m: np.ndarray
    cruise_mps: np.ndarray   # cruise-control reference with look-ahead braking
    brake_mps: np.ndarray    # retarder reference
    stops_m: np.ndarray
    stops_s: np.ndarray
    limit_mps: np.ndarray | None = None  # the active limit (VECTO driver only: its overspeed rule needs it)


def speed_profile(route: Route, grid_m: float = 10.0, driver: DriverOptions | None = None,
                  vehicle=None) -> SpeedProfile:
    """
    The driver's references on a distance grid: cruise (with look-ahead braking) and brake (retarder).

    ``vehicle`` (aux_truck.vehicle.VehicleParams) is needed for look-ahead coasting only.
    """
    if driver is not None and not driver.is_paper:
        return _vecto_profile(route, grid_m, driver, vehicle)
    s = np.arange(0.0, route.length_m, grid_m)
    s = np.append(s, route.length_m)
    lim = np.minimum(route_at(route, s)['speed_limit_mps'], SPEED_LIMITER_MPS)
    stop_idx = np.flatnonzero(route.stop_duration_s > 0)
    stops_m = route.distance_m[stop_idx]
    target = lim.copy()
    for sm in stops_m:
        target[np.searchsorted(s, sm)] = 0.0
    target[-1] = 0.0
    # Backward pass: the fastest speed from which the next targets are reachable at DECEL.
    v2 = target ** 2
    ds2 = 2.0 * DECEL_MPS2 * np.diff(s)
    out = v2.copy()
    for k in range(len(s) - 2, -1, -1):
        nxt = out[k + 1] + ds2[k]
        if nxt < out[k]:
            out[k] = nxt
    cruise = np.sqrt(out)
    decelerating = cruise < lim - 1e-6
    brake = np.where(decelerating, cruise, lim + RETARDER_OFFSET_MPS)
    return SpeedProfile(s, cruise, brake, stops_m, route.stop_duration_s[stop_idx])


def _vecto_profile(route: Route, grid_m: float, driver: DriverOptions, vehicle) -> SpeedProfile:
    """The references of a non-paper driver: deceleration profile, coasting windows, brake reference."""
    from aux_common.units import G_MPS2
    s = np.arange(0.0, route.length_m, grid_m)
    s = np.append(s, route.length_m)
    at = route_at(route, s)
    lim = np.minimum(at['speed_limit_mps'], SPEED_LIMITER_MPS)
    stop_idx = np.flatnonzero(route.stop_duration_s > 0)
    stops_m = route.distance_m[stop_idx]
    target = lim.copy()
    for sm in stops_m:
        target[np.searchsorted(s, sm)] = 0.0
    target[-1] = 0.0
    out = target ** 2
    for k in range(len(s) - 2, -1, -1):
        decel = DECEL_MPS2 if driver.deceleration == 'constant' else vacc_deceleration_mps2(math.sqrt(out[k + 1]))
        nxt = out[k + 1] + 2.0 * decel * (s[k + 1] - s[k])
        if nxt < out[k]:
            out[k] = nxt
    braking = np.sqrt(out)
    decelerating = braking < lim - 1e-6
    cruise = braking.copy()
    if driver.look_ahead_coasting:
        if vehicle is None:
            raise ValueError('look-ahead coasting needs the vehicle')
        m = vehicle.effective_mass_kg
        top = vehicle.axle_ratio * vehicle.gear_ratios[-1]
        for k in np.flatnonzero(target[1:] < target[:-1] - 1e-6) + 1:
            v_prev, v_next = float(target[k - 1]), float(target[k])
            if v_prev <= LAC_MIN_SPEED_MPS:
                continue
            # Coasting resistance: rolling + air at the mean of the squared speeds + engine drag in top gear.
            w_e = v_prev / vehicle.wheel_radius_m * top
            f_drag = -float(vehicle.drag_torque(w_e)) * top / vehicle.wheel_radius_m
            v2 = 0.5 * (v_prev ** 2 + v_next ** 2)
            f_res = (vehicle.mass_kg * G_MPS2 * vehicle.rolling_resistance
                     + 0.5 * vehicle.air_density_kg_per_m3 * float(vehicle.cda_at(math.sqrt(v2))) * v2 + f_drag)
            f_vt = np.interp(v_next * 3.6, *LAC_DF_VTARGET)
            g_vd = np.interp((v_prev - v_next) * 3.6, *LAC_DF_VDROP)
            df = LAC_DF_OFFSET - LAC_DF_SCALING * f_vt * g_vd
            d_kinetic = 0.5 * m * (v_prev ** 2 - v_next ** 2)
            dist = d_kinetic / (df * f_res)
            for _ in range(3):   # the height lost or won over the coasting distance, to a fixed point
                j = max(int(np.searchsorted(s, s[k] - dist)), 0)
                dist = max((d_kinetic + vehicle.mass_kg * G_MPS2 * (at['altitude_m'][j] - at['altitude_m'][k]))
                           / (df * f_res), 0.0)
            j = max(int(np.searchsorted(s, s[k] - dist)), 0)
            cruise[j:k] = np.minimum(cruise[j:k], np.maximum(v_next, braking[j:k] - LAC_FLOOR_BELOW_PROFILE_MPS))
            decelerating[j:k] = True
    if driver.overspeed_downhill_only:
        brake = np.where(decelerating, braking, lim)   # the overspeed is added where the grade allows it
    else:
        brake = np.where(decelerating, braking, lim + driver.overspeed_kmh / 3.6)
    return SpeedProfile(s, cruise, brake, stops_m, route.stop_duration_s[stop_idx], lim)
