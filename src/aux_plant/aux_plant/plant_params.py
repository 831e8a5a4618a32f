"""
Parameters of the cooling and electrical plant: schema, YAML loader, writer.

A parameter file is a YAML mapping with ``variant: mechanical | electric``, optionally
``electrical_variant: NAME`` (an electrical variant of aux_common.config whose generator, buffer and
fan drive replace the file's), and one section per component; every leaf is
``name: {value: V, source: "where V comes from"}`` so each number carries its origin (a public
reference, a derivation, "estimate" or "fitted"; written out in doc/sources.md), in the spirit of
the paper's Table 2. Parameters are addressed by dotted names
(``radiator.air_side_ua_design_w_per_k``), which is also how ``calibrate --params`` names them.

The loader rejects unknown names, missing names, wrong types and out-of-range values with a
:class:`PlantParamsError` naming the file and the key.

One truck: the water pump, the fan wheel, the viscous clutch and the electrical load are the fuel
audit's (``src/aux_truck/config/auxiliaries_new.yaml``, :data:`SHARED_AUX_SET`); the shipped plant
files do not hold them, the loader fills them in (:func:`shared_truck_values`). In the electric variant
the motors' rated shaft power (``electric_drive.*_motor_power_w``) sets the pump's and the fan's top
speed; the shared machine is then described at that speed (affinity laws, the same machine). A file that gives one of
these entries itself (a calibrated file written by :meth:`PlantParams.to_yaml`) keeps its value.
"""
from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Any, Mapping

from aux_common.config import package_file, read_yaml
from aux_truck.auxiliaries import load_aux_params
from aux_truck.components import RPM, Turbomachine, ViscousClutch

VARIANTS = ('mechanical', 'electric')


class PlantParamsError(ValueError):
    """A plant parameter file or value that cannot be used; the message names the file and key."""


