"""The electrical variant files: every shipped one loads with a source per value; bad files get one clear line."""
from __future__ import annotations

import pytest
import yaml

from aux_common.config import (ELECTRICAL_SPEC, electrical_variant_path, ELECTRICAL_VARIANTS, ElectricalVariantError,
                               load_electrical_variant)
from aux_common.summary import energy_ledgers


@pytest.mark.parametrize('name', ELECTRICAL_VARIANTS)
def test_shipped_variants_load_with_sources(name):
    ev = load_electrical_variant(name)
    assert ev.name == name
    assert set(ev.values) == set(ELECTRICAL_SPEC)
    assert all(ev.sources[k].strip() for k in ELECTRICAL_SPEC)
    assert 0 < ev.cruise_command_max <= 1


def test_rating_over_engine_speed_by_hand():
    ev = load_electrical_variant('24v_lundell_lfp')
    assert float(ev.rated_power_w(500.0)) == pytest.approx(2280.0)
    assert float(ev.rated_power_w(1250.0)) == pytest.approx(2280.0 + (4200.0 - 2280.0) * 0.5)
    assert float(ev.rated_power_w(2400.0)) == pytest.approx(4200.0)   # held beyond the last row


def _write(tmp_path, change):
    data = yaml.safe_load(electrical_variant_path('48v_bsg_li_ion').read_text())
    change(data)
    path = tmp_path / 'variant.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize('change, message', [
    (lambda d: d['buffer'].pop('charge_power_max_w'), 'missing parameter(s) buffer.charge_power_max_w'),
    (lambda d: d['buffer']['capacity_j'].update(value=float('nan')), 'buffer.capacity_j must be a finite number'),
    (lambda d: d['buffer']['discharge_power_max_w'].update(value=-5.0), 'out of range'),
    (lambda d: d['generator']['rated_power_w'].update(value=[1.0, 2.0, 3.0]), 'the same length'),
    (lambda d: d['fan']['electric'].update(value='yes'), 'fan.electric must be true or false'),
    (lambda d: d['bus'].update(volts={'value': 1.0, 'source': 'x'}), 'unknown parameter bus.volts'),
    (lambda d: d['pump']['electric'].update(source=''), 'needs a non-empty source'),
])
def test_bad_variant_files_get_one_line(tmp_path, change, message):
    with pytest.raises(ElectricalVariantError) as err:
        load_electrical_variant(_write(tmp_path, change))
    assert message in str(err.value)
    assert '\n' not in str(err.value)


def test_unknown_variant_name():
    with pytest.raises(ElectricalVariantError, match='unknown electrical variant'):
        load_electrical_variant('12v_dynamo')


def test_ledgers_by_hand():
    # 4 steps of 1 s: injected (2 kW), coasting with 3 kW braking (aux 2 kW: free), coasting with 0.5 kW
    # braking (aux 2 kW: 0.5 kJ free, 1.5 kJ paid), coasting without braking (aux 1 kW: paid)
    books = energy_ledgers([0, 1, 2, 3], [2e3, 2e3, 2e3, 1e3], [1, 0, 0, 0], [0.0, 3e3, 0.5e3, 0.0])
    assert books['paper_j'] == pytest.approx(2e3)
    assert books['free_paper_j'] == pytest.approx(5e3)
    assert books['free_physical_j'] == pytest.approx(2.5e3)
    assert books['physical_j'] == pytest.approx(2e3 + 1.5e3 + 1e3)
    assert books['physical_j'] + books['free_physical_j'] == pytest.approx(books['paper_j'] + books['free_paper_j'])
