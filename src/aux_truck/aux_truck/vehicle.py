"""
The truck's parameters, read from VECTO vehicle files: the generic 40 t truck, or the class-5 tractor.

The default is the VECTO generic 40 t long-haul truck (2015), files in ``aux_truck/data/vecto/``: curb
mass, CdA, dynamic wheel radius, tyre rolling resistance, the 12-speed AMT and axle ratio, gear and
axle torque-loss maps, the engine's full-load and drag curves and fuel map, the retarder's drag map.
``load_vehicle('vecto_class5_tractor')`` is the truck of VECTO's official declaration results
(``Class5_Tractor_DECL.vsum``), read from its job file in ``aux_truck/data/vecto_class5_tractor/``
with VECTO's declaration rules (load-dependent rolling resistance, cross-wind-corrected CdA, the
standard gearbox losses; aux_truck.declaration). Both are EUPL data, see the NOTICEs there. What
each value is and where the others come from: doc/truck.md and doc/sources.md.
"""
from __future__ import annotations

import dataclasses
import json
import math
import pathlib

import numpy as np

from aux_common.units import G_MPS2, RPM

VECTO_DIR = pathlib.Path(__file__).resolve().parent / 'data' / 'vecto'
CLASS5_DIR = pathlib.Path(__file__).resolve().parent / 'data' / 'vecto_class5_tractor'
# The bundled vehicle configurations by name (load_vehicle accepts these or a directory).
VEHICLE_CONFIGS = {'generic_40t': VECTO_DIR, 'vecto_class5_tractor': CLASS5_DIR}
SPLIT_SPEED_LINE_RPM = 1.0  # [rpm] fuel-map speed lines closer than this are one line (the 325 kW map: 750.9/751)


class VehicleError(ValueError):
    """Vehicle data or simulation input that cannot be used; the message names the problem."""


def _read_json(path: pathlib.Path) -> dict:
    return json.loads(path.read_text(encoding='utf-8-sig'))['Body']


def _read_csv(path: pathlib.Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=',', skiprows=1, encoding='utf-8-sig', ndmin=2)