# name -> (kind, lower bound, upper bound); kind 'float', 'bool' or 'list' (list of floats) or 'table'
# (list of lists of floats). Bounds apply to every element of lists and tables.
_F, _B, _L, _T = 'float', 'bool', 'list', 'table'
SPEC: dict[str, tuple[str, float, float]] = {
    'integration.max_substep_s': (_F, 0.01, 5.0),
    'coolant.specific_heat_j_per_kg_k': (_F, 2000.0, 4300.0),
    'coolant.density_kg_per_m3': (_F, 900.0, 1200.0),
    'air.specific_heat_j_per_kg_k': (_F, 990.0, 1020.0),
    'air.density_kg_per_m3': (_F, 0.9, 1.4),
    'engine.coolant_mass_kg': (_F, 1.0, 200.0),
    'engine.metal_heat_capacity_j_per_k': (_F, 1e3, 5e6),
    'engine.metal_to_coolant_ua_w_per_k': (_F, 100.0, 1e5),
    'engine.flow_resistance_pa_s2_per_m6': (_F, 1e6, 1e12),
    'engine.max_coolant_rise_k': (_F, 2.0, 30.0),
    'engine.min_coolant_flow_kg_per_s': (_F, 0.0, 20.0),
    'retarder.heat_capacity_j_per_k': (_F, 1e3, 1e6),
    'retarder.to_coolant_ua_w_per_k': (_F, 100.0, 1e6),
    'retarder.flow_resistance_pa_s2_per_m6': (_F, 1e6, 1e12),
    'retarder.derate_start_degc': (_F, 60.0, 130.0),
    'retarder.derate_zero_degc': (_F, 61.0, 140.0),
    'retarder.oil_derate_start_degc': (_F, 80.0, 250.0),
    'retarder.oil_derate_floor_degc': (_F, 81.0, 260.0),
    'retarder.oil_cutoff_degc': (_F, 82.0, 270.0),
    'retarder.oil_derate_floor': (_F, 0.0, 1.0),
    'thermostat.locked_open': (_B, 0, 1),
    'thermostat.opening_start_degc': (_F, 40.0, 110.0),
    'thermostat.full_open_degc': (_F, 41.0, 120.0),
    'thermostat.time_constant_s': (_F, 0.5, 600.0),
    'thermostat.leak_opening': (_F, 0.0, 0.2),
    'thermostat.open_flow_resistance_pa_s2_per_m6': (_F, 1e6, 1e12),
    'thermostat.bypass_flow_resistance_pa_s2_per_m6': (_F, 1e6, 1e12),
    'radiator.coolant_mass_kg': (_F, 0.5, 100.0),
    'radiator.metal_heat_capacity_j_per_k': (_F, 100.0, 1e6),
    'radiator.coolant_flow_resistance_pa_s2_per_m6': (_F, 1e6, 1e12),
    'radiator.air_side_ua_design_w_per_k': (_F, 100.0, 1e5),
    'radiator.coolant_side_ua_design_w_per_k': (_F, 100.0, 1e6),
    'radiator.air_flow_design_kg_per_s': (_F, 0.1, 50.0),
    'radiator.coolant_flow_design_kg_per_s': (_F, 0.1, 50.0),
    'radiator.air_side_flow_exponent': (_F, 0.2, 1.0),
    'radiator.coolant_side_flow_exponent': (_F, 0.2, 1.0),
    'air_path.flow_resistance_pa_s2_per_m6': (_F, 0.01, 1e3),
    'air_path.ram_pressure_recovery': (_F, 0.0, 1.0),
    'air_path.min_air_flow_kg_per_s': (_F, 0.0, 5.0),
    'pump.design_speed_rpm': (_F, 100.0, 20000.0),
    'pump.design_flow_m3_per_s': (_F, 1e-4, 0.1),
    'pump.design_pressure_rise_pa': (_F, 1e3, 1e6),
    'pump.design_power_w': (_F, 10.0, 1e5),
    'pump.max_speed_rpm': (_F, 100.0, 20000.0),
    'pump.drive_ratio': (_F, 0.1, 10.0),
    'pump.shutoff_flow_factor': (_F, 1.01, 10.0),
    'fan.design_speed_rpm': (_F, 100.0, 10000.0),
    'fan.design_flow_m3_per_s': (_F, 0.1, 50.0),
    'fan.design_pressure_rise_pa': (_F, 10.0, 1e4),
    'fan.design_power_w': (_F, 100.0, 1e5),
    'fan.max_speed_rpm': (_F, 100.0, 10000.0),
    'fan.drive_ratio': (_F, 0.1, 10.0),
    'fan.shutoff_flow_factor': (_F, 1.01, 10.0),
    'fan_clutch.disengaged_speed_ratio': (_F, 0.01, 1.0),
    'fan_clutch.engaged_speed_ratio': (_F, 0.01, 1.0),
    'fan_clutch.engage_start_temp_degc': (_F, 40.0, 120.0),
    'fan_clutch.engage_full_temp_degc': (_F, 41.0, 130.0),
    'fan_clutch.time_constant_s': (_F, 0.1, 600.0),
    'electric_drive.motor_efficiency': (_F, 0.3, 1.0),
    'electric_drive.pump_floor_protection': (_B, 0, 1),
    'electric_drive.valve_rise_protection': (_B, 0, 1),
    'electric_drive.pump_motor_power_w': (_F, 10.0, 1e5),
    'electric_drive.fan_motor_power_w': (_F, 100.0, 1e5),
    'generator.max_power_w': (_F, 100.0, 1e5),
    'generator.min_engine_speed_rpm': (_F, 0.0, 1500.0),
    'generator.efficiency_speed_rpm': (_L, 0.0, 5000.0),
    'generator.efficiency_power_fraction': (_L, 0.0, 1.0),
    'generator.efficiency': (_T, 0.05, 1.0),
    'regulator.soc_target': (_F, 0.0, 1.0),
    'regulator.charge_power_w': (_F, 0.0, 1e5),
    'buffer.capacity_j': (_F, 1e3, 1e9),
    'buffer.soc_min': (_F, 0.0, 1.0),
    'buffer.soc_max': (_F, 0.0, 1.0),
    'buffer.initial_soc': (_F, 0.0, 1.0),
    'buffer.loss_coefficient_per_w': (_F, 0.0, 1e-3),
    'electrical.default_load_w': (_F, 0.0, 1e5),
    'generator.rated_speed_rpm': (_L, 0.0, 5000.0),
    'generator.rated_power_w': (_L, 0.0, 1e5),
    'buffer.charge_power_max_w': (_F, 1.0, 1e6),
    'buffer.discharge_power_max_w': (_F, 1.0, 1e6),
    'fan.electric': (_B, 0, 1),
    'initial.coolant_temp_degc': (_F, -40.0, 130.0),
}


