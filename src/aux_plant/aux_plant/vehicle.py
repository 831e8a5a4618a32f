"""Longitudinal simulation of the 40 t tractor-semitrailer over a route (forward, fixed time step).

Vehicle data come from the VECTO generic 40 t long-haul truck (files in ``aux_plant/data/vecto/``,
EUPL, see the NOTICE there): curb mass, CdA, dynamic wheel radius, tyre rolling resistance, 12-speed
AMT and axle ratio, gear and axle torque-loss maps, engine full-load and drag curve, fuel map.

Driver (the paper, section 2.1):

* cruise set speed = min(89 km/h speed limiter, route limit); the cruise controller acts on the
  engine with a first-order speed error law ``a = (v_set - v) / tau`` bounded by VECTO's driver
  acceleration table (``Truck.vacc``: 1 m/s^2 up to 25 km/h, 0.5 m/s^2 from 60 km/h);
* a look-ahead deceleration profile brakes for lower limits and stops at 0.5 m/s^2 (VECTO's
  driver deceleration above 60 km/h);
* when the cruise controller asks for less than the engine's drag torque the fuel is cut and the
  truck rolls in gear; the retarder then holds a reference 6 km/h above the active limit (the paper),
  the service brakes take what the retarder cannot;
* gears: the highest gear whose engine speed is at least 1000 rpm with 20 % torque reserve
  (VECTO ``TqReserve`` 20 %), otherwise the gear with the most full-load power; shifts held 3 s.

Modelling choices: wheel and tyre inertia enter an effective mass (VECTO axle inertia 14.9 kg m^2
per axle, 5 axles); engine and gearbox inertias and shift interruptions are neglected. Forces are
evaluated at the start of each step, the step is integrated at constant acceleration, and all powers
are evaluated at the step's mean speed, so work terms close exactly (energy balance in the audit).

Heat flows (the cooling plant's inputs):

* engine heat to coolant = 0.30 x fuel power, LHV 42.7 MJ/kg (physics.md: about 30 % of the fuel
  energy; diesel LHV 42.7-43 MJ/kg);
* retarder heat = retarder braking power (physics.md: all of it goes into the coolant);
* charge-air-cooler heat from a simple boost model: boost pressure ratio rises linearly with the
  brake torque fraction from 1 at zero torque to 3.0 at full load (typical heavy-duty diesel boost,
  estimate); compressor outlet temperature from isentropic compression with efficiency 0.75;
  air mass flow by speed-density, ``m = eta_v rho_im V_d n / 2`` with volumetric efficiency 0.92 and
  the intake manifold at ambient + 15 K after the cooler; heat = m c_p (T_2 - T_im), c_p 1005 J/(kg K).
  At 1200 rpm full load this gives about 0.4 kg/s of air (air/fuel ratio ~25) and ~50 kW.
"""
from __future__ import annotations

import dataclasses
import json
import math
import pathlib

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from aux_plant.routes import route_at
from aux_plant.trace import TRACE_FIELDS, Route, VehicleTrace

VECTO_DIR = pathlib.Path(__file__).resolve().parent / 'data' / 'vecto'
G_MPS2 = 9.81              # [m/s^2] gravity (VECTO uses 9.81)
RPM = 2.0 * math.pi / 60.0


class VehicleError(ValueError):
    """Vehicle data or simulation input that cannot be used; the message names the problem."""


def _read_json(path: pathlib.Path) -> dict:
    return json.loads(path.read_text(encoding='utf-8-sig'))['Body']


def _read_csv(path: pathlib.Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=',', skiprows=1, encoding='utf-8-sig', ndmin=2)


def _fit_loss(table: np.ndarray) -> tuple[float, float, float]:
    """Least-squares affine fit of a VECTO torque-loss map: loss = c0 + c1 n_rad_per_s + c2 |T| [N m]."""
    a = np.column_stack([np.ones(len(table)), table[:, 0] * RPM, np.abs(table[:, 1])])
    coef, *_ = np.linalg.lstsq(a, table[:, 2], rcond=None)
    return float(coef[0]), float(coef[1]), float(coef[2])


