"""
Bad plant parameter files (bad-input corpus).

The shipped plant_mechanical.yaml with one change, the corpus' malformed files, binary, 10 GB and Latin-1 files; a
PlantParamsError naming the file on one line.
"""
import re

import pytest
from support.bad_inputs import binary_file, huge_file, mutated_yaml
import yaml

from aux_plant.plant_params import default_params_path, load_plant_params, PlantParamsError

PLANT_MECH = default_params_path('mechanical')
PLANT_CASES = [
    # (id, builder(tmp, corpus) -> path, message regex)
    ('out-of-range', lambda t, c: mutated_yaml(PLANT_MECH, t / 'p.yaml', 'radiator.air_side_ua_design_w_per_k', 1e9),
     r'radiator.air_side_ua_design_w_per_k = 1000000000.0 is out of range \[100, 100000\]'),
    ('negative', lambda t, c: mutated_yaml(PLANT_MECH, t / 'p.yaml', 'buffer.capacity_j', -5.0),
     r'buffer.capacity_j = -5.0 is out of range'),
    ('wrong-type-text', lambda t, c: mutated_yaml(PLANT_MECH, t / 'p.yaml', 'pump.drive_ratio', 'fast', add=True),
     r"pump.drive_ratio must be a finite number, got 'fast'"),
    ('wrong-type-bool', lambda t, c: mutated_yaml(PLANT_MECH, t / 'p.yaml', 'pump.drive_ratio', True, add=True),
     r'pump.drive_ratio must be a finite number, got True'),
    ('wrong-type-number-for-bool', lambda t, c: mutated_yaml(PLANT_MECH, t / 'p.yaml', 'thermostat.locked_open', 1),
     r'thermostat.locked_open must be true or false, got 1'),
    ('nan', lambda t, c: mutated_yaml(PLANT_MECH, t / 'p.yaml', 'electric_drive.fan_motor_power_w', float('nan')),
     r'electric_drive.fan_motor_power_w must be a finite number, got nan'),
    ('unknown-name', lambda t, c: mutated_yaml(PLANT_MECH, t / 'p.yaml', 'radiator.air_side_ua_w_per_k', 3000.0),
     r'unknown parameter radiator.air_side_ua_w_per_k'),
    ('unknown-section', lambda t, c: mutated_yaml(PLANT_MECH, t / 'p.yaml', 'turbo.boost_pa', 1.0, add=True),
     r'unknown parameter turbo.boost_pa'),
    ('missing-name', lambda t, c: mutated_yaml(PLANT_MECH, t / 'p.yaml', 'radiator.coolant_mass_kg', None, delete=True),
     r'missing parameter\(s\) radiator.coolant_mass_kg'),
    ('no-source', lambda t, c: mutated_yaml(PLANT_MECH, t / 'p.yaml', 'radiator.coolant_mass_kg', {'value': 9.0}),
     r'radiator.coolant_mass_kg must be a mapping \{value: ..., source: "..."\}'),
    ('bad-variant', lambda t, c: mutated_yaml(PLANT_MECH, t / 'p.yaml', 'variant', 'hydraulic'),
     r'missing key variant|variant must be one of mechanical, electric'),
    ('order', lambda t, c: mutated_yaml(PLANT_MECH, t / 'p.yaml', 'thermostat.full_open_degc', 60.0),
     r'thermostat.opening_start_degc \(\d+\) must be below thermostat.full_open_degc \(60\)'),
    ('missing-file', lambda t, c: t / 'no_such_params.yaml',
     r'cannot read plant parameters: No such file or directory'),
    ('directory', lambda t, c: t, r'cannot read plant parameters: Is a directory'),
    ('malformed-yaml', lambda t, c: c / 'params' / 'plant_malformed.yaml', r'not valid YAML: line \d+, column \d+: '),
    ('not-a-mapping', lambda t, c: c / 'params' / 'plant_not_a_mapping.yaml', r'expected a mapping with variant'),
    ('empty-file', lambda t, c: (t / 'e.yaml', (t / 'e.yaml').write_text(''))[0], r'expected a mapping with variant'),
    ('binary', lambda t, c: binary_file(t, '.yaml'), r'binary file \(NUL byte at offset 8\), not plant parameters'),
    ('10GB', lambda t, c: huge_file(t, '.yaml'), r'10737418240 bytes, too large for a file of plant parameters'),
    ('latin1', lambda t, c: (t / 'l.yaml',
                             (t / 'l.yaml').write_bytes('# Kühler\nvariant: mechanical\n'.encode('latin-1')))[0],
     r'not UTF-8 text \(byte 3\)'),
]


def _fix_variant_case(case_id, path):
    if case_id == 'bad-variant':   # variant is a plain key, not a {value, source} leaf
        data = yaml.safe_load(path.read_text())
        data['variant'] = 'hydraulic'
        path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.parametrize('case_id,builder,pattern', PLANT_CASES, ids=[c[0] for c in PLANT_CASES])
def test_params_plant(case_id, builder, pattern, tmp_path, bad_inputs):
    path = _fix_variant_case(case_id, builder(tmp_path, bad_inputs))
    with pytest.raises(PlantParamsError) as info:
        load_plant_params(path)
    message = str(info.value)
    assert str(path) in message, message
    assert re.search(pattern, message), message
    assert '\n' not in message


def test_params_plant_shipped_files_load():
    for variant in ('mechanical', 'electric'):
        assert load_plant_params(variant).variant == variant
