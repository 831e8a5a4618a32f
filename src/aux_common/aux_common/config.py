"""
Configuration files: finding a package's installed files, reading YAML, the electrical variants.
YAML errors are reported in one line that names the file. Pure Python, no rclpy.

An electrical variant (:class:`ElectricalVariant`, ``aux_plant/config/electrical_<name>.yaml``) is the
one description of generator, buffer and electric drives that the plant (``aux_plant.plant_params``)
and the controller (``aux_controller.factory``) both read, so neither imports the other.
"""
from __future__ import annotations

import dataclasses
import pathlib
from typing import Any, Mapping

MAX_YAML_BYTES = 4 * 1024 * 1024  # [bytes] a parameter file is a few kB; larger ones are refused unread


def describe_yaml_error(exc) -> str:
    """One line for a PyYAML error: the problem and where ("line 3, column 5: expected ',' or '}'")."""
    problem = getattr(exc, 'problem', None)
    mark = getattr(exc, 'problem_mark', None)
    if problem and mark is not None:
        return f'line {mark.line + 1}, column {mark.column + 1}: {problem}'
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def read_yaml(path, what: str, error: type[Exception]):
    """
    The parsed content of a YAML file; any problem raises ``error`` with one line naming the file.

    ``what`` says what the file holds ("plant parameters"): "FILE: cannot read plant parameters: No
    such file or directory", "FILE: not valid YAML: line 3, column 5: ...".
    """
    import yaml
    path = pathlib.Path(path)
    try:
        size = path.stat().st_size
        if path.is_file() and size > MAX_YAML_BYTES:
            raise error(f'{path}: {size} bytes, too large for a file of {what} '
                        f'(limit {MAX_YAML_BYTES // 2 ** 20} MB)')
        raw = path.read_bytes()
    except OSError as exc:
        raise error(f'{path}: cannot read {what}: {exc.strerror or exc}') from None
    nul = raw.find(b'\x00')
    if nul >= 0:
        raise error(f'{path}: binary file (NUL byte at offset {nul}), not {what}')
    try:
        text = raw.decode('utf-8-sig')
    except UnicodeDecodeError as exc:
        raise error(f'{path}: not UTF-8 text (byte {exc.start})') from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise error(f'{path}: not valid YAML: {describe_yaml_error(exc)}') from None