@dataclasses.dataclass(frozen=True)
class VehicleParams:
    """The 40 t truck; every value from the VECTO generic 40 t long-haul truck unless noted."""

    mass_kg: float                   # [kg] gross combination mass: 40 t (.vveh MassMax)
    curb_mass_kg: float              # [kg] tractor curb mass (.vveh CurbWeight), for reference
    cda_m2: float                    # [m^2] (.vveh CdA)
    wheel_radius_m: float            # [m] dynamic radius (.vveh rdyn)
    rolling_resistance: float        # [-] load-weighted RRC (.vveh axles 0.00555 / 0.00628; shares: note)
    axle_ratio: float                # [-] (.vgbx gear 0)
    gear_ratios: tuple[float, ...]   # [-] 12 gears (.vgbx)
    idle_speed_rad_per_s: float      # [rad/s] (.veng IdlingSpeed 560 rpm)
    full_load_speed_rad_per_s: np.ndarray  # [rad/s] (.vfld)
    full_load_torque_nm: np.ndarray        # [N m] (.vfld)
    drag_torque_nm: np.ndarray             # [N m] negative (.vfld)
    fuel_map: np.ndarray             # [n_rad_per_s, torque_nm, fuel_kg_per_s] rows (.vmap, g/h converted)
    gearbox_loss_indirect: tuple[float, float, float]  # loss fit of Indirect_Gear.vtlm
    gearbox_loss_direct: tuple[float, float, float]    # loss fit of Direct_Gear.vtlm
    axle_loss: tuple[float, float, float]              # loss fit of Axle.vtlm
    retarder_drag: tuple[float, float, float]          # fit of Retarder.vrlm (loss torque vs speed)
    air_density_kg_per_m3: float = 1.188   # VECTO's air density
    wheel_inertia_kg_m2: float = 5 * 14.9  # [kg m^2] 5 axles x 14.9 (.vveh axle inertia; trailer axles assumed equal)
    retarder_max_torque_nm: float = 3250.0  # [N m] secondary hydrodynamic retarder (Voith VR3250 class, estimate)
    retarder_max_power_w: float = 400e3     # [W] physics.md: 400 kW and more
    max_engine_speed_rad_per_s: float = 2100 * RPM  # [rad/s] end of the .vfld curve
    fuel_lhv_j_per_kg: float = 42.7e6       # [J/kg] physics.md
    fuel_density_kg_per_l: float = 0.835    # [kg/l] physics.md (832-835 g/l)
    coolant_heat_fraction: float = 0.30     # [-] of fuel power, physics.md
    displacement_m3: float = 0.01273        # [m^3] (.veng Displacement 12730 cm^3)

    @property
    def effective_mass_kg(self) -> float:
        return self.mass_kg + self.wheel_inertia_kg_m2 / self.wheel_radius_m ** 2

    def full_load_torque(self, speed_rad_per_s):
        return np.interp(speed_rad_per_s, self.full_load_speed_rad_per_s, self.full_load_torque_nm)

    def drag_torque(self, speed_rad_per_s):
        return np.interp(speed_rad_per_s, self.full_load_speed_rad_per_s, self.drag_torque_nm)

    def road_load_n(self, speed_mps, grade):
        """Rolling + aerodynamic + grade resistance [N]: m g (sin a + Crr cos a) + rho CdA v^2 / 2."""
        angle = np.arctan(grade)
        return (self.mass_kg * G_MPS2 * (np.sin(angle) + self.rolling_resistance * np.cos(angle))
                + 0.5 * self.air_density_kg_per_m3 * self.cda_m2 * np.asarray(speed_mps) ** 2)

    def fuel_rate_kg_per_s(self, speed_rad_per_s, torque_nm):
        """Fuel mass flow [kg/s] from the map (bilinear between the map's speed lines, see _fuel_interpolator).

        Torque is clipped to [drag, full load]; at or below the drag torque the fuel is cut (0).
        """
        n = np.clip(np.asarray(speed_rad_per_s, dtype=float), self.fuel_map[:, 0].min(), self.fuel_map[:, 0].max())
        drag = self.drag_torque(n)
        t = np.clip(np.asarray(torque_nm, dtype=float), drag, self.full_load_torque(n))
        n, t = np.broadcast_arrays(n, t)
        fuel = _fuel_interpolator(self)(np.stack([n, t], axis=-1))
        fuel = np.where(np.isfinite(fuel), fuel, 0.0)
        return np.where(np.asarray(torque_nm) <= drag + 1e-6, 0.0, np.maximum(fuel, 0.0))


