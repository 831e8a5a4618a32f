"""
Powertrain of the truck: fuel map, driveline losses, retarder drag and charge-air heat.
The engine's fuel map, the driveline's torque losses and their inversion, the retarder's drag, and
the charge-air heat of the engine's air path.

Fuel from the VECTO .vmap by bilinear interpolation between its speed lines on a regular grid (scipy
RegularGridInterpolator; strictly increasing in torque). Driveline: the VECTO gear and axle loss maps
fitted as loss = c0 + c1 n + c2 |T| (least squares over the map points), always opposing motion; the
retarder's drag map as a quadratic in speed. The boost model of the charge-air heat: doc/truck.md.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from aux_common.signals import VehicleTrace

if TYPE_CHECKING:
    from aux_truck.vehicle import VehicleParams


# id(fuel map) -> (the map, its interpolator); the map is kept so that its id cannot be reused by another array
_INTERPOLATORS: dict[int, tuple[np.ndarray, RegularGridInterpolator]] = {}


def fuel_interpolator(vehicle: VehicleParams) -> RegularGridInterpolator:
    """
    Bilinear interpolator of the fuel map on a regular (speed line x torque) grid.

    The .vmap holds torque points on a few engine-speed lines, each line up to its full-load
    torque. Each line is resampled onto the union of the map's torques (linear, continued with the
    line's last slope above its full load, 0 below its drag torque), and scipy's
    RegularGridInterpolator interpolates bilinearly between lines. Unlike a Delaunay triangulation of
    the scattered points, this keeps the fuel strictly increasing with torque at every speed.
    """
    fmap = vehicle.fuel_map
    key = id(fmap)
    if key not in _INTERPOLATORS:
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
        _INTERPOLATORS[key] = (fmap, RegularGridInterpolator((speeds, torques), grid, bounds_error=False,
                                                             fill_value=None))
    return _INTERPOLATORS[key][1]


def torque_loss_nm(c, n, t):
    return c[0] + c[1] * n + c[2] * abs(t)


def input_torque_for_output_nm(c, n, t_out_at_input):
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