def merge_speed_lines(vmap: np.ndarray, tolerance_rpm: float = SPLIT_SPEED_LINE_RPM) -> np.ndarray:
    """
    The fuel map with speed lines closer than tolerance_rpm merged into one, at their mean speed [rpm].

    The 325 kW map writes its lines' drag and idle points at 751 rpm and the rest at 750.9 rpm (also
    1203.6/1204, ...); taken as separate lines, each half-line was resampled with its last slope and
    the fuel came out up to +51 % wrong between them. Maps without split lines come back unchanged.
    """
    speeds = np.unique(vmap[:, 0])
    if speeds.size < 2 or np.min(np.diff(speeds)) >= tolerance_rpm:
        return vmap
    merged = vmap.copy()
    start = 0
    for k in range(1, speeds.size + 1):
        if k == speeds.size or speeds[k] - speeds[start] >= tolerance_rpm:
            group = speeds[start:k]
            merged[np.isin(vmap[:, 0], group), 0] = float(np.mean(group))
            start = k
    return merged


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
    retarder_max_power_w: float = 400e3     # [W] hydrodynamic retarder, 400 kW and more (doc/sources.md)
    max_engine_speed_rad_per_s: float = 2100 * RPM  # [rad/s] end of the .vfld curve
    fuel_lhv_j_per_kg: float = 42.7e6       # [J/kg] diesel lower heating value (VECTO, doc/sources.md)
    fuel_density_kg_per_l: float = 0.835    # [kg/l] diesel, 0.832-0.836 (estimate, doc/sources.md)
    coolant_heat_fraction: float = 0.30     # [-] of fuel power to the coolant (doc/sources.md)
    displacement_m3: float = 0.01273        # [m^3] (.veng Displacement 12730 cm^3)
    engine_inertia_kg_m2: float = 0.0       # [kg m^2] (.veng Inertia); used by the VECTO driver option only
    traction_interruption_s: float = 0.0    # [s] per gear shift (.vgbx TracInt); VECTO driver option only
    # (speed [m/s], CdA [m^2]) of VECTO's cross-wind correction; None: the constant cda_m2
    cda_curve: tuple[np.ndarray, np.ndarray] | None = None
    # (load share, RRC_ISO, Fz_ISO [N], wheels) per axle for VECTO's load-dependent rolling resistance, by
    # mission group ('long_haul', 'other'); None: the constant rolling_resistance at every mass
    axle_loads: dict | None = None
    rolling_resistance_exponent: float = 0.9  # [-] VECTO Physics.RollResistanceExponent
    name: str = 'generic_40t'

    @property
    def effective_mass_kg(self) -> float:
        return self.mass_kg + self.wheel_inertia_kg_m2 / self.wheel_radius_m ** 2

    def cda_at(self, speed_mps):
        """The CdA [m^2] at a speed: the constant cda_m2, or the cross-wind-corrected curve."""
        if self.cda_curve is None:
            return self.cda_m2
        return np.interp(speed_mps, self.cda_curve[0], self.cda_curve[1])

    def at_mass(self, mass_kg: float, mission: str = 'long_haul') -> 'VehicleParams':
        """
        The same truck at another gross mass.

        With ``axle_loads`` the rolling resistance follows VECTO's load-dependent formula for the
        mission's axle load shares; without, it stays (the generic truck's constant RRC).
        """
        if not (isinstance(mass_kg, (int, float)) and math.isfinite(mass_kg) and mass_kg > self.curb_mass_kg):
            raise VehicleError(f'gross mass {mass_kg!r} kg must be above the curb mass {self.curb_mass_kg:g} kg')
        if self.axle_loads is None:
            return dataclasses.replace(self, mass_kg=float(mass_kg))
        from aux_truck.declaration import vecto_rolling_resistance
        group = 'long_haul' if mission == 'long_haul' else 'other'
        rrc = vecto_rolling_resistance(float(mass_kg), self.axle_loads[group], self.rolling_resistance_exponent)
        return dataclasses.replace(self, mass_kg=float(mass_kg), rolling_resistance=rrc)

    def full_load_torque(self, speed_rad_per_s):
        return np.interp(speed_rad_per_s, self.full_load_speed_rad_per_s, self.full_load_torque_nm)

    def drag_torque(self, speed_rad_per_s):
        return np.interp(speed_rad_per_s, self.full_load_speed_rad_per_s, self.drag_torque_nm)

    def road_load_n(self, speed_mps, grade):
        """Rolling + aerodynamic + grade resistance [N]: m g (sin a + Crr cos a) + rho CdA v^2 / 2."""
        angle = np.arctan(grade)
        return (self.mass_kg * G_MPS2 * (np.sin(angle) + self.rolling_resistance * np.cos(angle))
                + 0.5 * self.air_density_kg_per_m3 * self.cda_at(speed_mps) * np.asarray(speed_mps) ** 2)

    def fuel_rate_kg_per_s(self, speed_rad_per_s, torque_nm):
        """
        Fuel mass flow [kg/s] from the map (bilinear between the map's speed lines, see _fuel_interpolator).

        Torque is clipped to [drag, full load]; at or below the drag torque the fuel is cut (0).
        """
        n = np.clip(np.asarray(speed_rad_per_s, dtype=float), self.fuel_map[:, 0].min(), self.fuel_map[:, 0].max())
        drag = self.drag_torque(n)
        t = np.clip(np.asarray(torque_nm, dtype=float), drag, self.full_load_torque(n))
        n, t = np.broadcast_arrays(n, t)
        from aux_truck.powertrain import fuel_interpolator
        fuel = fuel_interpolator(self)(np.stack([n, t], axis=-1))
        fuel = np.where(np.isfinite(fuel), fuel, 0.0)
        return np.where(np.asarray(torque_nm) <= drag + 1e-6, 0.0, np.maximum(fuel, 0.0))


_VEHICLE: VehicleParams | None = None