# The truck's own machines, shared with the fuel audit (aux_truck): the auxiliary set they come from,
# and the plant names they fill.
SHARED_AUX_SET = 'new'
_MACHINE_KEYS = ('design_speed_rpm', 'design_flow_m3_per_s', 'design_pressure_rise_pa', 'design_power_w',
                 'max_speed_rpm', 'drive_ratio', 'shutoff_flow_factor')
_CLUTCH_KEYS = ('disengaged_speed_ratio', 'engaged_speed_ratio', 'engage_start_temp_degc', 'engage_full_temp_degc',
                'time_constant_s')
SHARED_NAMES = tuple([f'pump.{k}' for k in _MACHINE_KEYS] + [f'fan.{k}' for k in _MACHINE_KEYS]
                     + [f'fan_clutch.{k}' for k in _CLUTCH_KEYS] + ['electrical.default_load_w'])


def shared_truck_values(variant: str, pump_motor_power_w: float | None = None,
                        fan_motor_power_w: float | None = None) -> tuple[dict, dict]:
    """
    The plant's pump, fan, clutch and electrical-load entries from the audit's truck: (values, sources).

    Each machine is described at its top speed: the truck's (engine maximum x drive ratio) in the
    mechanical variant, in the electric one the speed where the machine takes its motor's rated
    power (``*_motor_power_w``), n = n_design (P_motor / P_design)^(1/3); flow ~ n, pressure
    rise ~ n^2, power ~ n^3 from the audit's design point, so it is the same machine. The default
    load is the mean of the audit's electrical load model.
    """
    tree = load_aux_params(SHARED_AUX_SET)
    where = f'aux_truck auxiliaries_{SHARED_AUX_SET}.yaml'
    values: dict[str, Any] = {}
    sources: dict[str, str] = {}
    for section, machine, motor_w in (('pump', tree['water_pump']['machine'], pump_motor_power_w),
                                      ('fan', tree['cooling_fan']['machine'], fan_motor_power_w)):
        design_rpm = machine['design_speed_rad_per_s'] / RPM
        truck_top_rpm = machine['max_speed_rad_per_s'] / RPM
        by_motor = variant == 'electric' and motor_w is not None
        top = design_rpm * (float(motor_w) / machine['design_power_w']) ** (1.0 / 3.0) if by_motor else truck_top_rpm
        r = top / design_rpm
        label = 'motor' if by_motor else 'truck'
        note = f'{where} {section} at its {label} top speed {top:.0f} rpm (affinity laws from its design point)'
        values.update({f'{section}.design_speed_rpm': top, f'{section}.max_speed_rpm': top,
                       f'{section}.design_flow_m3_per_s': machine['design_flow_m3_per_s'] * r,
                       f'{section}.design_pressure_rise_pa': machine['design_pressure_rise_pa'] * r ** 2,
                       f'{section}.design_power_w': machine['design_power_w'] * r ** 3,
                       f'{section}.drive_ratio': machine['drive_ratio'],
                       f'{section}.shutoff_flow_factor': machine['shutoff_flow_factor']})
        for k in _MACHINE_KEYS:
            sources[f'{section}.{k}'] = note
    for k in _CLUTCH_KEYS:
        values[f'fan_clutch.{k}'] = tree['cooling_fan']['clutch'][k]
        sources[f'fan_clutch.{k}'] = f'{where} cooling_fan.clutch.{k}'
    g = tree['generator']
    values['electrical.default_load_w'] = g['base_load_w'] + g['fridge_power_w'] * g['fridge_duty']
    sources['electrical.default_load_w'] = f'{where} generator: mean of the electrical load model'
    return values, sources


NOT_A_GRID = ('generator.rated_power_w',)   # lists that need not increase
# Parameters a file may leave out (files written before the electrical variants), with their defaults:
# a flat generator rating (generator.max_power_w at every speed), no buffer power limits, an electric fan.
OPTIONAL = {'generator.rated_speed_rpm': [0.0, 5000.0], 'generator.rated_power_w': None,
            'buffer.charge_power_max_w': 1e6, 'buffer.discharge_power_max_w': 1e6, 'fan.electric': True}
