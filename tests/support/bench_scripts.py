"""The scripts under ``bench/`` as modules, for the tests of their pure parts."""
from __future__ import annotations

import importlib.util
import pathlib

BENCH_DIR = pathlib.Path(__file__).resolve().parents[2] / 'bench'


def load(name: str):
    """``bench/<name>.py`` loaded as a module named ``name`` (a new module object at every call)."""
    spec = importlib.util.spec_from_file_location(name, BENCH_DIR / f'{name}.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
