"""What the nodes import at start: scipy packages they never use cost a second of CPU per process."""
import subprocess
import sys

import pytest

# Imported by the plant node (plant, parameters, the auxiliaries' components) and by every bag reader
# (player, recorder, the predictor's oracle); none of them filters or integrates with scipy.
NODE_MODULES = ('aux_plant.plant', 'aux_plant.plant_node', 'aux_common.road_bag', 'aux_predictor.predictor_node',
                'aux_bringup.play_node', 'aux_bringup.record_node')


@pytest.mark.parametrize('unused', ['scipy.signal', 'scipy.integrate'])
def test_node_modules_do_not_import_unused_scipy_packages(unused):
    code = (f'import sys\nimport {", ".join(NODE_MODULES)}\n'
            f'print(sorted(m for m in sys.modules if m == {unused!r} or m.startswith({unused + "."!r})))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == '[]', f'{unused} imported by the node modules: {out.strip()}'