# Plant parameters an electrical variant (aux_common.config.ElectricalVariant) sets, by the variant's key.
FROM_VARIANT = {'generator.rated_speed_rpm': 'generator.rated_speed_rpm',
                'generator.rated_power_w': 'generator.rated_power_w',
                'generator.min_engine_speed_rpm': 'generator.min_engine_speed_rpm',
                'generator.efficiency_speed_rpm': 'generator.efficiency_speed_rpm',
                'generator.efficiency_power_fraction': 'generator.efficiency_power_fraction',
                'generator.efficiency': 'generator.efficiency',
                'buffer.capacity_j': 'buffer.capacity_j',
                'buffer.charge_power_max_w': 'buffer.charge_power_max_w',
                'buffer.discharge_power_max_w': 'buffer.discharge_power_max_w',
                'buffer.loss_coefficient_per_w': 'buffer.loss_coefficient_per_w',
                'fan.electric': 'fan.electric',
                'regulator.charge_power_w': 'regulator.charge_power_w'}


def _check_value(name: str, raw: Any, where: str):
    kind, lo, hi = SPEC[name]
    if kind == _B:
        if not isinstance(raw, bool):
            raise PlantParamsError(f'{where}: {name} must be true or false, got {raw!r}')
        return bool(raw)
    if kind == _F:
        items = [raw]
    elif kind == _L:
        if not isinstance(raw, (list, tuple)) or len(raw) < 2:
            raise PlantParamsError(f'{where}: {name} must be a list of at least 2 numbers, got {raw!r}')
        items = list(raw)
    else:
        if not isinstance(raw, (list, tuple)) or not raw or not all(isinstance(r, (list, tuple)) for r in raw):
            raise PlantParamsError(f'{where}: {name} must be a table (list of lists of numbers), got {raw!r}')
        items = [x for r in raw for x in r]
    for x in items:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise PlantParamsError(f'{where}: {name} must be a finite number, got {x!r}')
        if not lo <= x <= hi:
            raise PlantParamsError(f'{where}: {name} = {x!r} is out of range [{lo:g}, {hi:g}]')
    if kind == _F:
        return float(raw)
    if kind == _L:
        values = tuple(float(x) for x in raw)
        if name not in NOT_A_GRID and any(b <= a for a, b in zip(values, values[1:])):
            raise PlantParamsError(f'{where}: {name} must be strictly increasing, got {list(values)}')
        return values
    return tuple(tuple(float(x) for x in r) for r in raw)