_INTERPOLATORS: dict[int, RegularGridInterpolator] = {}


def _fuel_interpolator(vehicle: VehicleParams) -> RegularGridInterpolator:
    """Bilinear interpolator of the fuel map on a regular (speed line x torque) grid.

    The .vmap holds torque points on a few engine-speed lines, each line up to its full-load
    torque. Each line is resampled onto the union of the map's torques (linear, continued with the
    line's last slope above its full load, 0 below its drag torque), and scipy's
    RegularGridInterpolator interpolates bilinearly between lines. Unlike a Delaunay triangulation of
    the scattered points, this keeps the fuel strictly increasing with torque at every speed.
    """
    key = id(vehicle.fuel_map)
    if key not in _INTERPOLATORS:
        fmap = vehicle.fuel_map
        speeds = np.unique(fmap[:, 0])
        torques = np.unique(fmap[:, 1])
        grid = np.empty((len(speeds), len(torques)))
        for i, w in enumerate(speeds):
            line = fmap[np.isclose(fmap[:, 0], w)]
            line = line[np.argsort(line[:, 1])]
            t_line, f_line = line[:, 1], line[:, 2]
            values = np.interp(torques, t_line, f_line)
            slope = (f_line[-1] - f_line[-2]) / (t_line[-1] - t_line[-2])
            above = torques > t_line[-1]
            values[above] = f_line[-1] + slope * (torques[above] - t_line[-1])
            values[torques < t_line[0]] = 0.0
            grid[i] = values
        _INTERPOLATORS[key] = RegularGridInterpolator((speeds, torques), grid, bounds_error=False, fill_value=None)
    return _INTERPOLATORS[key]


_VEHICLE: VehicleParams | None = None


def load_vehicle(directory: str | pathlib.Path | None = None) -> VehicleParams:
    """The VECTO generic 40 t long-haul truck at 40 t gross mass."""
    global _VEHICLE
    if directory is None and _VEHICLE is not None:
        return _VEHICLE
    d = pathlib.Path(directory) if directory is not None else VECTO_DIR
    try:
        veh = _read_json(d / '40t_Long_Haul_Truck.vveh')
        eng = _read_json(d / '40t_Long_Haul_Truck.veng')
        gbx = _read_json(d / '40t_Long_Haul_Truck.vgbx')
        fld = _read_csv(d / '40t_Long_Haul_Truck.vfld')
        vmap = _read_csv(d / '40t_Long_Haul_Truck.vmap')
        loss_i = _read_csv(d / 'Indirect_Gear.vtlm')
        loss_d = _read_csv(d / 'Direct_Gear.vtlm')
        loss_a = _read_csv(d / 'Axle.vtlm')
        ret = _read_csv(d / 'Retarder.vrlm')
    except (OSError, KeyError, ValueError) as exc:
        raise VehicleError(f'{d}: cannot read the VECTO vehicle files: {exc}') from None
    axles = veh['AxleConfig']['Axles']
    # Load shares of the 40 t combination (VECTO SegmentTable class 5: truck 20 % / 25 %, trailer 55 %);
    # trailer tyres taken with the steer-axle RRC (estimate: no trailer tyre in the generic files).
    rrc = 0.20 * axles[0]['RRCISO'] + 0.25 * axles[1]['RRCISO'] + 0.55 * axles[0]['RRCISO']
    gears = gbx['Gears']
    ret_fit = np.polyfit(ret[:, 0] * RPM, ret[:, 1], 2)
    params = VehicleParams(
        mass_kg=veh['MassMax'] * 1000.0,
        curb_mass_kg=veh['CurbWeight'],
        cda_m2=veh['CdA'],
        wheel_radius_m=veh['rdyn'] / 1000.0,
        rolling_resistance=rrc,
        axle_ratio=gears[0]['Ratio'],
        gear_ratios=tuple(g['Ratio'] for g in gears[1:]),
        idle_speed_rad_per_s=eng['IdlingSpeed'] * RPM,
        full_load_speed_rad_per_s=fld[:, 0] * RPM,
        full_load_torque_nm=fld[:, 1],
        drag_torque_nm=fld[:, 2],
        fuel_map=np.column_stack([vmap[:, 0] * RPM, vmap[:, 1], vmap[:, 2] / 3.6e6]),
        gearbox_loss_indirect=_fit_loss(loss_i),
        gearbox_loss_direct=_fit_loss(loss_d),
        axle_loss=_fit_loss(loss_a[:, :3]),
        retarder_drag=(float(ret_fit[2]), float(ret_fit[1]), float(ret_fit[0])),
        displacement_m3=eng['Displacement'] * 1e-6,
    )
    if directory is None:
        _VEHICLE = params
    return params


