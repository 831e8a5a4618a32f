"""
What an NlpSolver keeps between solves: its twins' warm starts, the fatrop structure, the solve clock.

``reset`` clears the soft-state and the soft-terminal twin alike; a solve whose fixed variables differ from
the last one's gets new fatrop instances (CasADi 3.8.2 would run the old ones without their options:
doc/controller.md, section 6); building an instance is no part of the timed solve.
"""
from __future__ import annotations

import types

import numpy as np
import pytest

from aux_controller import instances, nlp
from aux_controller.model import ControlModelParams
from aux_controller.nlp import NlpSolver
from aux_controller.scenarios import scenario
from aux_controller.settings import ControllerSettings

P = ControlModelParams()
S = ControllerSettings().replace(horizon_s=120.0, control_horizon_s=20.0)


@pytest.fixture(autouse=True)
def new_instances():
    instances.clear()
    yield
    instances.clear()


def test_reset_clears_the_soft_terminal_twin_too():
    """After reset the soft-terminal twin starts cold, as a new one does: same iterations, same plan."""
    s = S.replace(terminal='exact')
    x0, data = scenario('climb', horizon_s=s.problem.horizon_s)
    solver = NlpSolver(s, P, state_constraints='soft')
    twin = solver._soft_terminal_solver()
    assert twin.solve(x0, data).success and twin._warm is not None
    solver.reset()
    again = twin.solve(x0, data)
    new = NlpSolver(s.replace(terminal='soft'), P, state_constraints='soft').solve(x0, data)
    assert not twin._warm_started
    assert (again.status, again.iterations) == (new.status, new.iterations)
    np.testing.assert_array_equal(again.u, new.u)


def test_building_an_instance_is_not_part_of_the_solve_time(monkeypatch):
    """A clock that jumps 10 s while an instance is built: the solve's time does not see the jump."""
    clock = [0.0]
    monkeypatch.setattr(nlp, 'time', types.SimpleNamespace(perf_counter=lambda: clock[0]))
    build = instances.nlpsol

    def slow_build(*args, **kwargs):
        clock[0] += 10.0
        return build(*args, **kwargs)

    monkeypatch.setattr(instances, 'nlpsol', slow_build)
    x0, data = scenario('climb', horizon_s=S.problem.horizon_s)
    solver = NlpSolver(S, P, state_constraints='hard')
    first = solver.solve(x0, data)            # builds its instance first
    assert first.success and clock[0] == 10.0 and first.solve_time_s == 0.0
    instances.discard(solver._solvers['fatrop_warm'])   # as after a failure: the next solve builds again
    second = solver.solve(x0, data)
    assert clock[0] == 20.0 and second.solve_time_s == 0.0


def test_a_changed_structure_gets_new_instances(monkeypatch):
    """
    Without U3_OPEN an engine stop fixes u3 (lbx = ubx): the solver then takes new instances, not the old.

    The climb after it is then a new instance's, bit for bit (on the old instance: fatrop's defaults).
    """
    from aux_controller.factory import apply_electrical
    import dataclasses
    monkeypatch.setattr(nlp, 'U3_OPEN', 0.0)
    s, p = apply_electrical(S, P, '48v_bsg_li_ion')
    x0, data = scenario('climb', horizon_s=s.problem.horizon_s)
    running = np.full(len(data), 131.0)
    stopped = running.copy()
    stopped[-20:] = 0.0
    climb = dataclasses.replace(data, engine_speed_rad_per_s=running)
    stop = dataclasses.replace(data, engine_speed_rad_per_s=stopped)
    used = NlpSolver(s, p, state_constraints='hard')
    assert used.solve(x0, climb).success and used.structure_changes == 0
    old = used._solvers['fatrop_warm']
    assert used.solve(x0, stop).success and used.structure_changes == 1 and instances.retired(old)
    used.reset()
    after = used.solve(x0, climb)
    assert used.structure_changes == 2
    instances.clear()
    new = NlpSolver(s, p, state_constraints='hard').solve(x0, climb)
    assert (after.status, after.iterations, after.objective) == (new.status, new.iterations, new.objective)
    np.testing.assert_array_equal(after.u, new.u)


def test_a_restored_warm_state_solves_as_if_the_solves_since_it_were_not_made():
    """Solving ahead discards a solve by restoring the warm state before it: the next solve is the undisturbed one's."""
    x0, data = scenario('climb', horizon_s=S.problem.horizon_s)
    a, b = NlpSolver(S, P), NlpSolver(S, P)
    for solver in (a, b):
        assert solver.solve_with_fallback(x0, data).success
    saved = a.warm_state()
    a.shift_warm_start(10)
    assert a.solve_with_fallback(np.array([x0[0] + 3.0, x0[1] - 0.05]), data.window(10, len(data))).success
    assert a._warm is not saved[0]
    a.restore_warm_state(saved)
    a.shift_warm_start(4)
    b.shift_warm_start(4)
    ra, rb = (solver.solve_with_fallback(x0, data.window(4, len(data))) for solver in (a, b))
    assert ra.success and (ra.solver, ra.iterations) == (rb.solver, rb.iterations)
    np.testing.assert_array_equal(ra.u, rb.u)
