"""
The NLP solver's fallback chain (doc/controller.md, section 6) with scripted solves: no NLP built, fast.

A failed warm-started solve is retried cold, then with IPOPT, then (exact terminal condition only) with the soft
terminal condition; the result names the attempt that produced it and carries the failed ones and their wall time.
"""
import numpy as np
import pytest

from aux_controller.nlp import NlpSolver
from aux_controller.problem import OcpResult
from aux_controller.settings import ControllerSettings


def _result(success, solver, time_s):
    return OcpResult(solver=solver, status='ok' if success else 'failed', success=success, iterations=1,
                     solve_time_s=time_s, step_s=1.0, x=np.zeros((2, 2)), u=np.zeros((1, 3)), cost_s=0.0,
                     objective=0.0, violation_s=0.0, max_violation={}, terminal_residual=np.zeros(2))


class ScriptedNlp(NlpSolver):
    """The chain of NlpSolver with its solves scripted (outcomes in order) and recorded; nothing is built."""

    def __init__(self, outcomes, terminal='exact', backend='fatrop', warm=True, soft_outcomes=()):
        self.settings = ControllerSettings().replace(terminal=terminal)
        self.backend, self.hard = backend, False
        self._warm = {'w': np.zeros(1)} if warm else None
        self._warm_started = False
        self.outcomes, self.calls, self.soft_outcomes, self._soft = list(outcomes), [], list(soft_outcomes), None

    def solve(self, x0, data, backend=None, guess=None):
        self._warm_started = guess is None and self._warm is not None
        name = backend or self.backend
        self.calls.append((name, self._warm_started))
        return _result(self.outcomes.pop(0), f'nlp/{name}', 0.5)

    def _soft_terminal_solver(self):
        if self._soft is None:
            self._soft = ScriptedNlp(self.soft_outcomes, terminal='soft', backend=self.backend, warm=False)
        return self._soft


def test_a_first_solve_that_succeeds_is_the_result_alone():
    s = ScriptedNlp([True])
    r = s.solve_with_fallback(np.zeros(2), None)
    assert r.success and r.solver == 'nlp/fatrop' and r.solve_time_s == 0.5 and 'attempts' not in r.extra
    assert s.calls == [('fatrop', True)]


def test_a_failed_warm_start_is_retried_cold_first():
    s = ScriptedNlp([False, True])
    r = s.solve_with_fallback(np.zeros(2), None)
    assert s.calls == [('fatrop', True), ('fatrop', False)]
    assert r.success and r.solver == 'nlp/fatrop (cold start)'
    assert r.extra['attempts'] == [('nlp/fatrop', 'failed', 0.5)] and r.solve_time_s == pytest.approx(1.0)


def test_then_ipopt_on_the_same_problem():
    s = ScriptedNlp([False, False, True])
    r = s.solve_with_fallback(np.zeros(2), None)
    assert s.calls == [('fatrop', True), ('fatrop', False), ('ipopt', False)]
    assert r.success and r.solver == 'nlp/ipopt'
    assert [a[0] for a in r.extra['attempts']] == ['nlp/fatrop', 'nlp/fatrop (cold start)']
    assert r.solve_time_s == pytest.approx(1.5)


@pytest.mark.parametrize('soft_ok', [True, False])
def test_last_the_soft_terminal_condition_when_the_exact_one_fails(soft_ok):
    s = ScriptedNlp([False, False, False], soft_outcomes=[soft_ok])
    r = s.solve_with_fallback(np.zeros(2), None)
    assert s.calls == [('fatrop', True), ('fatrop', False), ('ipopt', False)]
    assert s._soft.calls == [('fatrop', False)]
    assert r.success == soft_ok and r.solver == 'nlp/fatrop (soft terminal)'
    assert len(r.extra['attempts']) == 3 and r.solve_time_s == pytest.approx(2.0)
    # the stored warm start was dropped at the cold retry, and a soft-terminal plan does not become the exact one's
    assert s._warm is None


def test_no_cold_retry_without_a_warm_start_no_ipopt_retry_on_ipopt_no_soft_terminal_when_already_soft():
    s = ScriptedNlp([False, True], warm=False)
    assert s.solve_with_fallback(np.zeros(2), None).solver == 'nlp/ipopt'
    assert s.calls == [('fatrop', False), ('ipopt', False)]
    s = ScriptedNlp([False, False], backend='ipopt', soft_outcomes=[True])
    r = s.solve_with_fallback(np.zeros(2), None)
    assert s.calls == [('ipopt', True), ('ipopt', False)] and r.solver == 'nlp/ipopt (soft terminal)'
    s = ScriptedNlp([False, False, False], terminal='soft')
    r = s.solve_with_fallback(np.zeros(2), None)
    assert not r.success and r.solver == 'nlp/ipopt' and s._soft is None
    assert len(r.extra['attempts']) == 2 and r.solve_time_s == pytest.approx(1.5)