# ----------------------------------------------------------------------------------------------
# Driveline: torque losses and their inversion (loss = c0 + c1 n + c2 |T|, always opposing motion).

def _loss(c, n, t):
    return c[0] + c[1] * n + c[2] * abs(t)


def _input_for_output(c, n, t_out_at_input):
    """Input torque T with T - loss(n, T) = t_out_at_input (the output torque referred to the input)."""
    x = t_out_at_input + c[0] + c[1] * n
    t = x / (1.0 - c[2])
    if t >= 0.0:
        return t
    return x / (1.0 + c[2])


def gearbox_loss_coef(vehicle: VehicleParams, gear: int):
    return vehicle.gearbox_loss_direct if vehicle.gear_ratios[gear - 1] == 1.0 else vehicle.gearbox_loss_indirect


def retarder_drag_nm(vehicle: VehicleParams, prop_speed_rad_per_s):
    c = vehicle.retarder_drag
    return c[0] + c[1] * prop_speed_rad_per_s + c[2] * prop_speed_rad_per_s ** 2


def driveline_losses_w(vehicle: VehicleParams, trace: VehicleTrace) -> np.ndarray:
    """Driveline loss power per step [W]: clutch slip + gearbox + retarder drag + axle (recomputed)."""
    gear = np.asarray(trace.gear, dtype=int)
    in_gear = gear > 0
    ratios = np.array((1.0,) + vehicle.gear_ratios)[gear]
    v_mean = np.maximum(trace.speed_mps + 0.5 * trace.acceleration_mps2 * trace.dt_s, 0.0)
    w_wheel = v_mean / vehicle.wheel_radius_m
    w_prop = w_wheel * vehicle.axle_ratio
    w_gear_in = w_prop * ratios
    w_e = trace.engine_speed_rad_per_s
    t_e = trace.engine_torque_nm
    direct = np.array([False] + [r == 1.0 for r in vehicle.gear_ratios])[gear]
    cg = np.where(direct[:, None], np.array(vehicle.gearbox_loss_direct)[None, :],
                  np.array(vehicle.gearbox_loss_indirect)[None, :])
    gb_loss_t = cg[:, 0] + cg[:, 1] * w_gear_in + cg[:, 2] * np.abs(t_e)
    t_go = (t_e - gb_loss_t) * ratios
    t_ret = np.where(w_prop > 0, trace.retarder_power_w / np.maximum(w_prop, 1e-9), 0.0)
    rd = retarder_drag_nm(vehicle, w_prop)
    t_p = t_go - t_ret - rd
    ca = vehicle.axle_loss
    ax_loss_t = ca[0] + ca[1] * w_prop + ca[2] * np.abs(t_p)
    slip = t_e * (w_e - w_gear_in)
    loss = slip + gb_loss_t * w_gear_in + rd * w_prop + ax_loss_t * w_prop
    return np.where(in_gear, loss, 0.0)


# ----------------------------------------------------------------------------------------------
# Driver look-ahead profile.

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


