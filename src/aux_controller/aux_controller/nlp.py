"""
The direct (``nlp``) solver of problem (2)-(3): multiple shooting in CasADi, solved with fatrop.
IPOPT is the fallback; the NLP is built once and solved every update with new parameters.

The formulation (hard and L1-soft state bounds, the soft terminal condition, the regularisation, the
variable order fatrop needs) and the measured trade-offs are in doc/controller.md.
"""
from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np

from aux_common.signals import ExternalSeries, N_U, N_V, N_X, V4
from aux_controller import instances
from aux_controller.compiled import compiled
from aux_controller.discretisation import feedback_rollout, Simulator, stage_substeps, StageGrid, step_function
from aux_controller.lookahead import lookahead_price, overflow_threshold
from aux_controller.model import ControlModelParams, net_buffer_power, psi_c
from aux_controller.problem import (clutch_fan, clutch_fan_cost, clutch_fan_inputs, cold_running, cold_running_cost,
                                    cold_running_inputs, evaluate, generator_command_max, generator_rating,
                                    has_pump_floor, OcpResult, pump_floor, state_bounds, StateBounds)
from aux_controller.settings import ControllerSettings


BUFFER_ROW_SCALE_W = 1e4   # [W] scale of the buffer power rows
FREE_SMOOTHING = 1e-3      # [-] smoothing of max(u3 - braking, 0) in the 'braking' cost
PUMP_FLOOR_SMOOTHING = 5e-2  # [-] smoothing of the pump speed max(u1, floor), over by at most half of it
#                             (1e-2 did not converge in 200 iterations: doc/controller.md)
PAST_END_WIDENING = 10.0   # [band widths] the state bounds past the route's end widen by this much each way
#                            (free in effect, finite so that no variable changes from bounded to free)
U3_OPEN = 1e-6   # [-] least width of u3's bounds: a generator without rating (u3_max 0) gets [0, 1e-6]
#                  (6 mW at 6 kW), never lbx = ubx, so the NLP's structure never changes between solves
#                  (a change makes fatrop drop its options under CasADi 3.8.2: doc/controller.md, section 6)


def soc_threshold_value(soc, threshold, mid, c8: float, smoothing):
    """
    The cost [generator-seconds] of ending a horizon at soc under ``terminal_soc_value: threshold`` (doc 4).

    The recharge price for the charge up to threshold, nothing above: -(mn(soc, threshold) - mid) / c8, mn the
    smoothed min 0.5 (x + s - sqrt((x - s)^2 + e^2)), under the true min by at most e / 2 (e = smoothing).
    """
    low = 0.5 * (soc + threshold - ca.sqrt((soc - threshold) ** 2 + smoothing ** 2))
    return soc_terminal_value(low - mid, c8, 1.0, smoothing)


def soc_terminal_value(dsoc, c8: float, surplus_credit: float, smoothing):
    """
    The cost [generator-seconds] of ending a horizon dsoc off mid-band, priced as the run's SOC correction prices it.

    The correction buys a shortfall back at the generator's efficiency: dsoc E / eta of engine energy, which is
    -dsoc E / P_max = -dsoc / c8 of full generator output in the cost's unit (paid generation, eta cancels). A surplus
    is credited at surplus_credit of that price (1: linear, exactly the correction): -a d + (1 - a) m(d) over c8,
    with m the smoothed max(-d, 0), 0.5 (sqrt(d^2 + e^2) - d), which errs by at most e / 2 (e = smoothing).
    """
    linear = -dsoc / c8
    if surplus_credit == 1.0:
        return linear
    shortfall = 0.5 * (ca.sqrt(dsoc ** 2 + smoothing ** 2) - dsoc) / c8
    return surplus_credit * linear + (1.0 - surplus_credit) * shortfall