@dataclasses.dataclass(frozen=True)
class PlantParams:
    """All plant parameters of one drive variant, by dotted name, with their sources."""

    variant: str
    values: Mapping[str, Any]
    sources: Mapping[str, str]
    origin: str = '<built in code>'
    electrical: str = ''   # the electrical variant applied (aux_common.config), '' for none

    def __post_init__(self):
        where = self.origin
        if self.variant not in VARIANTS:
            raise PlantParamsError(f'{where}: variant must be one of {", ".join(VARIANTS)}, got {self.variant!r}')
        values = dict(self.values)
        for name, default in OPTIONAL.items():
            if name not in values:
                values[name] = (default if default is not None
                                else [values.get('generator.max_power_w', 1.0)] * 2)
        object.__setattr__(self, 'values', values)
        missing = sorted(set(SPEC) - set(self.values))
        if missing:
            raise PlantParamsError(f'{where}: missing parameter(s) {", ".join(missing)}')
        unknown = sorted(set(self.values) - set(SPEC))
        if unknown:
            raise PlantParamsError(f'{where}: unknown parameter(s) {", ".join(unknown)}')
        checked = {name: _check_value(name, self.values[name], where) for name in SPEC}
        object.__setattr__(self, 'values', checked)
        v = checked
        pairs = [('thermostat.opening_start_degc', 'thermostat.full_open_degc'),
                 ('fan_clutch.engage_start_temp_degc', 'fan_clutch.engage_full_temp_degc'),
                 ('fan_clutch.disengaged_speed_ratio', 'fan_clutch.engaged_speed_ratio'),
                 ('buffer.soc_min', 'buffer.soc_max'),
                 ('retarder.derate_start_degc', 'retarder.derate_zero_degc'),
                 ('retarder.oil_derate_start_degc', 'retarder.oil_derate_floor_degc'),
                 ('retarder.oil_derate_floor_degc', 'retarder.oil_cutoff_degc')]
        for lo, hi in pairs:
            if not v[lo] < v[hi]:
                raise PlantParamsError(f'{where}: {lo} ({v[lo]:g}) must be below {hi} ({v[hi]:g})')
        if not v['buffer.soc_min'] <= v['buffer.initial_soc'] <= v['buffer.soc_max']:
            raise PlantParamsError(f'{where}: buffer.initial_soc must lie within [buffer.soc_min, buffer.soc_max]')
        table = v['generator.efficiency']
        rows, cols = len(v['generator.efficiency_speed_rpm']), len(v['generator.efficiency_power_fraction'])
        if len(table) != rows or any(len(r) != cols for r in table):
            raise PlantParamsError(f'{where}: generator.efficiency must have {rows} rows (speeds) of {cols} '
                                   f'values (power fractions)')
        if len(v['generator.rated_speed_rpm']) != len(v['generator.rated_power_w']):
            raise PlantParamsError(f'{where}: generator.rated_speed_rpm and generator.rated_power_w must have the '
                                   f'same length')
        for name in ('pump', 'fan'):
            if v[f'{name}.design_speed_rpm'] > v[f'{name}.max_speed_rpm']:
                raise PlantParamsError(f'{where}: {name}.design_speed_rpm must not exceed {name}.max_speed_rpm')

    def __getitem__(self, name: str):
        try:
            return self.values[name]
        except KeyError:
            raise PlantParamsError(f'{self.origin}: unknown parameter {name!r}') from None

    def replace(self, updates: Mapping[str, Any], source: str = 'set in code') -> 'PlantParams':
        """A copy with some values replaced (validated); their source becomes ``source``."""
        unknown = sorted(set(updates) - set(SPEC))
        if unknown:
            raise PlantParamsError(f'{self.origin}: unknown parameter(s) {", ".join(unknown)}')
        values = dict(self.values)
        sources = dict(self.sources)
        for k, val in updates.items():
            kind = SPEC[k][0]
            values[k] = float(val) if kind == _F and not isinstance(val, bool) else val
            sources[k] = source
        return PlantParams(self.variant, values, sources, origin=self.origin, electrical=self.electrical)

    def with_electrical(self, name_or_path: str) -> 'PlantParams':
        """A copy with an electrical variant's generator, buffer and fan drive (aux_common.config)."""
        from aux_common.config import ElectricalVariantError, load_electrical_variant
        try:
            ev = load_electrical_variant(name_or_path)
        except ElectricalVariantError as exc:
            raise PlantParamsError(str(exc)) from None
        if not ev['pump.electric']:
            raise PlantParamsError(f'{ev.origin}: pump.electric false is not supported by the plant '
                                   '(the electric plant has no thermostat)')
        values, sources = dict(self.values), dict(self.sources)
        for name, key in FROM_VARIANT.items():
            val = ev[key]
            values[name] = [list(r) for r in val] if name == 'generator.efficiency' else (
                list(val) if isinstance(val, tuple) else val)
            sources[name] = f'electrical variant {ev.name}: {ev.sources[key]}'
        values['generator.max_power_w'] = ev.generator_max_power_w
        sources['generator.max_power_w'] = f'electrical variant {ev.name}: the largest of generator.rated_power_w'
        return PlantParams(self.variant, values, sources, origin=self.origin, electrical=ev.name)

    # The shared components, built from the parameters -----------------------------------
    def pump(self) -> Turbomachine:
        return _machine('water_pump', self, 'pump')

    def fan(self) -> Turbomachine:
        return _machine('cooling_fan', self, 'fan')

    def clutch(self) -> ViscousClutch:
        v = self.values
        return ViscousClutch(disengaged_speed_ratio=v['fan_clutch.disengaged_speed_ratio'],
                             engaged_speed_ratio=v['fan_clutch.engaged_speed_ratio'],
                             engage_start_temp_degc=v['fan_clutch.engage_start_temp_degc'],
                             engage_full_temp_degc=v['fan_clutch.engage_full_temp_degc'],
                             time_constant_s=v['fan_clutch.time_constant_s'])

    def to_mapping(self) -> dict:
        """The nested YAML form: {variant, section: {key: {value, source}}}."""
        out: dict[str, Any] = {'variant': self.variant}
        if self.electrical:
            out['electrical_variant'] = self.electrical
        for name in SPEC:
            section, key = name.split('.', 1)
            val = self.values[name]
            if isinstance(val, tuple):
                val = [list(r) if isinstance(r, tuple) else r for r in val]
            out.setdefault(section, {})[key] = {'value': val, 'source': self.sources.get(name, 'unknown')}
        return out

    def to_yaml(self, path: str | pathlib.Path, header: str = '') -> None:
        import yaml
        text = yaml.safe_dump(self.to_mapping(), sort_keys=False, default_flow_style=None, width=110)
        lines = ''.join(f'# {line}\n' for line in header.splitlines()) if header else ''
        pathlib.Path(path).write_text(lines + text)