def _max_accel(v_mps: float) -> float:
    """VECTO declaration driver acceleration (Truck.vacc): 1 m/s^2 to 25 km/h, 0.5 from 60 km/h."""
    kmh = v_mps * 3.6
    if kmh <= 25.0:
        return 1.0
    if kmh >= 60.0:
        return 0.5
    return float(np.interp(kmh, [25.0, 50.0, 60.0], [1.0, 0.642857143, 0.5]))


@dataclasses.dataclass(frozen=True)
class _Profile:
    s_m: np.ndarray
    cruise_mps: np.ndarray   # cruise-control reference with look-ahead braking
    brake_mps: np.ndarray    # retarder reference
    stops_m: np.ndarray
    stops_s: np.ndarray


def _speed_profile(route: Route, grid_m: float = 10.0) -> _Profile:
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
    return _Profile(s, cruise, brake, stops_m, route.stop_duration_s[stop_idx])


# ----------------------------------------------------------------------------------------------
# The simulation.

def simulate_route(route: Route, vehicle: VehicleParams | None = None, dt_s: float = 1.0,
                   ambient_temp_degc: float = 20.0) -> VehicleTrace:
    """Drive a whole route from standstill at 0 m to standstill at its end."""
    return _simulate(route, vehicle, dt_s, ambient_temp_degc, 0.0, 0.0, None)


def simulate_from(route: Route, start_distance_m: float, start_speed_mps: float, duration_s: float,
                  vehicle: VehicleParams | None = None, dt_s: float = 1.0,
                  ambient_temp_degc: float = 20.0) -> VehicleTrace:
    """Forecast: the same driver and vehicle from a state mid-route, time from 0, for duration_s
    (or until the route ends)."""
    if not 0.0 <= start_distance_m <= route.length_m:
        raise VehicleError(f'start_distance_m {start_distance_m} outside route {route.name} (0..{route.length_m} m)')
    if not start_speed_mps >= 0.0:
        raise VehicleError(f'start_speed_mps must be >= 0, got {start_speed_mps}')
    if not duration_s > 0.0:
        raise VehicleError(f'duration_s must be > 0, got {duration_s}')
    return _simulate(route, vehicle, dt_s, ambient_temp_degc, float(start_distance_m), float(start_speed_mps),
                     float(duration_s))


