"""The paper's optimal control problem (2)-(3) on model (1), and its direct (``nlp``) solver.

Problem (section 4.2.1): over the horizon [t_i, t_i + t_p] on a grid of step h (N = t_p / h stages,
inputs held over each step),

    minimise   J = sum_k h delta_k u3_k                          (2): generator energy while fuel is injected
    subject to x_{k+1} = F(x_k, u_k, v_k)                        model (1), RK4 over one step (CasADi 'rk')
               x1min <= x1_k <= x1max, x2min <= x2_k <= x2max    state constraints (soft, see below)
               u1min <= u1 <= 1, u2min <= u2 <= 1, 0 <= u3 <= 1   input bounds
               x_N = (x_min + x_max) / 2                          terminal condition (3)

J is counted in "seconds of full generator power" (u3 = 1 for one second); ``cost_j`` multiplies by
the generator's rated electrical power. x1 is coolant minus ambient temperature, so its bounds are the
temperature limits in degC minus the ambient temperature of the horizon.

Choices, and why:

* State constraints, two formulations of the same bounds. Soft: slack variables s1, s2 >= 0 per stage
  with x1min - s1 <= x1 <= x1max + s1 (the same for x2) and an L1 penalty rho h s in the cost. An L1
  penalty is exact: when the constraints can be met and rho exceeds their multipliers, the optimum is
  the one of the hard problem; when they cannot (buffer empty and generator saturated, the paper's
  Figure 14 at 1000 s) the violation is minimised and reported (``violation_s``, ``max_violation``)
  instead of an infeasible solve. Hard: the bounds on the decision states x_1..x_N themselves, three
  controls per stage instead of five and no inequality rows: the warm-started bench solve takes 6
  fatrop iterations and about 16 ms instead of 9 and 30 ms (with mu_init 1e-3 instead of 1e-2). The
  controller's default (``state_constraints='hard_first'``) solves the hard problem and falls back to
  the soft one when x0 is already outside the bounds or the hard solve fails; on koblenz_trier 2-4 of
  about 170 solves took the soft problem.
* The terminal condition (3) is exact (``terminal='exact'``, an equality, as in the paper) or soft
  (the default: an L1 penalty on the residual r in band widths, smoothed as sqrt(r^2 + eps^2) - eps
  with eps = 0.01 for conditioning, weight ``terminal_penalty`` per band width). A weight above the
  multipliers of a feasible case (about 140 s per SOC band: recharging a band at full generator power
  while fuel is injected; a few s per K) reproduces (3) whenever it can be met, up to a residual of
  order multiplier * eps / weight. The default, 70 s per band, is below that on purpose: an
  economic terminal cost that prices charge missing at the horizon's end at about half of a
  full-price recharge, since part of any recharge comes free on the next descent. Fitted on
  koblenz_trier against the clairvoyant bound on the control model (gap 16.7 % at 1000, 3.5 % at 70;
  see the closing note of the controller issue); the tests that compare with the paper's problem use
  ``terminal='exact'``. An exact terminal condition that cannot be met gives a failed solve with its
  status reported, never an exception; ``solve_with_fallback`` then tries the soft one.
* Regularisation: the paper's cost (2) sees pump and fan power only through the buffer: when the
  buffer constraints are not binding (e.g. delta = 0 over the whole horizon), pump and fan are free
  and the optimum is not unique. A small term ``electrical_regularisation`` * psi_c(u1, u2) / c8 * h
  (pump + fan electrical energy in generator-seconds, weight 1e-3) picks the least-energy one among
  the near-optimal solutions; it changes J by far less than the 1 % tolerance the tests use, and the
  reported ``cost_s`` is the paper's J alone (``objective`` holds the full objective). A further
  1e-4 h u3^2 removes the degeneracy of u3 while no fuel is injected (any charging then is free).

The NLP is built once per (settings, model constants) as a function of parameters (initial state,
external variables v1..v4 and delta over the horizon; the bounds enter through lbg/ubg), with SX
expressions (``expand``) and variables in stage order (x0, u0, x1, u1, ..., xN) so fatrop detects
the optimal-control structure; IPOPT on the same NLP is the fallback. Controls per stage are
(u1, u2, u3) (hard) or (u1, u2, u3, s1, s2) (soft). fatrop takes no multiplier guesses (the same
iterates with them zeroed), so a warm start is the shifted primal solution alone.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import casadi as ca
import numpy as np

from aux_plant.control_model import N_U, N_V, N_X, ControlModelParams, f2, psi_c, rhs
from aux_controller.settings import ControllerSettings


class HorizonDataError(ValueError):
    """External-variable data over the horizon with the wrong shape or non-finite values."""


@dataclasses.dataclass(frozen=True)
class HorizonData:
    """External variables over the horizon: sample k holds from k h to (k+1) h."""

    v: np.ndarray               # [N, 4] v1..v4 in EXTERNAL_NAMES order (W, W, m/s, W)
    delta: np.ndarray           # [N] 1 when fuel is injected, else 0 (a fraction on coarse grids)
    ambient_degc: float         # [degC] ambient temperature over the horizon

    def __post_init__(self):
        v = np.asarray(self.v, dtype=float)
        delta = np.asarray(self.delta, dtype=float)
        if v.ndim != 2 or v.shape[1] != N_V:
            raise HorizonDataError(f'external variables v must have shape (N, {N_V}), got {v.shape}')
        if delta.shape != (v.shape[0],):
            raise HorizonDataError(f'delta must have shape ({v.shape[0]},), got {delta.shape}')
        if not np.all(np.isfinite(v)) or not np.all(np.isfinite(delta)):
            raise HorizonDataError('external variables and delta must be finite')
        if np.any((delta < 0) | (delta > 1)):
            raise HorizonDataError('delta must be in [0, 1] (1: fuel injected; fractions on coarse grids)')
        if not math.isfinite(float(self.ambient_degc)):
            raise HorizonDataError('ambient temperature must be finite')
        object.__setattr__(self, 'v', v)
        object.__setattr__(self, 'delta', delta)
        object.__setattr__(self, 'ambient_degc', float(self.ambient_degc))

    def __len__(self) -> int:
        return self.v.shape[0]

    def window(self, start: int, n: int, pad_delta: float | None = None) -> 'HorizonData':
        """n samples from start; past the end the last sample is held (delta there = pad_delta if given)."""
        raw = np.arange(start, start + n)
        idx = np.minimum(raw, len(self) - 1)
        delta = self.delta[idx].copy()
        if pad_delta is not None:
            delta[raw >= len(self)] = pad_delta
        return HorizonData(self.v[idx], delta, self.ambient_degc)


@dataclasses.dataclass(frozen=True)
class StateBounds:
    x1_min: float   # [K] coolant minus ambient
    x1_max: float
    x2_min: float   # [-]
    x2_max: float

    @property
    def x_mid(self) -> np.ndarray:
        return np.array([(self.x1_min + self.x1_max) / 2, (self.x2_min + self.x2_max) / 2])


def state_bounds(settings: ControllerSettings, ambient_degc: float) -> StateBounds:
    """The bounds the plan keeps: the limits tightened by the margins (a back-off for the control
    model's error against the plant; the run summaries judge against the limits themselves)."""
    m1, m2 = settings.coolant_margin_k, settings.soc_margin
    return StateBounds(settings.coolant_min_degc + m1 - ambient_degc, settings.coolant_max_degc - m1 - ambient_degc,
                       settings.soc_min + m2, settings.soc_max - m2)


@dataclasses.dataclass
class OcpResult:
    """Outcome of one solve. On failure ``x``/``u`` hold the best iterate (or the initial guess)."""

    solver: str                 # 'nlp/fatrop', 'nlp/ipopt', 'pmp'
    status: str                 # solver's return status
    success: bool
    iterations: int
    solve_time_s: float         # [s] wall time
    step_s: float
    x: np.ndarray               # [N+1, 2] states
    u: np.ndarray               # [N, 3] inputs
    cost_s: float               # the paper's J: sum h delta u3 [s of full generator power]
    objective: float            # full objective (J + penalties + regularisation)
    violation_s: float          # [s] time with a state bound violated by more than the tolerance
    max_violation: dict         # {'x1_k': .., 'x2': ..} largest bound violations
    terminal_residual: np.ndarray  # x_N - x_mid
    lambda2: float = float('nan')   # pmp: the buffer's adjoint (first segment)
    extra: dict = dataclasses.field(default_factory=dict)

    def cost_j(self, generator_max_power_w: float) -> float:
        """J in joules of generator electrical energy."""
        return self.cost_s * generator_max_power_w


VIOLATION_TOL = {'x1_k': 0.05, 'x2': 1e-4}

# fatrop's convergence tolerance (its scaled KKT error; settings.solver_tolerance, default 1e-4). At 1e-6, 4 of 101 warm solves on
# koblenz_trier ran into the iteration limit: the cost had settled within 1e-7 by iteration 20, but the
# dual infeasibility crawled down at about 1e-4 with inertia corrections every step (a nearly singular
# reduced Hessian where pump and fan are almost free). At 1e-4 the same problems converge in about
# 20 iterations to the same cost (within 1e-3 relative). IPOPT, the fallback, keeps 1e-6 (or tighter).


def evaluate(x: np.ndarray, u: np.ndarray, data: HorizonData, bounds: StateBounds, step_s: float) -> dict:
    """Paper cost, bound violations and terminal residual of a trajectory (states at the grid points)."""
    n = len(data)
    x1v = np.maximum(np.maximum(bounds.x1_min - x[:n, 0], x[:n, 0] - bounds.x1_max), 0.0)
    x2v = np.maximum(np.maximum(bounds.x2_min - x[:n, 1], x[:n, 1] - bounds.x2_max), 0.0)
    violated = (x1v > VIOLATION_TOL['x1_k']) | (x2v > VIOLATION_TOL['x2'])
    return {
        'cost_s': float(step_s * np.sum(data.delta * u[:, 2])),
        'violation_s': float(step_s * np.count_nonzero(violated)),
        'max_violation': {'x1_k': float(x1v.max(initial=0.0)), 'x2': float(x2v.max(initial=0.0))},
        'terminal_residual': x[n] - bounds.x_mid,
    }


def step_function(params: ControlModelParams, step_s: float) -> ca.Function:
    """F(x, u, v) -> x_next: model (1) over one step with inputs and external variables held (RK4)."""
    x = ca.SX.sym('x', N_X)
    u = ca.SX.sym('u', N_U)
    v = ca.SX.sym('v', N_V)
    p = ca.vertcat(u, v)
    ode = ca.vertcat(*rhs(x, p[:N_U], p[N_U:], params))
    integ = ca.integrator('rk4', 'rk', {'x': x, 'p': p, 'ode': ode}, 0.0, step_s,
                          {'simplify': True, 'number_of_finite_elements': 1})
    xn = integ(x0=x, p=p)['xf']
    return ca.Function('F', [x, u, v], [xn], ['x', 'u', 'v'], ['x_next'])


class Simulator:
    """Model (1) rolled out on the grid with the same discretisation as the solvers."""

    def __init__(self, params: ControlModelParams, step_s: float):
        self.F = step_function(params, step_s)
        self._maps: dict[int, ca.Function] = {}

    def rollout(self, x0, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        n = u.shape[0]
        if n not in self._maps:
            self._maps[n] = self.F.mapaccum(n)
        xs = np.array(self._maps[n](np.asarray(x0, dtype=float), u.T, v.T))
        return np.vstack([np.asarray(x0, dtype=float)[None, :], xs.T])


class NlpSolver:
    """Direct multiple shooting of (2)-(3), built once, solved with new parameters every update.

    ``state_constraints='soft'``: controls (u1, u2, u3, s1, s2), the L1-penalised state bounds.
    ``'hard'``: controls (u1, u2, u3), the state bounds as bounds on the decision states x_1..x_N; the
    cheaper problem (three controls instead of five and no inequality rows per stage: about 40 % less
    solve time in the bench), and the same optimum whenever the bounds can be met, since the L1
    penalty is exact. ``solve_with_fallback`` of a hard solver falls back to its soft twin when the
    hard problem fails (infeasible) or the initial state is already outside the bounds.
    """

    terminal_smoothing = 1e-2   # [band widths] smoothing of the soft terminal L1 penalty

    def __init__(self, settings: ControllerSettings, params: ControlModelParams | None = None,
                 n_steps: int | None = None, backend: str | None = None, state_constraints: str | None = None,
                 warm_instance: bool = True):
        self.settings = settings
        self.params = params or ControlModelParams()
        self.n = int(n_steps if n_steps is not None else settings.n_steps)
        self.h = float(settings.step_s)
        self.backend = backend or settings.nlp_backend
        if state_constraints is None:
            state_constraints = 'hard' if settings.state_constraints == 'hard_first' else 'soft'
        if state_constraints not in ('hard', 'soft'):
            raise ValueError(f"state_constraints must be 'hard' or 'soft', got {state_constraints!r}")
        self.hard = state_constraints == 'hard'
        self.N_W = N_U if self.hard else N_U + 2     # controls per stage (slacks s1, s2 only when soft)
        # fatrop instances (each costs 0.6-0.8 s to construct): a soft solver keeps two of the same NLP,
        # a warm-started one with the short iteration limit warm_max_iterations and a cold one with
        # max_iterations, unless warm_instance is False (a hard solver's soft twin: one, max_iterations);
        # a hard solver keeps one, warm_max_iterations, warm or cold: past it, the soft problem.
        self._instance = {'warm': 'fatrop_warm' if self.hard or warm_instance else 'fatrop',
                          'cold': 'fatrop_warm' if self.hard else 'fatrop'}
        self.simulator = Simulator(self.params, self.h)
        self._build()
        self._solvers: dict[str, Any] = {}
        self._warm: dict[str, np.ndarray] | None = None
        self._warm_started = False      # did the last solve start from the stored (shifted) solution?
        self._soft_states: NlpSolver | None = None   # a hard solver's soft twin (its fallback)
        self._soft: NlpSolver | None = None          # an exact-terminal solver's soft-terminal twin

    # -- construction ---------------------------------------------------------------------------
    def _build(self):
        s, p, n, h = self.settings, self.params, self.n, self.h
        F = self.simulator.F
        x0 = ca.SX.sym('x0', N_X)
        V = ca.SX.sym('V', N_V, n)
        D = ca.SX.sym('D', n)
        band = ca.SX.sym('band', 4)   # x1min, x1max, x2min, x2max (for the soft terminal penalty only)
        # Decision states are scaled by the band widths (z = x / xs) so both are of order one.
        xs = self._xs = np.array([s.coolant_max_degc - s.coolant_min_degc, s.soc_max - s.soc_min])
        rho1 = s.state_penalty * xs[0]          # per scaled unit of x1 slack
        rho2 = s.state_penalty * xs[0]          # the same weight per band width for x2
        eps_reg = s.electrical_regularisation
        X = [ca.SX.sym(f'x_{k}', N_X) for k in range(n + 1)]
        W = [ca.SX.sym(f'w_{k}', self.N_W) for k in range(n)]
        # One stage as a function, mapped over the horizon (its SX expansion in C++ instead of a
        # Python loop over the stages: 0.05 s instead of 0.4 s).
        xk, xn = ca.SX.sym('xk', N_X), ca.SX.sym('xn', N_X)
        wk, vk, dk = ca.SX.sym('wk', self.N_W), ca.SX.sym('vk', N_V), ca.SX.sym('dk')
        u = wk[:N_U]
        gk = [xn - F(xk * xs, u, vk) / xs]   # gap closing first (fatrop's convention)
        kinds = ['dyn'] * N_X
        jk = h * (dk * u[2] + eps_reg * (psi_c(u[0], u[1], p) / p.c8 + 0.1 * u[2] ** 2))
        if not self.hard:   # hard: the state bounds are bounds on X[1..N] (lbx/ubx), no rows here
            s1, s2 = wk[3], wk[4]
            gk += [xk[0] + s1, xk[0] - s1, xk[1] + s2, xk[1] - s2]
            kinds += ['x1_lo', 'x1_hi', 'x2_lo', 'x2_hi']
            jk += h * (rho1 * s1 + rho2 * s2)
        stage = ca.Function('stage', [xk, wk, vk, dk, xn], [ca.vertcat(*gk), jk, h * dk * u[2]])
        Xm = ca.horzcat(*X)
        g_stages, j_stages, jp_stages = stage.map(n)(Xm[:, :n], ca.horzcat(*W), V, D.T, Xm[:, 1:])
        # The initial state enters as the bounds of X[0] (lbx = ubx = x0), not as a constraint, so
        # fatrop's structure detection sees only gap-closing equalities between stages. Variables in
        # stage order (x0, w0, x1, w1, ..., xN), constraints stage by stage (the columns of g_stages).
        w = [v for k in range(n) for v in (X[k], W[k])]
        g = [ca.vec(g_stages)]
        self._g_kind = kinds * n
        J_paper, J = ca.sum2(jp_stages), ca.sum2(j_stages)
        w.append(X[n])
        if s.terminal == 'exact':
            g.append(X[n])
            self._g_kind += ['term'] * N_X
        else:
            mid1, mid2 = (band[0] + band[1]) / 2, (band[2] + band[3]) / 2
            r1 = (X[n][0] * xs[0] - mid1) / (band[1] - band[0])
            r2 = (X[n][1] * xs[1] - mid2) / (band[3] - band[2])
            eps = self.terminal_smoothing
            J += s.terminal_penalty * (ca.sqrt(r1 ** 2 + eps ** 2) - eps + ca.sqrt(r2 ** 2 + eps ** 2) - eps)
        self._w = ca.vertcat(*w)
        self._nw = self._w.numel()
        self._P = ca.vertcat(x0, ca.vec(V), D, band)
        self._nlp = {'x': self._w, 'p': self._P, 'f': J, 'g': ca.vertcat(*g)}
        self._paper_cost = ca.Function('J', [self._w, self._P], [J_paper])
        self._g_kind = np.array(self._g_kind)
        # Index maps into w.
        stride = N_X + self.N_W
        self._ix = np.array([[k * stride + i for i in range(N_X)] for k in range(n + 1)])
        self._iw = np.array([[k * stride + N_X + i for i in range(self.N_W)] for k in range(n)])

    def _solver(self, backend: str):
        if backend not in self._solvers:
            s = self.settings
            if backend in ('fatrop', 'fatrop_warm'):
                # Two instances of the same NLP: a warm-started attempt with a short iteration limit
                # (a shifted plan that is a poor start is cheaper to abandon than to finish) and the
                # cold one with the full limit.
                equality = [bool(k in ('init', 'dyn', 'term')) for k in self._g_kind]
                limit = s.warm_max_iterations if backend == 'fatrop_warm' else s.max_iterations
                opts = {'expand': True, 'structure_detection': 'auto', 'equality': equality,
                        'print_time': False, 'debug': False,
                        'fatrop': {'print_level': 0, 'max_iter': limit, 'tol': s.solver_tolerance,
                                   'mu_init': s.barrier_init}}
            elif backend == 'ipopt':
                opts = {'expand': True, 'print_time': False,
                        'ipopt': {'print_level': 0, 'max_iter': s.max_iterations, 'tol': min(s.solver_tolerance, 1e-6),
                                  'sb': 'yes', 'warm_start_init_point': 'yes', 'mu_init': 1e-2,
                                  'warm_start_bound_push': 1e-6, 'warm_start_mult_bound_push': 1e-6}}
            else:
                raise ValueError(f'unknown NLP backend {backend!r}')
            plugin = 'fatrop' if backend == 'fatrop_warm' else backend
            self._solvers[backend] = ca.nlpsol(f'ocp_{backend}', plugin, self._nlp, opts)
        return self._solvers[backend]

    # -- bounds and guesses ---------------------------------------------------------------------
    def _bounds(self, bounds: StateBounds, x0: np.ndarray):
        s, n = self.settings, self.n
        lbx = np.full(self._nw, -np.inf)
        ubx = np.full(self._nw, np.inf)
        lbx[self._ix[0]] = ubx[self._ix[0]] = x0 / self._xs
        lbx[self._iw[:, 0]], ubx[self._iw[:, 0]] = s.pump_min, 1.0
        lbx[self._iw[:, 1]], ubx[self._iw[:, 1]] = s.fan_min, 1.0
        lbx[self._iw[:, 2]], ubx[self._iw[:, 2]] = 0.0, 1.0
        if self.hard:
            lo = np.array([bounds.x1_min, bounds.x2_min]) / self._xs
            hi = np.array([bounds.x1_max, bounds.x2_max]) / self._xs
            lbx[self._ix[1:].ravel()] = np.tile(lo, n)
            ubx[self._ix[1:].ravel()] = np.tile(hi, n)
        else:
            lbx[self._iw[:, 3:].ravel()] = 0.0
        kinds = self._g_kind
        lbg = np.zeros(len(kinds))
        ubg = np.zeros(len(kinds))
        xs = self._xs
        lbg[kinds == 'x1_lo'], ubg[kinds == 'x1_lo'] = bounds.x1_min / xs[0], np.inf
        lbg[kinds == 'x1_hi'], ubg[kinds == 'x1_hi'] = -np.inf, bounds.x1_max / xs[0]
        lbg[kinds == 'x2_lo'], ubg[kinds == 'x2_lo'] = bounds.x2_min / xs[1], np.inf
        lbg[kinds == 'x2_hi'], ubg[kinds == 'x2_hi'] = -np.inf, bounds.x2_max / xs[1]
        if np.any(kinds == 'term'):
            lbg[kinds == 'term'] = ubg[kinds == 'term'] = bounds.x_mid / xs
        return lbx, ubx, lbg, ubg

    def initial_guess(self, x0, data: HorizonData, bounds: StateBounds, u: np.ndarray | None = None) -> np.ndarray:
        """A rollout of model (1) under ``u``, by default under a simple feedback rule that keeps the
        states near mid-band (pump and fan proportional to the temperature above mid-band, generator
        holding the state of charge), so a cold start begins inside the bounds where that is possible."""
        n = self.n
        if u is None:
            x, u = feedback_rollout(self.simulator.F, self.params, self.settings, x0, data.window(0, n), bounds)
        else:
            x = self.simulator.rollout(x0, u, data.v[:n])
        return self.pack(x, u, bounds)

    def pack(self, x: np.ndarray, u: np.ndarray, bounds: StateBounds) -> np.ndarray:
        w = np.zeros(self._nw)
        w[self._ix.ravel()] = (x / self._xs).ravel()
        w[self._iw[:, :N_U].ravel()] = u.ravel()
        if self.hard:
            return w
        xk = x[:self.n]
        w[self._iw[:, 3]] = (np.maximum(np.maximum(bounds.x1_min - xk[:, 0], xk[:, 0] - bounds.x1_max), 0.0)
                             / self._xs[0] + 1e-4)
        w[self._iw[:, 4]] = (np.maximum(np.maximum(bounds.x2_min - xk[:, 1], xk[:, 1] - bounds.x2_max), 0.0)
                             / self._xs[1] + 1e-4)
        return w

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return w[self._ix] * self._xs, w[self._iw[:, :N_U]]

    def shift_warm_start(self, n_shift: int) -> None:
        """Shift the stored solution by n_shift stages (receding horizon), holding the last stage."""
        if self._soft_states is not None:
            self._soft_states.shift_warm_start(n_shift)
        if self._warm is None or n_shift <= 0:
            return
        n = self.n
        w = self._warm['w']
        xs, ws = w[self._ix], w[self._iw]
        idx_x = np.minimum(np.arange(n + 1) + n_shift, n)
        idx_w = np.minimum(np.arange(n) + n_shift, n - 1)
        new = np.zeros_like(w)
        new[self._ix.ravel()] = xs[idx_x].ravel()
        new[self._iw.ravel()] = ws[idx_w].ravel()
        # Multipliers: per-stage blocks in g, same shift.
        lam_g = self._warm['lam_g']
        per_stage = N_X if self.hard else N_X + 4
        head, tail = 0, len(lam_g) - n * per_stage
        blocks = lam_g[head:head + n * per_stage].reshape(n, per_stage)[idx_w]
        lam_g_new = np.concatenate([lam_g[:head], blocks.ravel(), lam_g[len(lam_g) - tail:]])
        lam_x = self._warm['lam_x']
        lam_x_new = np.zeros_like(lam_x)
        lam_x_new[self._ix.ravel()] = lam_x[self._ix][idx_x].ravel()
        lam_x_new[self._iw.ravel()] = lam_x[self._iw][idx_w].ravel()
        self._warm = {'w': new, 'lam_g': lam_g_new, 'lam_x': lam_x_new}

    def reset(self) -> None:
        self._warm = None
        if self._soft_states is not None:
            self._soft_states.reset()

    # -- solving --------------------------------------------------------------------------------
    def solve(self, x0, data: HorizonData, backend: str | None = None, guess: np.ndarray | None = None) -> OcpResult:
        """Solve from x0 over ``data`` (at least N samples); never raises on a solver failure."""
        if len(data) < self.n:
            data = data.window(0, self.n)
        data = data.window(0, self.n) if len(data) > self.n else data
        x0 = np.asarray(x0, dtype=float)
        bounds = state_bounds(self.settings, data.ambient_degc)
        backend = backend or self.backend
        lbx, ubx, lbg, ubg = self._bounds(bounds, x0)
        pvals = np.concatenate([x0, data.v.T.ravel(order='F'), data.delta,
                                [bounds.x1_min, bounds.x1_max, bounds.x2_min, bounds.x2_max]])
        args = {'p': pvals, 'lbx': lbx, 'ubx': ubx, 'lbg': lbg, 'ubg': ubg}
        self._warm_started = guess is None and self._warm is not None
        if guess is not None:
            args['x0'] = guess
        elif self._warm is not None:
            args['x0'] = self._warm['w'].copy()
            args['x0'][self._ix[0]] = x0 / self._xs
            args['lam_g0'] = self._warm['lam_g']
            args['lam_x0'] = self._warm['lam_x']
        else:
            args['x0'] = self.initial_guess(x0, data, bounds)
        solver_name = f'nlp/{backend}'
        instance = backend
        if backend == 'fatrop' and self.settings.warm_max_iterations < self.settings.max_iterations:
            instance = self._instance['warm' if self._warm_started else 'cold']
        t0 = time.perf_counter()
        try:
            solver = self._solver(instance)
            sol = solver(**args)
            stats = solver.stats()
            status = str(stats.get('return_status', stats.get('unified_return_status', '')))
            success = bool(stats.get('success', False))
            iterations = int(stats.get('iter_count', -1))
            w = np.array(sol['x']).ravel()
            objective = float(sol['f'])
            lam_g, lam_x = np.array(sol['lam_g']).ravel(), np.array(sol['lam_x']).ravel()
        except Exception as exc:  # noqa: BLE001 - a failed solve is a result, not a crash
            status, success, iterations = f'exception: {exc}'.splitlines()[0][:200], False, -1
            w, objective, lam_g, lam_x = args['x0'], float('nan'), None, None
        elapsed = time.perf_counter() - t0
        if not np.all(np.isfinite(w)):
            success = False
            w = args['x0']
        x, u = self.unpack(w)
        if success:
            self._warm = {'w': w, 'lam_g': lam_g, 'lam_x': lam_x}
        ev = evaluate(x, u, data, bounds, self.h)
        return OcpResult(solver=solver_name, status=status, success=success, iterations=iterations,
                         solve_time_s=elapsed, step_s=self.h, x=x, u=u, cost_s=ev['cost_s'], objective=objective,
                         violation_s=ev['violation_s'], max_violation=ev['max_violation'],
                         terminal_residual=ev['terminal_residual'])

    def prepare(self) -> None:
        """Construct the solvers now (construction is not part of any solve time)."""
        if self.backend == 'fatrop' and self.settings.warm_max_iterations < self.settings.max_iterations:
            for instance in set(self._instance.values()):
                self._solver(instance)
        else:
            self._solver(self.backend)
        if self.hard:
            self._soft_state_solver().prepare()
        elif self.settings.terminal == 'exact':
            self._soft_terminal_solver()._solver(self.backend)

    def _soft_state_solver(self) -> 'NlpSolver':
        if self._soft_states is None:
            self._soft_states = NlpSolver(self.settings, self.params, self.n, self.backend, state_constraints='soft',
                                          warm_instance=False)
        return self._soft_states

    def _soft_terminal_solver(self) -> 'NlpSolver':
        if self._soft is None:   # the last resort: soft terminal condition and soft state bounds
            self._soft = NlpSolver(self.settings.replace(terminal='soft'), self.params, self.n, self.backend,
                                   state_constraints='soft')
        return self._soft

    def adopt(self, result: OcpResult, bounds: StateBounds) -> None:
        """Take another formulation's solution as the warm start (primal only: fatrop does not use
        multiplier guesses, measured: the same iterates with the multipliers zeroed)."""
        ng = len(self._g_kind)
        self._warm = {'w': self.pack(result.x, result.u, bounds), 'lam_g': np.zeros(ng), 'lam_x': np.zeros(self._nw)}

    def solve_with_fallback(self, x0, data: HorizonData) -> OcpResult:
        """A hard solver: the hard problem first, unless x0 is already outside the bounds; when it fails
        (infeasible, or not converged), the soft one (below); each then warm-starts from the other's
        solution. A soft solver: fatrop first; on failure IPOPT on the same NLP; with an exact terminal
        condition that still fails (e.g. mid-band unreachable), the same problem with the soft terminal
        condition. The result names the solver that produced it and carries the total wall time of all
        attempts."""
        if not self.hard:
            return self._soft_chain(x0, data)
        x0 = np.asarray(x0, dtype=float)
        bounds = state_bounds(self.settings, data.ambient_degc)
        soft = self._soft_state_solver()
        attempts = []
        if bounds.x1_min <= x0[0] <= bounds.x1_max and bounds.x2_min <= x0[1] <= bounds.x2_max:
            result = self.solve(x0, data)
            if result.success:
                soft.adopt(result, bounds)
                return result
            attempts.append(result)
        result = soft._soft_chain(x0, data)
        result.solver += ' (soft state bounds)'
        if result.success:
            self.adopt(result, bounds)
        else:
            self._warm = None
        return _after_attempts(result, attempts)

    def _soft_chain(self, x0, data: HorizonData) -> OcpResult:
        attempts = []
        result = self.solve(x0, data)
        if not result.success and self._warm_started:
            # A shifted plan can be a poor start for the interior-point iteration (measured: 3 of 101
            # warm fatrop solves on koblenz_trier ran into the iteration limit, the same problems from
            # the feedback rollout converge in 30-80 iterations): retry cold before changing solver.
            attempts.append(result)
            self._warm = None
            result = self.solve(x0, data)
            result.solver += ' (cold start)'
        if not result.success and self.backend != 'ipopt':
            attempts.append(result)
            result = self.solve(x0, data, backend='ipopt')
        if not result.success and self.settings.terminal == 'exact':
            attempts.append(result)
            result = self._soft_terminal_solver().solve(x0, data)
            result.solver += ' (soft terminal)'
            if result.success:
                self._warm = None
        return _after_attempts(result, attempts)


def _after_attempts(result: OcpResult, attempts: list[OcpResult]) -> OcpResult:
    """The result of the last attempt, carrying the failed attempts before it (ahead of any it already
    carries) and their wall time."""
    if attempts:
        result.extra['attempts'] = ([(a.solver, a.status, a.solve_time_s) for a in attempts]
                                    + result.extra.get('attempts', []))
        result.solve_time_s += sum(a.solve_time_s for a in attempts)
    return result


def feedback_rollout(F: ca.Function, params: ControlModelParams, settings: ControllerSettings, x0,
                     data: HorizonData, bounds: StateBounds) -> tuple[np.ndarray, np.ndarray]:
    """Roll model (1) out under a proportional rule (the NLP's cold-start guess)."""
    n = len(data)
    x = np.zeros((n + 1, N_X))
    u = np.zeros((n, N_U))
    x[0] = x0
    mid = bounds.x_mid
    half1 = (bounds.x1_max - bounds.x1_min) / 2
    for k in range(n):
        e = (x[k, 0] - mid[0]) / half1
        u1 = float(np.clip(0.4 + 0.6 * e, settings.pump_min, 1.0))
        u2 = float(np.clip(e, settings.fan_min, 1.0))
        hold = hand_optimum_constant_soc(params, u1, u2, data.v[k, 3])
        u3 = float(np.clip(hold + 20.0 * (mid[1] - x[k, 1]), 0.0, 1.0))
        u[k] = (u1, u2, u3)
        x[k + 1] = np.array(F(x[k], u[k], data.v[k])).ravel()
    return x, u


def hand_optimum_constant_soc(params: ControlModelParams, u1: float, u2: float, v4_w: float) -> float:
    """u3 that keeps the SOC constant (f2 = 0 <=> psi_n = 0): (c9 v4 + psi_c(u1, u2)) / c8."""
    return (params.c9 * v4_w + psi_c(u1, u2, params)) / params.c8


__all__ = ['HorizonData', 'HorizonDataError', 'StateBounds', 'state_bounds', 'OcpResult', 'evaluate',
           'step_function', 'Simulator', 'NlpSolver', 'hand_optimum_constant_soc', 'f2']