def _machine(label: str, p: PlantParams, section: str) -> Turbomachine:
    v = p.values
    return Turbomachine(name=label,
                        design_speed_rad_per_s=v[f'{section}.design_speed_rpm'] * RPM,
                        design_flow_m3_per_s=v[f'{section}.design_flow_m3_per_s'],
                        design_pressure_rise_pa=v[f'{section}.design_pressure_rise_pa'],
                        design_power_w=v[f'{section}.design_power_w'],
                        max_speed_rad_per_s=v[f'{section}.max_speed_rpm'] * RPM,
                        drive_ratio=v[f'{section}.drive_ratio'],
                        shutoff_flow_factor=v[f'{section}.shutoff_flow_factor'])


def params_from_mapping(data: Any, where: str) -> PlantParams:
    """Parse the nested YAML form; ``where`` names the file in error messages."""
    if not isinstance(data, dict):
        raise PlantParamsError(f'{where}: expected a mapping with variant and component sections')
    if 'variant' not in data:
        raise PlantParamsError(f'{where}: missing key variant (mechanical or electric)')
    values: dict[str, Any] = {}
    sources: dict[str, str] = {}
    for section, body in data.items():
        if section in ('variant', 'electrical_variant'):
            continue
        if not isinstance(body, dict):
            raise PlantParamsError(f'{where}: section {section} must be a mapping of parameters')
        for key, leaf in body.items():
            name = f'{section}.{key}'
            if name not in SPEC:
                raise PlantParamsError(f'{where}: unknown parameter {name}')
            if not isinstance(leaf, dict) or set(leaf) != {'value', 'source'}:
                raise PlantParamsError(f'{where}: {name} must be a mapping {{value: ..., source: "..."}}')
            if not isinstance(leaf['source'], str) or not leaf['source'].strip():
                raise PlantParamsError(f'{where}: {name} needs a non-empty source')
            values[name] = leaf['value']
            sources[name] = leaf['source']
    variant = str(data['variant'])
    missing_shared = [n for n in SHARED_NAMES if n not in values]
    if missing_shared and variant in VARIANTS:
        tops = {}
        for key in ('pump_motor_power_w', 'fan_motor_power_w'):
            raw = values.get(f'electric_drive.{key}')
            tops[key] = _check_value(f'electric_drive.{key}', raw, where) if raw is not None else None
        shared_values, shared_sources = shared_truck_values(variant, **tops)
        for n in missing_shared:
            values[n] = shared_values[n]
            sources[n] = shared_sources[n]
    params = PlantParams(variant, values, sources, origin=where)
    electrical = data.get('electrical_variant')
    if electrical is not None:
        if not isinstance(electrical, str) or not electrical.strip():
            raise PlantParamsError(f'{where}: electrical_variant must name an electrical variant, got {electrical!r}')
        params = params.with_electrical(electrical)
    return params


def load_plant_params(path_or_variant: str | pathlib.Path = 'mechanical', electrical: str | None = None) -> PlantParams:
    """
    Load a parameter file, or the shipped default of a variant ('mechanical' or 'electric').
    ``electrical`` (a variant name or file, aux_common.config) replaces the file's electrical system.
    """
    if str(path_or_variant) in VARIANTS:
        path = default_params_path(str(path_or_variant))
    else:
        path = pathlib.Path(path_or_variant)
    data = read_yaml(path, 'plant parameters', PlantParamsError)
    params = params_from_mapping(data, str(path))
    return params.with_electrical(electrical) if electrical else params


def default_params_path(variant: str) -> pathlib.Path:
    """The shipped parameter file of a variant (source tree, or the installed share directory)."""
    if variant not in VARIANTS:
        raise PlantParamsError(f'unknown drive variant {variant!r}; expected one of {", ".join(VARIANTS)}')
    return package_file('aux_plant', f'config/plant_{variant}.yaml', __file__)