def _simulate(route, vehicle, dt_s, ambient_temp_degc, s0, v0, duration_s) -> VehicleTrace:
    if not (isinstance(dt_s, (int, float)) and 0.0 < dt_s <= 10.0):
        raise VehicleError(f'dt_s must be in (0, 10] s, got {dt_s!r}')
    if not math.isfinite(ambient_temp_degc) or not -50.0 <= ambient_temp_degc <= 60.0:
        raise VehicleError(f'ambient_temp_degc must be in -50..60 degC, got {ambient_temp_degc!r}')
    veh = vehicle or load_vehicle()
    prof = _speed_profile(route)
    length = route.length_m
    m = veh.mass_kg
    m_eff = veh.effective_mass_kg
    r = veh.wheel_radius_m
    ia = veh.axle_ratio
    ratios = veh.gear_ratios
    n_gears = len(ratios)
    crr, rho_cda = veh.rolling_resistance, 0.5 * veh.air_density_kg_per_m3 * veh.cda_m2
    idle = veh.idle_speed_rad_per_s
    wmax = veh.max_engine_speed_rad_per_s
    fl_w, fl_t, dr_t = (list(map(float, a)) for a in (veh.full_load_speed_rad_per_s, veh.full_load_torque_nm,
                                                       veh.drag_torque_nm))
    ca = veh.axle_loss
    cgs = [gearbox_loss_coef(veh, g) for g in range(1, n_gears + 1)]
    rdc = veh.retarder_drag
    seg_s = route.distance_m
    seg_grade = route.grade
    n_seg = len(seg_s)
    prof_s, prof_c, prof_b = prof.s_m, prof.cruise_mps, prof.brake_mps
    grid = prof_s[1] - prof_s[0]
    stops = list(zip(prof.stops_m.tolist(), prof.stops_s.tolist()))
    stops = [(sm, st) for sm, st in stops if sm > s0 + 1e-9 or (s0 == 0.0 and sm == 0.0)]

    import bisect

    def interp(x, xs, ys):
        return float(np.interp(x, xs, ys))

    max_steps = int((duration_s if duration_s is not None else 20.0 * length / 5.0 + 36000.0) / dt_s) + 2
    rows = {name: [] for name in ('t', 's', 'v', 'a', 'grade', 'gear', 'we', 'te', 'pret', 'pbrake', 'pdrive', 'cut')}
    s, v, t = s0, v0, 0.0
    gear = 0
    last_shift_t = -1e9
    standing = 0.0
    stop_i = 0
    if stops and stops[0][0] <= s + 1e-9:
        standing = stops[0][1]
        stop_i = 1
    seg_k = 0
    last_stop_m = s0 if v0 == 0.0 else -1e9
    for _ in range(max_steps):
        if duration_s is not None and t >= duration_s - 1e-9:
            break
        if duration_s is None and s >= length - 1e-6 and standing <= 0.0 and v <= 1e-9:
            break
        if duration_s is not None and s >= length - 1e-6 and v <= 1e-9:
            break
        while seg_k + 1 < n_seg and seg_s[seg_k + 1] <= s:
            seg_k += 1
        grade = float(seg_grade[seg_k])
        ang = math.atan(grade)
        f_road = m * G_MPS2 * (math.sin(ang) + crr * math.cos(ang)) + rho_cda * v * v
        if standing > 0.0 or (s >= length - 1e-6 and v <= 1e-9):
            # Standstill: engine idles in neutral, brakes hold the truck.
            for key, val in (('t', t), ('s', s), ('v', 0.0), ('a', 0.0), ('grade', grade), ('gear', 0),
                             ('we', idle), ('te', 0.0), ('pret', 0.0), ('pbrake', 0.0), ('pdrive', 0.0),
                             ('cut', 0.0)):
                rows[key].append(val)
            standing -= dt_s
            t += dt_s
            v = 0.0
            continue
        # References at the current position.
        kk = min(int(s / grid), len(prof_s) - 2)
        frac = (s - prof_s[kk]) / grid
        v_cc = prof_c[kk] + (prof_c[kk + 1] - prof_c[kk]) * min(max(frac, 0.0), 1.0)
        v_br = prof_b[kk] + (prof_b[kk + 1] - prof_b[kk]) * min(max(frac, 0.0), 1.0)
        next_stop = stops[stop_i][0] if stop_i < len(stops) else length
        if s - last_stop_m < 2.0 * grid and kk + 3 < len(prof_s):
            # Leaving a stop: drive off towards the reference just beyond it.
            v_cc = max(v_cc, prof_c[kk + 3])
            v_br = max(v_br, prof_b[kk + 3])
        if next_stop - s < 50.0:
            v_cc = max(v_cc, CREEP_MPS)
            v_br = max(v_br, CREEP_MPS)
        a_max = _max_accel(v)
        a_cc = min((v_cc - v) / CRUISE_TAU_S, a_max)
        a_cc = max(a_cc, -1.0)
        f_cc = m_eff * a_cc + f_road
        # Gear choice.
        w_wheel = v / r
        if t - last_shift_t >= SHIFT_HOLD_S or gear == 0:
            best, best_power, best_power_gear = 0, -1.0, 1
            need_wheel_t = max(f_cc, 0.0) * r
            chosen = 0
            for g in range(n_gears, 0, -1):
                we_g = w_wheel * ia * ratios[g - 1]
                if we_g > wmax * 0.95:
                    continue
                t_need = need_wheel_t / (ia * ratios[g - 1]) * 1.06 + 30.0
                t_full = interp(max(we_g, idle), fl_w, fl_t)
                if we_g >= MIN_CRUISE_RPM * RPM and t_need <= (1.0 - TORQUE_RESERVE) * t_full:
                    chosen = g
                    break
                p_full = t_full * max(we_g, idle)
                if p_full > best_power and (we_g >= DOWNSHIFT_RPM * RPM or g == 1):
                    best_power, best_power_gear = p_full, g
            if chosen == 0:
                chosen = best_power_gear
            if gear > 0 and chosen != gear:
                we_cur = w_wheel * ia * ratios[gear - 1]
                cur_ok = (DOWNSHIFT_RPM * RPM <= we_cur <= UPPER_RPM * RPM
                          and need_wheel_t / (ia * ratios[gear - 1]) * 1.06 + 30.0
                          <= 0.95 * interp(we_cur, fl_w, fl_t))
                better = chosen > gear and we_cur > 1250 * RPM
                if not cur_ok or better or v < 3.0:
                    gear, last_shift_t = chosen, t
            elif gear == 0:
                gear, last_shift_t = chosen, t
        ratio = ratios[gear - 1]
        cg = cgs[gear - 1]
        w_prop = w_wheel * ia
        w_gin = w_prop * ratio
        w_e = min(max(w_gin, 700.0 * RPM if gear <= 2 and w_gin < idle * 1.25 else idle), wmax)
        t_full = interp(w_e, fl_w, fl_t)
        t_drag = interp(w_e, fl_w, dr_t)
        rd = rdc[0] + rdc[1] * w_prop + rdc[2] * w_prop * w_prop
        # Engine torque that gives the cruise force.
        t_p_need = _input_for_output(ca, w_prop, f_cc * r / ia)
        t_e_need = _input_for_output(cg, w_gin, (t_p_need + rd) / ratio)
        t_ret = 0.0
        f_brake = 0.0
        if t_e_need >= t_drag:
            t_e = min(t_e_need, t_full)
        else:
            t_e = t_drag
            # Retarder/brakes hold the brake reference.
            a_b = max(min((v_br - v) / CRUISE_TAU_S, a_max), -1.5)
            f_need = m_eff * a_b + f_road
            t_go = (t_e - _loss(cg, w_gin, t_e)) * ratio
            t_p0 = t_go - rd
            f_free = (t_p0 - _loss(ca, w_prop, t_p0)) * ia / r
            if f_need < f_free:
                t_p_need = _input_for_output(ca, w_prop, f_need * r / ia)
                t_ret_need = t_go - rd - t_p_need
                t_ret_cap = min(veh.retarder_max_torque_nm, veh.retarder_max_power_w / max(w_prop, 1e-6))
                t_ret = min(t_ret_need, t_ret_cap) if v > 2.0 else 0.0
                t_p = t_go - rd - t_ret
                f_after = (t_p - _loss(ca, w_prop, t_p)) * ia / r
                f_brake = max(f_after - f_need, 0.0)
        t_go = (t_e - _loss(cg, w_gin, t_e)) * ratio
        t_p = t_go - rd - t_ret
        f_wheel = (t_p - _loss(ca, w_prop, t_p)) * ia / r - f_brake
        a = (f_wheel - f_road) / m_eff
        v_next = v + a * dt_s
        step_dt = dt_s
        if v_next < 0.0:  # stop within the step (braking or a climb beyond the engine)
            v_next = 0.0
        ds = 0.5 * (v + v_next) * step_dt
        extra_brake_j = 0.0
        s_next = s + ds
        if s_next >= next_stop - 1e-9:
            # Arrive at the stop: snap onto it; the kinetic energy left goes into the service brakes.
            s_next = next_stop
            ds = s_next - s
            extra_brake_j = 0.5 * m_eff * v_next * v_next
            v_next = 0.0
            if stop_i < len(stops):
                standing = stops[stop_i][1]
                stop_i += 1
                last_stop_m = next_stop
        v_mean = ds / step_dt
        slipping = w_gin < idle * 1.25 and gear <= 2
        if not slipping:  # engine speed at the step's mean speed: every power below is at v_mean
            w_e = min(max(w_prop * ratio * (v_mean / v if v > 0 else 1.0), 0.0), wmax)
        a_rep = (v_next - v) / step_dt
        p_drive = (m_eff * a_rep + f_road) * v_mean
        p_ret = t_ret * w_prop * (v_mean / v if v > 0 else 0.0)
        p_brake = f_brake * v_mean + extra_brake_j / step_dt
        for key, val in (('t', t), ('s', s), ('v', v), ('a', a_rep), ('grade', grade), ('gear', gear),
                         ('we', w_e), ('te', t_e), ('pret', p_ret), ('pbrake', p_brake), ('pdrive', p_drive),
                         ('cut', 1.0 if t_e <= t_drag + 1e-9 else 0.0)):
            rows[key].append(val)
        s, v, t = s_next, v_next, t + step_dt
    else:
        if duration_s is None:
            raise VehicleError(f'route {route.name}: the truck did not reach the end within {max_steps} steps')
    arrays = {k: np.asarray(vals, dtype=float) for k, vals in rows.items()}
    return _finish_trace(route, veh, arrays, ambient_temp_degc)


