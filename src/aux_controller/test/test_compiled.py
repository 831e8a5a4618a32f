"""
Compiled stage functions (aux_controller.compiled) against the uncompiled NLP.

The same optimum as the uncompiled NLP, a cache key that follows every constant of the formulation,
and a clean fallback without a compiler.
"""
from __future__ import annotations

import dataclasses
import os
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest
from support.receding import receding_solves

from aux_common.signals import ExternalSeries
from aux_controller import compiled
from aux_controller.model import ControlModelParams, f1
from aux_controller.nlp import NlpSolver
from aux_controller.problem import hand_optimum_constant_soc, state_bounds
from aux_controller.scenarios import route_profile
from aux_controller.settings import ControllerSettings, SettingsError

P = ControlModelParams()
# the bench problem (bench/bench_controller.py): 600 s on the 1 s grid (pinned: the default is graded),
# the paper's exact terminal condition
BENCH = ControllerSettings().replace(terminal='exact', grid='uniform')


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv('AUX_ENERGY_CACHE', str(tmp_path / 'cache'))
    return tmp_path / 'cache'


def test_compiled_and_uncompiled_give_the_same_optimum_on_the_bench_problem(cache):
    route = route_profile(600.0 + 10 * 4, 1.0, seed=1)
    plain = NlpSolver(BENCH, P)
    built = NlpSolver(BENCH.replace(compiled_functions=True), P)
    assert not plain.compiled and built.compiled
    assert len(list(cache.glob('stage_*.so'))) == 1
    for a, b in zip(receding_solves(plain, route, 4), receding_solves(built, route, 4)):
        assert a.success and b.success
        assert b.cost_s == pytest.approx(a.cost_s, rel=1e-6, abs=1e-6)
        assert np.allclose(b.u, a.u, atol=1e-5)
        assert np.allclose(b.x, a.x, atol=1e-6)
        assert b.violation_s == a.violation_s == 0.0


def test_compiled_solver_meets_the_hand_optimum():
    """With delta = 1 and x held at mid-band, u3 = (c9 v4 + psi_c(u1, u2)) / c8 at every step (as test_optima)."""
    s = ControllerSettings().replace(horizon_s=60.0, control_horizon_s=10.0, electrical_regularisation=0.0,
                                     terminal='exact', solver_tolerance=1e-6, compiled_functions=True)
    b = state_bounds(s, 25.0)
    v2, v3, v4 = 20e3, 22.0, 1200.0
    v1 = -f1(b.x_mid[0], 0.6, 0.6, 0.0, v2, v3, P) / P.c1
    n = s.problem.n_steps
    data = ExternalSeries(np.tile([v1, v2, v3, v4], (n, 1)), np.ones(n), 25.0)
    nlp = NlpSolver(s, P)
    assert nlp.compiled
    r = nlp.solve(b.x_mid, data)
    assert r.success
    u3_hand = hand_optimum_constant_soc(P, r.u[:, 0], r.u[:, 1], v4)
    assert np.allclose(r.u[:, 2], u3_hand, atol=1e-6)
    assert r.cost_s == pytest.approx(np.sum(u3_hand) * s.problem.step_s, rel=1e-6)


def _stage(params: ControlModelParams, settings: ControllerSettings = BENCH) -> ca.Function:
    """The SX stage function of a (short) hard-state NLP of these constants and settings."""
    s = settings.replace(horizon_s=10.0, control_horizon_s=10.0) if settings.problem.step_s == 1.0 else settings
    return NlpSolver(s, params, state_constraints='hard').stage_function


def test_cache_key_follows_the_model_parameters_and_the_settings():
    base = compiled.cache_key(_stage(P))
    assert compiled.cache_key(_stage(P)) == base   # the same formulation: the same library
    for field in ('c1', 'c2', 'c8', 'c10'):
        changed = dataclasses.replace(P, **{field: getattr(P, field) * (1 + 1e-9)})
        assert compiled.cache_key(_stage(changed)) != base, field
    assert compiled.cache_key(_stage(P, BENCH.replace(electrical_regularisation=2e-3))) != base
    assert compiled.cache_key(_stage(P, BENCH.replace(step_s=2.0, horizon_s=10.0, control_horizon_s=10.0))) != base


def test_cache_key_follows_the_compiler(monkeypatch):
    stage = _stage(P)
    base = compiled.cache_key(stage)
    monkeypatch.setenv('CC', 'gcc -O0')
    assert compiled.cache_key(stage) != base


def test_a_cached_library_is_reused_not_rebuilt(cache):
    stage = _stage(P)
    before = dict(compiled.STATS)
    assert compiled.compiled(stage) is not None
    assert compiled.compiled(stage) is not None
    assert compiled.STATS['compiled'] == before['compiled'] + 1
    assert compiled.STATS['loaded'] == before['loaded'] + 1
    assert [p.name for p in cache.iterdir()] == [compiled.library_path(stage).name]   # no temporary left


@pytest.mark.parametrize('cc', ['/bin/false', '/no/such/compiler'])
def test_without_a_compiler_one_warning_and_the_uncompiled_solver(monkeypatch, capfd, cc):
    monkeypatch.setenv('CC', cc)
    monkeypatch.setattr(compiled, '_warned', set())
    s = BENCH.replace(horizon_s=60.0, control_horizon_s=60.0, compiled_functions=True)
    a = NlpSolver(s, P, state_constraints='hard')
    b = NlpSolver(s, P, state_constraints='hard')
    assert not a.compiled and not b.compiled
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'warning: compiled stage functions unavailable' in err[0] and 'Traceback' not in err[0]
    route = route_profile(60.0, 1.0, seed=2)
    r = a.solve(np.array([60.0, 0.55]), route)
    assert r.success


def test_a_broken_library_in_the_cache_falls_back(cache, capfd, monkeypatch):
    monkeypatch.setattr(compiled, '_warned', set())
    stage = _stage(P)
    path = compiled.library_path(stage)
    path.parent.mkdir(parents=True)
    path.write_bytes(b'not a shared library')
    assert compiled.compiled(stage) is None
    assert 'warning: compiled stage functions unavailable' in capfd.readouterr().err


def test_the_switch_is_a_boolean():
    with pytest.raises(SettingsError, match='compiled_functions'):
        ControllerSettings().replace(compiled_functions='yes')


BUILD_IN_A_PROCESS = """
import sys
from aux_controller import compiled
from aux_controller.model import ControlModelParams
from aux_controller.nlp import NlpSolver
from aux_controller.settings import ControllerSettings
s = ControllerSettings().replace(terminal='exact', horizon_s=10.0, control_horizon_s=10.0)
stage = NlpSolver(s, ControlModelParams(), state_constraints='hard').stage_function
fn = compiled.compiled(stage)
sys.exit(0 if fn is not None else 3)
"""


@pytest.mark.processes
def test_two_processes_building_the_same_library_at_once(cache):
    """Both end with a loadable library; one file in the cache, no temporary left (the atomic rename)."""
    env = {**os.environ, 'AUX_ENERGY_CACHE': str(cache)}
    procs = [subprocess.Popen([sys.executable, '-c', BUILD_IN_A_PROCESS], env=env, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    errs = [p.communicate(timeout=600)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs
    libs = list(cache.iterdir())
    assert [p.name for p in libs] == [compiled.library_path(_stage(P)).name]   # one library, no temporaries
    assert compiled.compiled(_stage(P)) is not None