def load_vehicle(directory: str | pathlib.Path | None = None) -> VehicleParams:
    """
    A truck from VECTO files: None (the generic 40 t truck at 40 t), a name of VEHICLE_CONFIGS, or a directory.

    A directory with a VECTO job file (``*.vecto``) is read through the job (``vecto_class5_tractor``);
    one without is read by the generic truck's file names (``40t_Long_Haul_Truck.*``).
    """
    global _VEHICLE
    if directory is None and _VEHICLE is not None:
        return _VEHICLE
    if directory is not None and str(directory) in VEHICLE_CONFIGS:
        d = VEHICLE_CONFIGS[str(directory)]
    else:
        d = pathlib.Path(directory) if directory is not None else VECTO_DIR
    if directory is not None and d.is_dir() and any(d.glob('*.vecto')):
        return _load_job(d)
    if directory is not None and not d.is_dir():
        raise VehicleError(f'{directory}: not a vehicle ({", ".join(VEHICLE_CONFIGS)}) nor a directory of '
                           'VECTO vehicle files')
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
    vmap = merge_speed_lines(vmap)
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
        engine_inertia_kg_m2=float(eng.get('Inertia', 0.0)),
        traction_interruption_s=float(gbx.get('TracInt', 0.0)),
    )
    if directory is None:
        _VEHICLE = params
    return params


def _standard_loss_table(c0_nm: float, per_rpm_nm: float, per_nm: float, floor_nm: float = 0.0,
                         min_rpm: float = 600.0, torque_offset_nm: float = 200.0) -> np.ndarray:
    """
    A loss map [rpm, N m, N m] of VECTO's standard values on the grid of the XML's tables (0-2500 rpm, +/-5500 N m).

    loss = c0 + per_rpm max(n, min_rpm) + per_nm max(|T| - torque_offset, 0), at least floor_nm.
    """
    speeds = np.array([0.0, 600.0, 900.0, 1200.0, 1600.0, 2000.0, 2500.0])
    torques = np.array([0.0, 200.0, 400.0, 600.0, 900.0, 1200.0, 1600.0, 2000.0, 2500.0, 3000.0, 3500.0, 4000.0,
                        4500.0, 5000.0, 5500.0])
    torques = np.concatenate([-torques[:0:-1], torques])
    n, t = np.meshgrid(speeds, torques, indexing='ij')
    loss = c0_nm + per_rpm_nm * np.maximum(n, min_rpm) + per_nm * np.maximum(np.abs(t) - torque_offset_nm, 0.0)
    return np.column_stack([n.ravel(), t.ravel(), np.maximum(loss, floor_nm).ravel()])