class NlpSolver:
    """
    Direct multiple shooting of (2)-(3), built once, solved with new parameters every update.

    ``state_constraints='soft'``: controls (u1, u2, u3, s1, s2), the L1-penalised state bounds.
    ``'hard'``: controls (u1, u2, u3), the state bounds as bounds on the decision states x_1..x_N; the
    cheaper problem, with the same optimum whenever the bounds can be met, since the L1 penalty is
    exact. ``solve_with_fallback`` of a hard solver falls back to its soft twin when the hard problem
    fails (infeasible) or the initial state is already outside the bounds. The measured trade-off:
    doc/controller.md, section 3.
    """

    terminal_smoothing = 1e-2   # [band widths] smoothing of the soft terminal L1 penalty

    def __init__(self, settings: ControllerSettings, params: ControlModelParams | None = None,
                 n_steps: int | None = None, backend: str | None = None, state_constraints: str | None = None,
                 warm_instance: bool = True, stage_steps=None):
        self.settings = settings
        self.params = params or ControlModelParams()
        self.h = float(settings.problem.step_s)
        # The stages (discretisation.StageGrid): the settings' grid over the horizon, uniform for an
        # explicit n_steps, or the lengths given. n counts the horizon's grid steps (data samples, the
        # result's rows), n_stages the NLP's stages; they differ on the graded grid only.
        if stage_steps is None:
            stage_steps = settings.problem.stage_steps if n_steps is None else (1,) * int(n_steps)
        self.grid = StageGrid(stage_steps, self.h)
        self.n = self.grid.n_steps
        self.n_stages = self.grid.n_stages
        self.backend = backend or settings.solver.nlp_backend
        if state_constraints is None:
            state_constraints = 'hard' if settings.solver.state_constraints == 'hard_first' else 'soft'
        if state_constraints not in ('hard', 'soft'):
            raise ValueError(f"state_constraints must be 'hard' or 'soft', got {state_constraints!r}")
        self.hard = state_constraints == 'hard'
        self.N_W = N_U if self.hard else N_U + 2     # controls per stage (slacks s1, s2 only when soft)
        # fatrop instances (each costs 0.6-0.8 s to construct; doc/controller.md, section 5): a soft
        # solver keeps two of the same NLP, a warm-started one with the short iteration limit
        # warm_max_iterations and a cold one with max_iterations, unless warm_instance is False (a hard
        # solver's soft twin: one, max_iterations); a hard solver keeps one, warm_max_iterations, warm
        # or cold: past it, the soft problem.
        self._instance = {'warm': 'fatrop_warm' if self.hard or warm_instance else 'fatrop',
                          'cold': 'fatrop_warm' if self.hard else 'fatrop'}
        self.simulator = Simulator(self.params, self.h)
        self.rating = generator_rating(settings)   # the variant's rating over engine speed (u3 bound), or None
        self.clutch = clutch_fan(settings)   # the fan on its viscous clutch in model (1) and the cost, or None
        self.cold = cold_running(settings)   # the engine's cold-running friction in the cost, or None
        self._build()
        self._solvers: dict[str, Any] = {}   # the instances in use, from this process's cache (instances)
        self.instances_rebuilt = 0   # fatrop instances dropped after a failed solve (rebuilt at their next use)
        self.instances_kept = 0      # failed fatrop solves that stopped at the iteration limit (instance kept)
        self.structure_changes = 0   # solves whose fixed variables or rows differed from the last (section 6)
        self._structure: bytes | None = None
        self._warm: dict[str, np.ndarray] | None = None
        self._warm_started = False      # did the last solve start from the stored (shifted) solution?
        self._soft_states: NlpSolver | None = None   # a hard solver's soft twin (its fallback)
        self._soft: NlpSolver | None = None          # an exact-terminal solver's soft-terminal twin
        self.hard_skipped = 0           # solves that went straight to the soft problem (section 6)
        self._hard_infeasible = False   # did the last soft plan leave the bounds after a failed hard attempt?

    # -- construction ---------------------------------------------------------------------------
    def _build(self):
        s, n = self.settings, self.n_stages
        # Decision states are scaled by the band widths (z = x / xs) so both are of order one.
        xs = self._xs = np.array([s.problem.coolant_max_degc - s.problem.coolant_min_degc,
                                  s.problem.soc_max - s.problem.soc_min])
        rho1 = s.problem.state_penalty * xs[0]          # per scaled unit of x1 slack
        rho2 = s.problem.state_penalty * xs[0]          # the same weight per band width for x2
        # One stage as a function per stage length, each mapped over its run of stages (its SX expansion in
        # C++ instead of a Python loop over the stages; doc/controller.md, section 2).
        lengths = sorted(set(self.grid.stage_s.tolist()))
        stages = {h: self._stage(h, rho1, rho2) for h in lengths}
        # Compiled (aux_controller.compiled): the stage and its derivatives as C, the NLP an MX graph
        # around the mapped external (not expanded); else the SX NLP, expanded (doc/controller.md 16).
        self.stage_function = stages[self.grid.stage_s[0]]   # the first stage's SX function (what a compiled
        #                                                      library is built and keyed from)
        self.compiled = False
        if s.solver.compiled_functions:
            external = {h: compiled(f) for h, f in stages.items()}
            if all(f is not None for f in external.values()):
                stages, self.compiled = external, True
        Sym = ca.MX if self.compiled else ca.SX
        x0 = Sym.sym('x0', N_X)
        V = Sym.sym('V', N_V, n)
        D = Sym.sym('D', n)
        B = Sym.sym('B', n)   # braking power in units of full generator input power (free_energy: braking)
        FL = Sym.sym('FL', n)   # the pump's speed floor per stage (problem.pump_floor)
        band = Sym.sym('band', 4)   # x1min, x1max, x2min, x2max (for the soft terminal penalty only)
        CF = Sym.sym('CF', 2, n) if self.clutch else None   # the clutch fan's ambient and engine speed per stage
        CR = Sym.sym('CR', 2, n) if self.cold else None   # cold running: ambient and warm rubbing friction per stage
        # 'lookahead': the charge's price at the horizon's end over the SOC correction's, per solve (lookahead.py)
        # 'threshold': the lowest end state the free energy after the horizon overflows, per solve (lookahead.py)
        soft = s.problem.terminal == 'soft'
        self.lookahead = soft and s.problem.terminal_soc_value in ('lookahead', 'threshold')
        self._price = Sym.sym('price') if soft and s.problem.terminal_soc_value == 'lookahead' else None
        self._threshold = Sym.sym('threshold') if soft and s.problem.terminal_soc_value == 'threshold' else None
        X = [Sym.sym(f'x_{k}', N_X) for k in range(n + 1)]
        W = [Sym.sym(f'w_{k}', self.N_W) for k in range(n)]
        Xm, Wm = ca.horzcat(*X), ca.horzcat(*W)
        runs, a = [], 0   # runs of equal stage lengths [a, b)
        stage_s = self.grid.stage_s
        for b in range(1, n + 1):
            if b == n or stage_s[b] != stage_s[a]:
                runs.append((a, b))
                a = b
        outs = [stages[stage_s[a]].map(b - a)(Xm[:, a:b], Wm[:, a:b], V[:, a:b], D[a:b].T, B[a:b].T, FL[a:b].T,
                                              Xm[:, a + 1:b + 1], *([CF[:, a:b]] if self.clutch else []),
                                              *([CR[:, a:b]] if self.cold else []))
                for a, b in runs]
        g_stages, j_stages, jp_stages = (ca.horzcat(*[o[i] for o in outs]) for i in range(3))
        # The initial state enters as the bounds of X[0] (lbx = ubx = x0), not as a constraint, so
        # fatrop's structure detection sees only gap-closing equalities between stages. Variables in
        # stage order (x0, w0, x1, w1, ..., xN), constraints stage by stage (the columns of g_stages).
        w = [v for k in range(n) for v in (X[k], W[k])]
        g = [ca.vec(g_stages)]
        self._g_kind = self._stage_kinds * n
        J_paper, J = ca.sum2(jp_stages), ca.sum2(j_stages)
        w.append(X[n])
        J += self._terminal(x0, X[n], band, g)
        self._w = ca.vertcat(*w)
        self._nw = self._w.numel()
        self._P = ca.vertcat(x0, ca.vec(V), D, band, B, FL, *([ca.vec(CF)] if self.clutch else []),
                             *([ca.vec(CR)] if self.cold else []), *([self._price] if self._price is not None else []),
                             *([self._threshold] if self._threshold is not None else []))
        self._nlp = {'x': self._w, 'p': self._P, 'f': J, 'g': ca.vertcat(*g)}
        self._paper_cost = ca.Function('J', [self._w, self._P], [J_paper])
        self._g_kind = np.array(self._g_kind)
        # Index maps into w.
        stride = N_X + self.N_W
        self._ix = np.array([[k * stride + i for i in range(N_X)] for k in range(n + 1)])
        self._iw = np.array([[k * stride + N_X + i for i in range(self.N_W)] for k in range(n)])

    def _stage(self, h: float, rho1: float, rho2: float) -> ca.Function:
        """
        One stage of length h as a function: its rows, its cost (weighted by h), its paper cost.
        (xk, wk, vk, dk, bk, fk, xn): states, controls, the stage's mean external variables, fuelled
        fraction, braking, pump floor; the next states. With a clutch fan also ck: its ambient and engine
        speed (problem.clutch_fan_inputs); with cold running rk: the ambient and the warm rubbing friction
        (problem.cold_running_inputs).
        """
        s, p = self.settings, self.params
        if self.clutch:
            F = step_function(p, h, stage_substeps(h), clutch=self.clutch)
        else:
            F = self.simulator.F if h == self.h else step_function(p, h, stage_substeps(h))
        xs = self._xs
        eps_reg = s.problem.electrical_regularisation
        xk, xn = ca.SX.sym('xk', N_X), ca.SX.sym('xn', N_X)
        wk, vk, dk, bk = ca.SX.sym('wk', self.N_W), ca.SX.sym('vk', N_V), ca.SX.sym('dk'), ca.SX.sym('bk')
        fk = ca.SX.sym('fk')
        ck = ca.SX.sym('ck', 2) if self.clutch else None
        rk = ca.SX.sym('rk', 2) if self.cold else None
        u = wk[:N_U]
        ve = vk   # the external variables the dynamics see
        if has_pump_floor(s) and p.c9 > 0:
            # The pump runs at max(u1, floor); u1 is the radiator flow (f1 keeps it), the bypass takes
            # the rest. The power above c10 u1^3 is a bus load: added to v4 of the SOC dynamics.
            pump = 0.5 * (u[0] + fk + ca.sqrt((u[0] - fk) ** 2 + PUMP_FLOOR_SMOOTHING ** 2))
            ve = ca.vertcat(vk[:V4], vk[V4] + p.c10 * (pump ** 3 - u[0] ** 3) / p.c9)
        gk = [xn - F(xk * xs, u, ve, *([ck] if self.clutch else [])) / xs]   # gap closing first (fatrop's convention)
        kinds = ['dyn'] * N_X
        # Without fuel, generation beyond the braking power is paid as well (smoothed max(u3 - b, 0)).
        beyond = 0.5 * (u[2] - bk + ca.sqrt((u[2] - bk) ** 2 + FREE_SMOOTHING ** 2))
        paid = dk * u[2] + ((1 - dk) * beyond if s.problem.free_energy == 'braking' else 0.0)
        if self.clutch:   # the clutch fan's engine power while fuel is injected (problem.clutch_fan_cost)
            paid += clutch_fan_cost(s, self.clutch, xk[0] * xs[0], ck, dk)
        if self.cold:   # the engine's cold-running friction while fuel is injected (problem.cold_running_cost)
            paid += cold_running_cost(s, self.cold, xk[0] * xs[0], rk, dk)
        jk = h * (paid + eps_reg * (psi_c(u[0], u[1], p) / p.c8 + 0.1 * u[2] ** 2))
        # The buffer's charge and discharge power limits (an electrical variant's C-rates), in 10 kW.
        self._buffer_rows = min(s.problem.buffer_charge_power_max_w, s.problem.buffer_discharge_power_max_w) < 1e6
        if self._buffer_rows:
            gk += [net_buffer_power(u[0], u[1], u[2], ve[V4], p) / p.c9 / BUFFER_ROW_SCALE_W]
            kinds += ['buf']
        if not self.hard:   # hard: the state bounds are bounds on X[1..N] (lbx/ubx), no rows here
            s1, s2 = wk[3], wk[4]
            gk += [xk[0] + s1, xk[0] - s1, xk[1] + s2, xk[1] - s2]
            kinds += ['x1_lo', 'x1_hi', 'x2_lo', 'x2_hi']
            jk += h * (rho1 * s1 + rho2 * s2)
        self._per_stage = len(kinds)
        self._stage_kinds = kinds
        return ca.Function('stage', [xk, wk, vk, dk, bk, fk, xn, *([ck] if self.clutch else []),
                                     *([rk] if self.cold else [])],
                           [ca.vertcat(*gk), jk, h * dk * u[2]])

    def _terminal(self, x0, xn, band, g: list):
        """
        The terminal condition (3) on the scaled final state xn: its cost term, or rows appended to g.
        'exact': xn at mid-band (rows); 'soft': the smoothed L1 penalty off mid-band for the coolant and, by
        ``terminal_soc_value``, for the charge too ('band_l1') or the charge's value ('recharge',
        ``soc_terminal_value``; 'lookahead': that value times the parameter ``_price``; 'threshold':
        ``soc_threshold_value`` at the parameter ``_threshold``). The whole-route problem
        (aux_controller.clairvoyant) overrides this.
        """
        s, xs = self.settings, self._xs
        if s.problem.terminal == 'exact':
            g.append(xn)
            self._g_kind += ['term'] * N_X
            return 0.0
        mid1, mid2 = (band[0] + band[1]) / 2, (band[2] + band[3]) / 2
        r1 = (xn[0] * xs[0] - mid1) / (band[1] - band[0])
        eps = self.terminal_smoothing
        coolant = s.problem.terminal_coolant_penalty * (ca.sqrt(r1 ** 2 + eps ** 2) - eps)
        if s.problem.terminal_soc_value in ('recharge', 'lookahead'):
            value = soc_terminal_value(xn[1] * xs[1] - mid2, self.params.c8, s.problem.terminal_surplus_credit,
                                       eps * (band[3] - band[2]))
            return coolant + (self._price * value if s.problem.terminal_soc_value == 'lookahead' else value)
        if s.problem.terminal_soc_value == 'threshold':
            return coolant + soc_threshold_value(xn[1] * xs[1], self._threshold, mid2, self.params.c8,
                                                 eps * (band[3] - band[2]))
        r2 = (xn[1] * xs[1] - mid2) / (band[3] - band[2])
        return coolant + s.problem.terminal_penalty * (ca.sqrt(r2 ** 2 + eps ** 2) - eps)

    def _solver(self, backend: str):
        if backend not in self._solvers or instances.retired(self._solvers[backend]):
            s = self.settings
            if backend in ('fatrop', 'fatrop_warm'):
                # Two instances of the same NLP: a warm-started attempt with a short iteration limit
                # (a shifted plan that is a poor start is cheaper to abandon than to finish) and the
                # cold one with the full limit.
                equality = [bool(k in ('init', 'dyn', 'term')) for k in self._g_kind]
                limit = self._iteration_limit(backend)
                opts = {'expand': not self.compiled, 'structure_detection': 'auto', 'equality': equality,
                        'print_time': False, 'debug': False,
                        'fatrop': {'print_level': 0, 'max_iter': limit, 'tol': s.solver.tolerance,
                                   'mu_init': s.solver.barrier_init if self.hard else s.solver.soft_barrier_init}}
            elif backend == 'ipopt':
                opts = {'expand': not self.compiled, 'print_time': False,
                        'ipopt': {'print_level': 0, 'max_iter': s.solver.max_iterations,
                                  'tol': min(s.solver.tolerance, 1e-6),
                                  'sb': 'yes', 'warm_start_init_point': 'yes', 'mu_init': 1e-2,
                                  'warm_start_bound_push': 1e-6, 'warm_start_mult_bound_push': 1e-6}}
            else:
                raise ValueError(f'unknown NLP backend {backend!r}')
            plugin = 'fatrop' if backend == 'fatrop_warm' else backend
            self._solvers[backend] = instances.nlpsol(self._formulation(), f'ocp_{backend}', plugin, self._nlp, opts)
        return self._solvers[backend]

    def _iteration_limit(self, instance: str) -> int:
        """The iteration limit of a fatrop instance: warm_max_iterations for 'fatrop_warm', else max_iterations."""
        s = self.settings.solver
        return s.warm_max_iterations if instance == 'fatrop_warm' else s.max_iterations

    def _keep_structure(self, lbx, ubx, lbg, ubg) -> None:
        """
        Retire the fatrop instances if this solve's fixed variables or equality rows differ from the last solve's.

        CasADi 3.8.2 rebuilds the fatrop solver inside an instance on such a change without passing it the
        options (doc/controller.md, section 6); a new instance gets them. U3_OPEN keeps the structure, so
        this is a safeguard: ``structure_changes`` counts the solves it acted on.
        """
        structure = b''.join(np.packbits(m).tobytes() for m in (lbx == ubx, np.isinf(lbx) & np.isinf(ubx),
                                                                lbg == ubg, np.isinf(lbg) & np.isinf(ubg)))
        if self._structure is not None and structure != self._structure:
            self.structure_changes += 1
            for name in [k for k in self._solvers if k.startswith('fatrop')]:
                instances.discard(self._solvers.pop(name))
        self._structure = structure

    def _formulation(self) -> str:
        """The key of this NLP in the process's instance cache: everything it is built from (instances)."""
        s = self.settings
        return instances.formulation_key(type(self).__module__, type(self).__qualname__, s.problem, s.solver,
                                         self.params, self.n, self.h, self.hard, self.compiled,
                                         self.stage_function.serialize(), self._nw, self._P.numel(),
                                         self._g_kind.tobytes())

    # -- bounds and guesses ---------------------------------------------------------------------
    def _bounds(self, bounds: StateBounds, x0: np.ndarray, u3_max=None, backoff_k=None, past_end=None):
        """
        Bounds of a solve: lbx, ubx, lbg, ubg.

        ``backoff_k``: (up, down) per stage end 0..N, the upper and the lower coolant bound tightened by
        this much there [K] (the graded grid's excursion within its stages; None: 0). ``past_end``: per
        stage end 0..N, True past the route's end, where the state bounds are widened by
        ``PAST_END_WIDENING`` band widths each way (finite: the NLP's structure stays that of every solve).
        """
        s, n = self.settings, self.n_stages
        band = bounds.x1_max - bounds.x1_min
        up, down = (np.zeros(n + 1),) * 2 if backoff_k is None else (np.minimum(b, 0.45 * band) for b in backoff_k)
        lbx = np.full(self._nw, -np.inf)
        ubx = np.full(self._nw, np.inf)
        lbx[self._ix[0]] = ubx[self._ix[0]] = x0 / self._xs
        lbx[self._iw[:, 0]], ubx[self._iw[:, 0]] = s.problem.pump_min, 1.0
        fan_max = 1.0 if s.problem.fan_commanded else s.problem.fan_min   # a fan on its clutch: u2 held
        lbx[self._iw[:, 1]], ubx[self._iw[:, 1]] = s.problem.fan_min, fan_max
        lbx[self._iw[:, 2]] = 0.0
        ubx[self._iw[:, 2]] = np.maximum(s.problem.generator_command_max if u3_max is None else u3_max, U3_OPEN)
        # The state bounds per stage end 0..N (widened past the route's end).
        lo1, hi1, lo2, hi2 = (np.full(n + 1, b) for b in (bounds.x1_min, bounds.x1_max, bounds.x2_min, bounds.x2_max))
        if past_end is not None:
            for lo, hi in ((lo1, hi1), (lo2, hi2)):
                span = PAST_END_WIDENING * (hi[0] - lo[0])
                lo[past_end] -= span
                hi[past_end] += span
        xs = self._xs
        if self.hard:
            lbx[self._ix[1:, 0]] = (lo1[1:] + down[1:]) / xs[0]
            ubx[self._ix[1:, 0]] = (hi1[1:] - up[1:]) / xs[0]
            lbx[self._ix[1:, 1]], ubx[self._ix[1:, 1]] = lo2[1:] / xs[1], hi2[1:] / xs[1]
        else:
            lbx[self._iw[:, 3:].ravel()] = 0.0
        kinds = self._g_kind
        lbg = np.zeros(len(kinds))
        ubg = np.zeros(len(kinds))
        if not self.hard:   # the soft rows of stage k bound x_k
            lbg[kinds == 'x1_lo'], ubg[kinds == 'x1_lo'] = (lo1[:n] + down[:n]) / xs[0], np.inf
            lbg[kinds == 'x1_hi'], ubg[kinds == 'x1_hi'] = -np.inf, (hi1[:n] - up[:n]) / xs[0]
            lbg[kinds == 'x2_lo'], ubg[kinds == 'x2_lo'] = lo2[:n] / xs[1], np.inf
            lbg[kinds == 'x2_hi'], ubg[kinds == 'x2_hi'] = -np.inf, hi2[:n] / xs[1]
        lbg[kinds == 'buf'] = -s.problem.buffer_discharge_power_max_w / BUFFER_ROW_SCALE_W
        ubg[kinds == 'buf'] = s.problem.buffer_charge_power_max_w / BUFFER_ROW_SCALE_W
        if np.any(kinds == 'term'):
            lbg[kinds == 'term'] = ubg[kinds == 'term'] = bounds.x_mid / xs
        return lbx, ubx, lbg, ubg

    def _braking_units(self, data: ExternalSeries) -> np.ndarray:
        """
        The predicted braking power in u3 units (generator output whose engine input it covers).
        Unknown braking (None): free whenever delta = 0, the paper's cost.
        """
        if data.braking_w is None:
            return np.full(len(data), 1e3)
        p = self.settings.problem
        return np.minimum(data.braking_w * p.generator_efficiency / p.generator_max_power_w, 1e3)

    def initial_guess(self, x0, data: ExternalSeries, bounds: StateBounds, u: np.ndarray | None = None) -> np.ndarray:
        """
        A rollout of model (1) under ``u`` on the grid of step_s, packed as the solver's initial guess.
        By default under a simple feedback rule that keeps the states near mid-band (pump and fan
        proportional to the temperature above mid-band, generator holding the state of charge), so a
        cold start begins inside the bounds where that is possible. On a graded grid the stages take
        the states at their ends and the inputs' mean (``StageGrid.to_stages``).
        """
        n = self.n
        if u is None:
            x, u = feedback_rollout(self.simulator.F, self.params, self.settings, x0, data.window(0, n), bounds)
        else:
            x = self.simulator.rollout(x0, u, data.v[:n])
        return self.pack(x, u, bounds)

    def pack(self, x: np.ndarray, u: np.ndarray, bounds: StateBounds) -> np.ndarray:
        """States and inputs on the grid of step_s (n + 1 and n rows), packed as the NLP's variables."""
        x, u = self.grid.to_stages(x, u)
        w = np.zeros(self._nw)
        w[self._ix.ravel()] = (x / self._xs).ravel()
        w[self._iw[:, :N_U].ravel()] = u.ravel()
        if self.hard:
            return w
        xk = x[:self.n_stages]
        w[self._iw[:, 3]] = (np.maximum(np.maximum(bounds.x1_min - xk[:, 0], xk[:, 0] - bounds.x1_max), 0.0)
                             / self._xs[0] + 1e-4)
        w[self._iw[:, 4]] = (np.maximum(np.maximum(bounds.x2_min - xk[:, 1], xk[:, 1] - bounds.x2_max), 0.0)
                             / self._xs[1] + 1e-4)
        return w

    def unpack_stages(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States at the stage ends and inputs per stage (n_stages + 1 and n_stages rows)."""
        return w[self._ix] * self._xs, w[self._iw[:, :N_U]]

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States and inputs on the grid of step_s (``StageGrid.to_grid``: inputs held over a stage)."""
        return self.grid.to_grid(*self.unpack_stages(w))

    def shift_warm_start(self, n_shift: int) -> None:
        """
        Shift the stored solution by n_shift grid steps (receding horizon).

        The old plan's end is stretched over the new one's last 2 n_shift steps (``StageGrid.shifted``). A stage
        end takes the states interpolated at its time on the old plan, a stage the inputs (and multipliers) of the
        old stage that holds at its start.
        """
        if self._soft_states is not None:
            self._soft_states.shift_warm_start(n_shift)
        if self._warm is None or n_shift <= 0:
            return
        n = self.n_stages
        w = self._warm['w']
        xs, ws = w[self._ix], w[self._iw]
        pos, idx_w, idx_x = self.grid.shifted(n_shift)
        new = np.zeros_like(w)
        new[self._ix.ravel()] = np.column_stack([np.interp(pos, np.arange(n + 1), xs[:, i])
                                                 for i in range(N_X)]).ravel()
        new[self._iw.ravel()] = ws[idx_w].ravel()
        # Multipliers: per-stage blocks in g, same shift.
        lam_g = self._warm['lam_g']
        per_stage = self._per_stage
        head, tail = 0, len(lam_g) - n * per_stage
        blocks = lam_g[head:head + n * per_stage].reshape(n, per_stage)[idx_w]
        lam_g_new = np.concatenate([lam_g[:head], blocks.ravel(), lam_g[len(lam_g) - tail:]])
        lam_x = self._warm['lam_x']
        lam_x_new = np.zeros_like(lam_x)
        lam_x_new[self._ix.ravel()] = lam_x[self._ix][idx_x].ravel()
        lam_x_new[self._iw.ravel()] = lam_x[self._iw][idx_w].ravel()
        self._warm = {'w': new, 'lam_g': lam_g_new, 'lam_x': lam_x_new}

    def warm_state(self) -> tuple:
        """What a solve carries into the next one (warm start, infeasibility flag), this solver's and its twins'."""
        return (self._warm, self._hard_infeasible,
                {name: twin.warm_state() for name, twin in (('soft_states', self._soft_states), ('soft', self._soft))
                 if twin is not None})

    def restore_warm_state(self, state: tuple) -> None:
        """Back to a ``warm_state()`` (a twin built since then is reset)."""
        self._warm, self._hard_infeasible, twins = state
        for name, twin in (('soft_states', self._soft_states), ('soft', self._soft)):
            if twin is not None:
                if name in twins:
                    twin.restore_warm_state(twins[name])
                else:
                    twin.reset()

    def reset(self) -> None:
        """Forget the warm start and the hard problem's infeasibility, this solver's and its twins'."""
        self._warm = None
        self._hard_infeasible = False
        for twin in (self._soft_states, self._soft):
            if twin is not None:
                twin.reset()

    # -- solving --------------------------------------------------------------------------------
    def solve(self, x0, data: ExternalSeries, backend: str | None = None, guess: np.ndarray | None = None) -> OcpResult:
        """
        Solve from x0 over ``data`` (N samples, padded if fewer); never raises on a solver failure.
        With 'lookahead' ('threshold') the samples past N (up to terminal_lookahead_s) set the charge's terminal
        price (threshold); fewer than that: from what there is (``extra['lookahead_short_s']``, the seconds missing).
        """
        bounds = state_bounds(self.settings, data.ambient_degc)
        price = threshold = None
        if self.lookahead:
            p = self.settings.problem
            held = min(max(len(data) - self.n, 0), p.lookahead_steps)
            tail = data.window(self.n, held) if held > 0 else data.window(0, 0)
            if self._price is not None:
                price = lookahead_price(self.settings, self.params, self.rating, tail, bounds.x2_min, bounds.x2_max)
            else:
                threshold = overflow_threshold(self.settings, self.params, self.rating, tail, bounds.x2_min,
                                               bounds.x2_max)
        if len(data) < self.n:
            data = data.window(0, self.n)
        data = data.window(0, self.n) if len(data) > self.n else data
        x0 = np.asarray(x0, dtype=float)
        backend = backend or self.backend
        # On the stages: the mean external variables, the fuelled fraction, the least generator bound
        # and the mean pump floor of each (StageGrid); the same per-step values on the uniform grid.
        grid, stage = self.grid, self.grid.average(data)
        u3_max = grid.least(generator_command_max(self.settings, self.rating, data.engine_speed_rad_per_s, self.n))
        floor = grid.mean(pump_floor(self.settings, data.v[:self.n, 0]))
        # A stage end's coolant bounds backed off by the excursions above and below the straight line that
        # the heat of the stages on either side of it can drive (StageGrid.excursion): the bounds then hold
        # every second, not at the stage ends only (doc/controller.md 17). None on the uniform grid.
        backoff = None
        if not grid.uniform:
            sides = [np.concatenate([[0.0], e * self.params.c1, [0.0]]) for e in grid.excursion(data.v[:self.n, 0])]
            backoff = [np.maximum(e[:-1], e[1:]) for e in sides]
        # Past the route's end (data.end_step) the states are left free in effect: the mission is over there,
        # and bounds held over a padded tail (engine heat 0, fuel injected) cannot be met (doc/controller.md 6).
        past_end = None if data.end_step is None else self.grid.nodes > data.end_step
        lbx, ubx, lbg, ubg = self._bounds(bounds, x0, u3_max, backoff, past_end)
        pvals = np.concatenate([x0, stage.v.T.ravel(order='F'), stage.delta,
                                [bounds.x1_min, bounds.x1_max, bounds.x2_min, bounds.x2_max],
                                self._braking_units(stage), floor])
        if self.clutch:
            pvals = np.concatenate([pvals, grid.mean(clutch_fan_inputs(data, self.n)).ravel()])
        if self.cold:
            pvals = np.concatenate([pvals, grid.mean(cold_running_inputs(data, self.n, self.cold)).ravel()])
        if price is not None:
            pvals = np.concatenate([pvals, [price]])
        if threshold is not None:
            pvals = np.concatenate([pvals, [threshold]])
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
        if backend == 'fatrop' and self.settings.solver.warm_max_iterations < self.settings.solver.max_iterations:
            instance = self._instance['warm' if self._warm_started else 'cold']
        if instance.startswith('fatrop'):
            self._keep_structure(lbx, ubx, lbg, ubg)
        # Built (after a failure: again) before the clock starts: construction is no solve time (section 6).
        try:
            solver, build_error = self._solver(instance), None
        except Exception as exc:  # noqa: BLE001 - a failed construction is a failed solve, not a crash
            solver, build_error = None, exc
        t0 = time.perf_counter()
        try:
            if build_error is not None:
                raise build_error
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
        ran_out = (instance.startswith('fatrop') and bool(np.all(np.isfinite(w)))
                   and iterations > self._iteration_limit(instance))
        if not np.all(np.isfinite(w)):
            success = False
            w = args['x0']
        if not success and ran_out:
            # Stopped at its iteration limit (fatrop counts limit + 1), not in a failed restoration: the instance
            # stays; its next solves are those of a new one (measured: doc/controller.md, section 6).
            self.instances_kept += 1
        elif not success and instance.startswith('fatrop'):
            # Any other failed fatrop instance is not used again: its next solves could spend minutes in the
            # restoration phase (measured: doc/controller.md, section 6). A new one is built at its next use.
            instances.discard(self._solvers.pop(instance, None))   # for every solver that shares it
            self.instances_rebuilt += 1
        x, u = self.unpack(w)
        if success:
            self._warm = {'w': w, 'lam_g': lam_g, 'lam_x': lam_x}
        ev = evaluate(x, u, data, bounds, self.h)
        if data.end_step is not None and data.end_step < self.n:   # violations count up to the route's end
            e = data.end_step
            ev.update({k: v for k, v in evaluate(x[:e + 1], u[:e], data.window(0, e), bounds, self.h).items()
                       if k in ('violation_s', 'max_violation')})
        extra = {} if grid.uniform else {'stage_s': grid.stage_s.copy()}
        if price is not None:
            extra['terminal_price'] = price
        if threshold is not None:
            extra['terminal_threshold_soc'] = threshold
        if self.lookahead and held < self.settings.problem.lookahead_steps:
            extra['lookahead_short_s'] = (self.settings.problem.lookahead_steps - held) * self.h
        return OcpResult(solver=solver_name, status=status, success=success, iterations=iterations,
                         solve_time_s=elapsed, step_s=self.h, x=x, u=u, cost_s=ev['cost_s'], objective=objective,
                         violation_s=ev['violation_s'], max_violation=ev['max_violation'],
                         terminal_residual=ev['terminal_residual'], extra=extra)

    def prepare(self) -> None:
        """Construct the solvers now (construction is not part of any solve time)."""
        if self.backend == 'fatrop' and self.settings.solver.warm_max_iterations < self.settings.solver.max_iterations:
            for instance in set(self._instance.values()):
                self._solver(instance)
        else:
            self._solver(self.backend)
        if self.hard:
            self._soft_state_solver().prepare()
        elif self.settings.problem.terminal == 'exact':
            self._soft_terminal_solver()._solver(self.backend)

    def _soft_state_solver(self) -> 'NlpSolver':
        if self._soft_states is None:
            self._soft_states = NlpSolver(self.settings, self.params, None, self.backend, state_constraints='soft',
                                          warm_instance=False, stage_steps=self.grid.steps)
        return self._soft_states

    def _soft_terminal_solver(self) -> 'NlpSolver':
        if self._soft is None:   # the last resort: soft terminal condition and soft state bounds
            self._soft = NlpSolver(self.settings.replace(terminal='soft'), self.params, None, self.backend,
                                   state_constraints='soft', stage_steps=self.grid.steps)
        return self._soft

    def leaves_bounds(self, result: OcpResult, data: ExternalSeries, bounds: StateBounds) -> bool:
        """
        Does a soft plan leave the bounds where the soft problem bounds it?

        Its rows bound the stage starts, not the horizon's last state: the samples of the last stage (on the
        graded grid several, between a bounded start and a free end) do not count, nor those past the route's end.
        """
        k = int(self.grid.nodes[-2]) + 1
        if data.end_step is not None:
            k = min(k, data.end_step)
        return evaluate(result.x[:k + 1], result.u[:k], data.window(0, k), bounds, self.h)['violation_s'] > 0.0

    def adopt(self, result: OcpResult, bounds: StateBounds) -> None:
        """
        Take another formulation's solution as the warm start.
        Primal only: fatrop does not use multiplier guesses (measured: the same iterates with the
        multipliers zeroed).
        """
        ng = len(self._g_kind)
        self._warm = {'w': self.pack(result.x, result.u, bounds), 'lam_g': np.zeros(ng), 'lam_x': np.zeros(self._nw)}

    def solve_with_fallback(self, x0, data: ExternalSeries) -> OcpResult:
        """
        Solve with the fallback chain of doc/controller.md, section 6.
        A hard solver: the hard problem first, unless x0 is already outside the bounds or the last soft
        plan left them; when it fails (infeasible, or not converged), the soft one (below); each then
        warm-starts from the other's solution. A soft solver: fatrop first; on failure IPOPT on the same
        NLP; with an exact terminal condition that still fails (e.g. mid-band unreachable), the same
        problem with the soft terminal condition. The result names the solver that produced it and
        carries the total wall time of all attempts.
        """
        if not self.hard:
            return self._soft_chain(x0, data)
        x0 = np.asarray(x0, dtype=float)
        bounds = state_bounds(self.settings, data.ambient_degc)
        soft = self._soft_state_solver()
        attempts = []
        inside = bounds.x1_min <= x0[0] <= bounds.x1_max and bounds.x2_min <= x0[1] <= bounds.x2_max
        if inside and self._hard_infeasible:
            self.hard_skipped += 1
        elif inside:
            result = self.solve(x0, data)
            if result.success:
                soft.adopt(result, bounds)
                return result
            attempts.append(result)
        result = soft._soft_chain(x0, data)
        result.solver += ' (soft state bounds)'
        if result.success:
            self.adopt(result, bounds)
            # A soft plan that leaves the bounds says the hard problem has no solution from here: the next
            # solves go straight to the soft problem until a soft plan stays inside (section 6).
            self._hard_infeasible = soft.leaves_bounds(result, data, bounds)
        else:
            self._warm = None
            self._hard_infeasible = False
        return _after_attempts(result, attempts)

    def _soft_chain(self, x0, data: ExternalSeries) -> OcpResult:
        attempts = []
        result = self.solve(x0, data)
        if not result.success and self._warm_started:
            # A shifted plan can be a poor start for the interior-point iteration (measured:
            # doc/controller.md, section 5): retry cold before changing solver.
            attempts.append(result)
            self._warm = None
            result = self.solve(x0, data)
            result.solver += ' (cold start)'
        if not result.success and self.backend != 'ipopt':
            attempts.append(result)
            result = self.solve(x0, data, backend='ipopt')
        if not result.success and self.settings.problem.terminal == 'exact':
            attempts.append(result)
            result = self._soft_terminal_solver().solve(x0, data)
            result.solver += ' (soft terminal)'
            if result.success:
                self._warm = None
        return _after_attempts(result, attempts)


def _after_attempts(result: OcpResult, attempts: list[OcpResult]) -> OcpResult:
    """
    The result of the last attempt, carrying the failed attempts before it and their wall time.
    The failed attempts go ahead of any the result already carries.
    """
    if attempts:
        result.extra['attempts'] = ([(a.solver, a.status, a.solve_time_s) for a in attempts]
                                    + result.extra.get('attempts', []))
        result.solve_time_s += sum(a.solve_time_s for a in attempts)
    return result