def charge_air_heat_w(vehicle: VehicleParams, engine_speed_rad_per_s, engine_torque_nm, ambient_temp_degc):
    """Charge-air-cooler heat [W] from the boost model in the module docstring."""
    w = np.asarray(engine_speed_rad_per_s, dtype=float)
    load = np.clip(np.asarray(engine_torque_nm, dtype=float) / np.max(vehicle.full_load_torque_nm), 0.0, 1.0)
    pr = 1.0 + (3.0 - 1.0) * load                      # boost pressure ratio (estimate, 3.0 at full load)
    t1 = ambient_temp_degc + 273.15
    t2 = t1 * (1.0 + (pr ** (0.4 / 1.4) - 1.0) / 0.75)  # isentropic compressor, efficiency 0.75
    t_im = t1 + 15.0                                   # after the charge-air cooler
    rho = pr * 101325.0 / (287.0 * t_im)
    m_air = 0.92 * rho * vehicle.displacement_m3 * (w / (2.0 * math.pi)) / 2.0
    return np.maximum(m_air * 1005.0 * (t2 - t_im), 0.0)


def _finish_trace(route, veh, arr, ambient_temp_degc) -> VehicleTrace:
    """Vectorised post-processing: fuel map lookup, heat flows, altitude, electrical load."""
    from aux_plant.auxiliaries import default_electrical_load_w
    n = len(arr['t'])
    we, te = arr['we'], arr['te']
    injected = arr['cut'] < 0.5
    fuel = np.where(injected, veh.fuel_rate_kg_per_s(we, np.maximum(te, veh.drag_torque(we) + 1e-3)), 0.0)
    where = route_at(route, arr['s'])
    fuel_power = fuel * veh.fuel_lhv_j_per_kg
    ambient = np.full(n, float(ambient_temp_degc))
    trace = VehicleTrace(
        route_name=route.name,
        time_s=arr['t'],
        distance_m=arr['s'],
        speed_mps=arr['v'],
        acceleration_mps2=arr['a'],
        grade=arr['grade'],
        altitude_m=where['altitude_m'],
        gear=arr['gear'].astype(int),
        engine_speed_rad_per_s=we,
        engine_torque_nm=te,
        fuel_rate_kg_per_s=fuel,
        fuel_injected=injected.astype(int),
        drive_power_w=arr['pdrive'],
        retarder_power_w=arr['pret'],
        brake_power_w=arr['pbrake'],
        engine_heat_to_coolant_w=veh.coolant_heat_fraction * fuel_power,
        retarder_heat_w=arr['pret'].copy(),
        charge_air_heat_w=np.where(injected, charge_air_heat_w(veh, we, te, ambient_temp_degc), 0.0),
        ambient_temp_degc=ambient,
        electrical_load_w=default_electrical_load_w(arr['t'], ambient),
    )
    assert set(TRACE_FIELDS) <= set(trace.as_dict())
    return trace


def trace_fuel_l_per_100km(trace: VehicleTrace, vehicle: VehicleParams | None = None) -> float:
    """Whole-truck fuel consumption over a trace [l/100 km] (without auxiliaries)."""
    veh = vehicle or load_vehicle()
    fuel_kg = float(np.sum(trace.fuel_rate_kg_per_s) * trace.dt_s)
    dist = float(trace.distance_m[-1] - trace.distance_m[0] + trace.speed_mps[-1] * trace.dt_s)
    return fuel_kg / veh.fuel_density_kg_per_l / (dist / 1e5)