def _load_job(d: pathlib.Path) -> VehicleParams:
    """A truck through its VECTO job file and VECTO's declaration rules (the class-5 tractor's layout)."""
    from aux_common.config import read_yaml
    from aux_truck import declaration as decl
    jobs = sorted(d.glob('*.vecto'))
    try:
        job = _read_json(jobs[0])
        veh = _read_json(d / job['VehicleFile'])
        eng = _read_json(d / job['EngineFile'])
        gbx = _read_json(d / job['GearboxFile'])
        fuel = eng['Fuels'][0] if 'Fuels' in eng else eng
        fld = _read_csv(d / eng['FullLoadCurve'])
        vmap = _read_csv(d / fuel['FuelMap'])
        extra = read_yaml(d / 'declaration.yaml', 'declaration facts', VehicleError)
        ret = _read_csv((d / extra['retarder_loss_map']).resolve())
        seg_keys = extra['segment']
        seg = decl.segment(seg_keys['vehicle_category'], seg_keys['axle_configuration'],
                           float(seg_keys['gross_vehicle_mass_t']))
        trl = decl.trailer(seg.trailer)
        axles = veh['AxleConfig']['Axles']
        driven = next(a for a in axles if a.get('Type') == 'VehicleDriven')
        std = extra['standard_losses']
    except (OSError, KeyError, ValueError, IndexError, StopIteration, decl.DeclarationError) as exc:
        raise VehicleError(f'{d}: cannot read the VECTO job and its files: {exc}') from None
    tractor_wheels = [4 if a['TwinTyres'] else 2 for a in axles]
    trailer_inertia, _, _ = decl.wheel(trl.wheels)
    trl_axle = extra['trailer_axles']

    def axle_loads(group: str):
        truck = [(share, a['RRCISO'], a['FzISO'], n)
                 for share, a, n in zip(seg.truck_axle_shares[group], axles, tractor_wheels)]
        per = seg.trailer_axle_share[group] / trl.axles
        return tuple(truck + [(per, trl_axle['rrc'], trl_axle['fz_iso_n'], 2)] * trl.axles)

    loads = {'long_haul': axle_loads('long_haul'), 'other': axle_loads('other')}
    mass_full = decl.FULL_GROSS_MASS_KG
    gears = gbx['Gears']
    ret_fit = np.polyfit(ret[:, 0] * RPM, ret[:, 1], 2)
    vmap = merge_speed_lines(vmap)
    cda0 = float(veh['CdA'])
    crosswind = decl.crosswind_cda_curve(cda0, seg.height_m, seg.crosswind_long_haul)
    wheel_inertia = (sum(a['Inertia'] * n for a, n in zip(axles, tractor_wheels))
                     + trailer_inertia * 2 * trl.axles)
    rdyn = float(veh.get('rdyn') or 0.0)
    radius_m = rdyn / 1000.0 if rdyn > 0.0 else decl.dynamic_radius_m(driven['Wheels'], extra['rim'])
    idle_rpm = float(veh.get('IdlingSpeed') or eng['IdlingSpeed'])
    exponent = float(extra['rolling_resistance_exponent'])
    params = VehicleParams(
        mass_kg=mass_full,
        curb_mass_kg=float(veh['CurbWeight']),
        cda_m2=cda0,
        wheel_radius_m=radius_m,
        rolling_resistance=decl.vecto_rolling_resistance(mass_full, loads['long_haul'], exponent),
        axle_ratio=gears[0]['Ratio'],
        gear_ratios=tuple(g['Ratio'] for g in gears[1:]),
        idle_speed_rad_per_s=idle_rpm * RPM,
        full_load_speed_rad_per_s=fld[:, 0] * RPM,
        full_load_torque_nm=fld[:, 1],
        drag_torque_nm=fld[:, 2],
        fuel_map=np.column_stack([vmap[:, 0] * RPM, vmap[:, 1], vmap[:, 2] / 3.6e6]),
        gearbox_loss_indirect=_fit_loss(_standard_loss_table(**std['indirect_gear'])),
        gearbox_loss_direct=_fit_loss(_standard_loss_table(**std['direct_gear'])),
        axle_loss=_fit_loss(_standard_loss_table(std['axle']['c0_nm'], 0.0, std['axle']['per_nm'],
                                                 std['axle']['floor_nm'], torque_offset_nm=0.0)),
        retarder_drag=(float(ret_fit[2]), float(ret_fit[1]), float(ret_fit[0])),
        wheel_inertia_kg_m2=float(wheel_inertia),
        max_engine_speed_rad_per_s=float(fld[-1, 0]) * RPM,
        fuel_density_kg_per_l=float(extra['fuel_density_kg_per_l']),
        displacement_m3=float(eng['Displacement']) * 1e-6,
        engine_inertia_kg_m2=float(eng.get('Inertia', 0.0)),
        traction_interruption_s=float(gbx.get('TracInt', 0.0)),
        cda_curve=crosswind,
        axle_loads=loads,
        rolling_resistance_exponent=exponent,
        name=d.name,
    )
    return params


def vehicle_auxiliaries_w(directory: str | pathlib.Path, mission: str) -> dict[str, float]:
    """The declared auxiliary crank powers [W] of a job-file truck by mission (its ``declaration.yaml``)."""
    from aux_common.config import read_yaml
    d = VEHICLE_CONFIGS.get(str(directory), pathlib.Path(directory))
    extra = read_yaml(d / 'declaration.yaml', 'declaration facts', VehicleError)
    try:
        return {k: float(v) for k, v in extra['auxiliaries_w'][mission].items()}
    except KeyError:
        raise VehicleError(f'{d}/declaration.yaml: no auxiliary powers for mission {mission!r}') from None