def package_file(package: str, relative: str, module_file: str | None = None) -> pathlib.Path:
    """
    A file a package installs under its share directory (``share/<package>/<relative>``).
    Found through the ament index; where the package is not installed (a source checkout), the same
    path relative to the package's source folder, found from ``module_file`` (a module of the
    package).
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        path = pathlib.Path(get_package_share_directory(package)) / relative
        if path.exists():
            return path
    except Exception:  # noqa: BLE001 - not installed or no ament index: the source tree
        pass
    if module_file is None:
        raise FileNotFoundError(f'{package}: {relative} is not installed')
    return pathlib.Path(module_file).resolve().parent.parent / relative


# ------------------------------------------------------------------------------------------------
# Electrical-system variants: one file read by the plant and by the controller

class ElectricalVariantError(ValueError):
    """An electrical-variant file or name that cannot be used; the message names it and the key."""


# key -> (kind, lower, upper); kinds as in aux_plant.plant_params: 'float', 'bool', 'str', 'list', 'table'
ELECTRICAL_SPEC: dict[str, tuple[str, float, float]] = {
    'bus.voltage_v': ('float', 6.0, 1000.0),
    'generator.machine': ('str', 0, 0),
    'generator.rated_speed_rpm': ('list', 0.0, 5000.0),
    'generator.rated_power_w': ('list', 0.0, 1e5),
    'generator.min_engine_speed_rpm': ('float', 0.0, 1500.0),
    'generator.efficiency_speed_rpm': ('list', 0.0, 5000.0),
    'generator.efficiency_power_fraction': ('list', 0.0, 1.0),
    'generator.efficiency': ('table', 0.05, 1.0),
    'buffer.chemistry': ('str', 0, 0),
    'buffer.capacity_j': ('float', 1e3, 1e9),
    'buffer.charge_power_max_w': ('float', 1.0, 1e6),
    'buffer.discharge_power_max_w': ('float', 1.0, 1e6),
    'buffer.loss_coefficient_per_w': ('float', 0.0, 1e-3),
    'pump.electric': ('bool', 0, 0),
    'fan.electric': ('bool', 0, 0),
    'regulator.charge_power_w': ('float', 0.0, 1e5),
}
ELECTRICAL_VARIANTS = ('24v_lundell_lfp', '48v_bsg_li_ion', 'legacy_18kw')
DEFAULT_ELECTRICAL_VARIANT = '48v_bsg_li_ion'   # the 48 V BSG + Li-ion pack (doc/controller.md 13)
CRUISE_ENGINE_SPEED_RPM = 1200.0   # [rpm] motorway cruise of the 40 t truck (VECTO long haul; doc/sources.md)


def _electrical_value(name: str, raw, where: str):
    kind, lo, hi = ELECTRICAL_SPEC[name]
    if kind == 'str':
        if not isinstance(raw, str) or not raw.strip():
            raise ElectricalVariantError(f'{where}: {name} must be a non-empty text, got {raw!r}')
        return raw
    if kind == 'bool':
        if not isinstance(raw, bool):
            raise ElectricalVariantError(f'{where}: {name} must be true or false, got {raw!r}')
        return raw
    if kind == 'float':
        items = [raw]
    elif kind == 'list':
        if not isinstance(raw, (list, tuple)) or len(raw) < 2:
            raise ElectricalVariantError(f'{where}: {name} must be a list of at least 2 numbers, got {raw!r}')
        items = list(raw)
    else:
        if not isinstance(raw, (list, tuple)) or not raw or not all(isinstance(r, (list, tuple)) for r in raw):
            raise ElectricalVariantError(f'{where}: {name} must be a table (list of lists of numbers), got {raw!r}')
        items = [x for r in raw for x in r]
    for x in items:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or x != x or x in (float('inf'), float('-inf')):
            raise ElectricalVariantError(f'{where}: {name} must be a finite number, got {x!r}')
        if not lo <= x <= hi:
            raise ElectricalVariantError(f'{where}: {name} = {x!r} is out of range [{lo:g}, {hi:g}]')
    if kind == 'float':
        return float(raw)
    if kind == 'list':
        return tuple(float(x) for x in raw)
    return tuple(tuple(float(x) for x in r) for r in raw)


@dataclasses.dataclass(frozen=True)
class ElectricalVariant:
    """
    One electrical system.
    Generator (rated power over engine speed, efficiency map), buffer (capacity, charge and
    discharge power limits, loss) and which of pump and fan are electric.

    ``values`` by dotted name (``ELECTRICAL_SPEC``), ``sources`` the reference of each value.
    """

    name: str
    values: Mapping[str, Any]
    sources: Mapping[str, str]
    origin: str = '<built in code>'

    def __getitem__(self, key: str):
        return self.values[key]

    @property
    def generator_max_power_w(self) -> float:
        """[W] the largest continuous rating over engine speed: u3 = 1."""
        return max(self.values['generator.rated_power_w'])

    def rated_power_w(self, engine_speed_rpm):
        """[W] continuous electrical rating at an engine speed (linear between the rows, held outside)."""
        import numpy as np
        v = self.values
        return np.interp(engine_speed_rpm, v['generator.rated_speed_rpm'], v['generator.rated_power_w'])

    def available_power_w(self, engine_speed_rad_per_s):
        """
        [W] continuous rating at an engine speed [rad/s]: the rated curve, 0 below the minimum speed.
        The same curve as aux_plant.electrical.Generator.available_power_w (tested against it).
        """
        import numpy as np
        speed = np.asarray(engine_speed_rad_per_s, dtype=float)
        rpm = speed * 60.0 / (2.0 * np.pi)
        return np.where(rpm >= self.values['generator.min_engine_speed_rpm'], self.rated_power_w(rpm), 0.0)

    @property
    def cruise_command_max(self) -> float:
        """[-] u3 bound of a plan: the rating at motorway cruise over the largest rating."""
        return float(self.rated_power_w(CRUISE_ENGINE_SPEED_RPM)) / self.generator_max_power_w

    def current_a(self, power_w):
        """[A] bus current of an electrical power at the nominal voltage."""
        import numpy as np
        return np.asarray(power_w, dtype=float) / self.values['bus.voltage_v']


def electrical_variant_path(name: str) -> pathlib.Path:
    """The file of a named variant (aux_plant's ``config/electrical_<name>.yaml``, installed or source tree)."""
    if name not in ELECTRICAL_VARIANTS:
        raise ElectricalVariantError(f'unknown electrical variant {name!r}; expected one of '
                                     f'{", ".join(ELECTRICAL_VARIANTS)} or a variant file')
    source_module = pathlib.Path(__file__).resolve().parents[2] / 'aux_plant' / 'aux_plant' / '__init__.py'
    return package_file('aux_plant', f'config/electrical_{name}.yaml', str(source_module))


def load_electrical_variant(name_or_path: str | pathlib.Path) -> ElectricalVariant:
    """A variant by name (``ELECTRICAL_VARIANTS``) or from a file of the same form."""
    text = str(name_or_path)
    path = electrical_variant_path(text) if text in ELECTRICAL_VARIANTS else pathlib.Path(text)
    if text not in ELECTRICAL_VARIANTS and not path.suffix:
        raise ElectricalVariantError(f'unknown electrical variant {text!r}; expected one of '
                                     f'{", ".join(ELECTRICAL_VARIANTS)} or a variant file (.yaml)')
    where = str(path)
    data = read_yaml(path, 'an electrical variant', ElectricalVariantError)
    if not isinstance(data, dict) or not isinstance(data.get('name'), str):
        raise ElectricalVariantError(f'{where}: expected a mapping with a name and component sections')
    values: dict[str, Any] = {}
    sources: dict[str, str] = {}
    for section, body in data.items():
        if section in ('name', 'description'):
            continue
        if not isinstance(body, dict):
            raise ElectricalVariantError(f'{where}: section {section} must be a mapping of parameters')
        for key, leaf in body.items():
            full = f'{section}.{key}'
            if full not in ELECTRICAL_SPEC:
                raise ElectricalVariantError(f'{where}: unknown parameter {full}')
            if not isinstance(leaf, dict) or set(leaf) != {'value', 'source'}:
                raise ElectricalVariantError(f'{where}: {full} must be a mapping {{value: ..., source: "..."}}')
            if not isinstance(leaf['source'], str) or not leaf['source'].strip():
                raise ElectricalVariantError(f'{where}: {full} needs a non-empty source')
            values[full] = _electrical_value(full, leaf['value'], where)
            sources[full] = leaf['source']
    missing = sorted(set(ELECTRICAL_SPEC) - set(values))
    if missing:
        raise ElectricalVariantError(f'{where}: missing parameter(s) {", ".join(missing)}')
    v = values
    if len(v['generator.rated_speed_rpm']) != len(v['generator.rated_power_w']):
        raise ElectricalVariantError(f'{where}: generator.rated_speed_rpm and generator.rated_power_w must have '
                                     'the same length')
    for name in ('generator.rated_speed_rpm', 'generator.efficiency_speed_rpm',
                 'generator.efficiency_power_fraction'):
        if any(b <= a for a, b in zip(v[name], v[name][1:])):
            raise ElectricalVariantError(f'{where}: {name} must be strictly increasing')
    if max(v['generator.rated_power_w']) <= 0:
        raise ElectricalVariantError(f'{where}: generator.rated_power_w must be > 0 somewhere')
    rows, cols = len(v['generator.efficiency_speed_rpm']), len(v['generator.efficiency_power_fraction'])
    if len(v['generator.efficiency']) != rows or any(len(r) != cols for r in v['generator.efficiency']):
        raise ElectricalVariantError(f'{where}: generator.efficiency must have {rows} rows (speeds) of {cols} '
                                     'values (power fractions)')
    return ElectricalVariant(str(data['name']), values, sources, origin=where)
