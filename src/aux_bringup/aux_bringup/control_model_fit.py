"""
Identify c1..c11 of the paper's control-design model (1) from runs of the plant (section 4.1).

Data: the electric plant on several traces and ambient temperatures, pump, fan and generator excited
by random piecewise-constant commands (``ExcitationController``, with a supervisor keeping coolant and
buffer in the band the controller will use). Fit: two ``scipy.optimize.least_squares`` problems within
``BOUNDS``: c1..c6 by output error on x1 (model (1) simulated with CasADi, exact Jacobian), c7..c11
by equation error on the state-of-charge rate. Quality: NRMSE = RMSE / (max - min) of the plant's x1
on validation runs not used in the fit. The data, the method and the shipped fit's figures:
doc/plant.md.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from aux_bringup.closed_loop import RoadData, simulate
from aux_common.interfaces import Command, ControllerStatus, PlantSnapshot
from aux_common.signals import VehicleTrace
from aux_controller import model as cm
from aux_plant.plant import Plant
from aux_plant.plant_params import load_plant_params, PlantParams

F1_NAMES = ('c1', 'c2', 'c3', 'c4', 'c5', 'c6')
F2_NAMES = ('c7', 'c8', 'c9', 'c10', 'c11')
# Physical ranges: c1 inverse heat capacity (50 kJ/K .. 5 MJ/K); c2 full conductance over heat
# capacity (0 .. 1 /s); c3 ram air per m/s in fan-speed equivalents (0 .. 0.5 s/m); c4, c5 the
# air-side and coolant-side resistances relative to the full conductance (0 .. 20); c6 air heating
# per W of charge-air heat per air-flow unit (0 .. 1/(1 kg/s x 1000 J/(kg K))); c7 buffer loss
# (0 .. 1000 s); c8..c11 powers over buffer capacity (0 .. 1 /s, c9 in 1/J).
BOUNDS = {'c1': (2e-7, 2e-5), 'c2': (1e-5, 1.0), 'c3': (0.0, 0.5), 'c4': (0.0, 20.0), 'c5': (0.0, 20.0),
          'c6': (0.0, 1e-3), 'c7': (0.0, 1000.0), 'c8': (0.0, 1.0), 'c9': (0.0, 1e-3), 'c10': (0.0, 1.0),
          'c11': (0.0, 1.0)}
U1_MIN, U2_MIN = 0.02, 0.05  # excitation floors: u1 down to the controller's pump_min (u2 + c3 v3 > 0 at standstill)


@dataclasses.dataclass
class FitRun:
    """One plant run used for fitting or validation."""

    name: str
    ambient_temp_degc: float
    dt_s: float
    x1_k: np.ndarray          # plant x1 at the end of each sample
    x1_initial_k: float
    u: np.ndarray             # [n, 3] u1, u2, u3 held over each sample (actual normalised speeds)
    v: np.ndarray             # [n, 4] v1..v4
    soc: np.ndarray           # plant soc at the end of each sample
    soc_initial: float
    generator_overridden: np.ndarray


class ExcitationController:
    """
    A random piecewise-constant (u1, u2, u3) with the band supervisor of ``command_at``.
    A Controller in the loop's sense: it commands the electric plant and makes no solves.
    """

    name = 'excitation'
    drive_variant = 'electric'
    uses_prediction = False

    def __init__(self, seed: int, hold_range_s=(30.0, 240.0)):
        self.seed, self.hold_range_s = seed, hold_range_s
        self.solve_times_s: list[float] = []
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        self._until, self._u = -1.0, (0.5, 0.5, 0.5)
        self._status = ControllerStatus(controller=self.name)

    def update(self, t_s: float, state: PlantSnapshot, prediction=None) -> ControllerStatus:
        return self._status

    def status(self) -> ControllerStatus:
        return self._status

    def plan_ahead(self, t_s: float, n: int) -> list[tuple[float, float, float]]:
        return []

    def command_at(self, t_s: float, state: PlantSnapshot) -> Command:
        if t_s >= self._until:
            self._until = t_s + float(self._rng.uniform(*self.hold_range_s))
            # Squared uniform draws: low speeds more often (the radiator is sized for the worst case,
            # so uniform draws would overcool and leave the band to the supervisor).
            r1, r2 = self._rng.uniform(0.0, 1.0, 2) ** 2
            self._u = (U1_MIN + (1.0 - U1_MIN) * float(r1), U2_MIN + (1.0 - U2_MIN) * float(r2),
                       float(self._rng.uniform(0.0, 0.35)))  # generator: about the bus load on average
        u1, u2, u3 = self._u
        # Smooth supervisor: pump and fan speeds blended towards their floors between 80 and 70 C and
        # towards at least 0.8 between 92 and 100 C; the generator held back near the buffer's limits.
        t = state.coolant_temp_degc
        cold = min(max((80.0 - t) / 10.0, 0.0), 1.0)
        hot = min(max((t - 92.0) / 8.0, 0.0), 1.0)
        u1 = (1 - cold) * u1 + cold * U1_MIN
        u2 = (1 - cold) * u2 + cold * U2_MIN
        u1, u2 = max(u1, hot * 0.8), max(u2, hot * 0.8)
        if state.soc > 0.9:
            u3 = min(u3, 0.1)
        elif state.soc < 0.1:
            u3 = max(u3, 0.9)
        return Command(u1, u2, u3, self.name)


def radiator_share_and_floor_power(r: dict) -> tuple[np.ndarray, np.ndarray]:
    """
    Model (1)'s u1 from a plant run, and the pump power above what u1 alone would take [W].
    u1 is the radiator flow as a share of the full pump flow: the pump speed times the radiator's
    part of the flow (the electric plant bypasses what its pump floor adds). The pump power above
    u1's own (affinity law, ~ speed cubed) is a bus load outside the c10 u1^3 term.
    """
    speed = np.asarray(r['pump_speed'], dtype=float)
    flow = np.asarray(r['coolant_flow_kg_per_s'], dtype=float)
    share = np.divide(np.asarray(r['radiator_coolant_flow_kg_per_s'], dtype=float), flow,
                      out=np.ones_like(flow), where=flow > 1e-9)
    u1 = speed * np.clip(share, 0.0, 1.0)
    extra = np.asarray(r['pump_power_w'], dtype=float) * (1.0 - np.clip(share, 0.0, 1.0) ** 3)
    return u1, extra


def record_run(trace: VehicleTrace, params: PlantParams, seed: int, ambient_temp_degc: float,
               coolant_temp_degc: float = 85.0) -> FitRun:
    """Run the electric plant with excitation on a trace at an ambient temperature."""
    if params.variant != 'electric':
        raise ValueError('the control model is fitted to the electric variant (commanded pump and fan)')
    trace = dataclasses.replace(trace, ambient_temp_degc=np.full(len(trace), float(ambient_temp_degc)))
    run = simulate(RoadData.from_trace(trace), Plant(params), ExcitationController(seed), trace.dt_s,
                   x0=(coolant_temp_degc, 0.5))
    r = run['outputs']
    gen_max = params['generator.max_power_w']
    u1, pump_extra_w = radiator_share_and_floor_power(r)
    u = np.column_stack([u1, r['fan_speed'], r['generator_power_w'] / gen_max])
    v = np.column_stack([r['heat_input_w'], np.asarray(trace.charge_air_heat_w, float),
                         np.asarray(trace.speed_mps, float), r['electrical_load_w'] + pump_extra_w])
    return FitRun(name=f'{trace.route_name}@{ambient_temp_degc:g}C', ambient_temp_degc=ambient_temp_degc,
                  dt_s=trace.dt_s, x1_k=r['x1_k'], x1_initial_k=coolant_temp_degc - ambient_temp_degc, u=u, v=v,
                  soc=r['soc'], soc_initial=0.5, generator_overridden=r['generator_overridden'])


class X1Simulator:
    """Model (1)'s x1 over a run as a CasADi function of c1..c6, with its Jacobian."""

    def __init__(self, n: int, dt_s: float, substeps: int = 2):
        x = ca.SX.sym('x1')
        c = ca.SX.sym('c', 6)
        w = ca.SX.sym('w', 5)   # u1, u2, v1, v2, v3
        ode = cm.f1(x, w[0], w[1], w[2], w[3], w[4], _SymbolicConstants(c))
        dae = {'x': x, 'p': ca.vertcat(c, w), 'ode': ode}
        step = ca.integrator('x1_rk', 'rk', dae, 0.0, dt_s, {'number_of_finite_elements': substeps})
        xs, cs, ws = ca.MX.sym('x'), ca.MX.sym('c', 6), ca.MX.sym('w', 5)
        f = ca.Function('f', [xs, ca.vertcat(cs, ws)], [step(x0=xs, p=ca.vertcat(cs, ws))['xf']])
        acc = f.mapaccum('x1_run', n)
        x0 = ca.MX.sym('x0')
        cc = ca.MX.sym('cc', 6)
        W = ca.MX.sym('W', 5, n)
        traj = acc(x0, ca.vertcat(ca.repmat(cc, 1, n), W))
        self.traj = ca.Function('traj', [x0, cc, W], [traj.T])
        self.jac = ca.Function('x1_jacobian', [x0, cc, W], [ca.jacobian(traj.T, cc)])


class _SymbolicConstants:
    """c1..c6 as attributes for control_model.f1, from a CasADi vector."""

    def __init__(self, c):
        for i in range(6):
            setattr(self, f'c{i + 1}', c[i])


def _inputs_f1(run: FitRun) -> np.ndarray:
    return np.column_stack([run.u[:, 0], run.u[:, 1], run.v[:, 0], run.v[:, 1], run.v[:, 2]]).T


def simulate_x1(run: FitRun, params: cm.ControlModelParams, sims: dict | None = None) -> np.ndarray:
    """Model (1)'s x1 at the end of each sample of a run."""
    sim = _simulator(len(run.x1_k), run.dt_s, sims)
    c = np.array(params.as_list()[:6])
    return np.asarray(sim.traj(run.x1_initial_k, c, _inputs_f1(run)), dtype=float).ravel()


def simulate_x2(run: FitRun, params: cm.ControlModelParams) -> np.ndarray:
    rate = cm.f2(run.u[:, 0], run.u[:, 1], run.u[:, 2], run.v[:, 3], params)
    return run.soc_initial + np.cumsum(rate * run.dt_s)


def _simulator(n, dt, sims):
    key = (n, dt)
    if sims is None:
        return X1Simulator(n, dt)
    if key not in sims:
        sims[key] = X1Simulator(n, dt)
    return sims[key]


def nrmse(reference: np.ndarray, model: np.ndarray) -> float:
    """RMSE over the range (max - min) of the reference."""
    reference, model = np.asarray(reference, float), np.asarray(model, float)
    span = float(np.max(reference) - np.min(reference))
    return float(np.sqrt(np.mean((model - reference) ** 2)) / max(span, 1e-12))


def fit_constants(runs: Sequence[FitRun], initial: cm.ControlModelParams | None = None,
                  max_nfev: int = 200) -> tuple[cm.ControlModelParams, dict]:
    """Least-squares fit of c1..c11 to the runs; returns the constants and fit figures."""
    initial = initial or cm.ControlModelParams()
    sims: dict = {}
    c0 = np.array([getattr(initial, n) for n in F1_NAMES])
    scale = np.maximum(c0, 1e-9)
    lo = np.array([BOUNDS[n][0] for n in F1_NAMES]) / scale
    hi = np.array([BOUNDS[n][1] for n in F1_NAMES]) / scale
    theta0 = np.clip(np.ones(6), lo + 1e-9, hi - 1e-9)
    data = [(run, _simulator(len(run.x1_k), run.dt_s, sims), _inputs_f1(run)) for run in runs]
    weights = [1.0 / math.sqrt(len(run.x1_k)) for run in runs]   # each run counts equally

    def residuals(theta):
        c = theta * scale
        return np.concatenate([w * (np.asarray(sim.traj(run.x1_initial_k, c, W), float).ravel() - run.x1_k)
                               for (run, sim, W), w in zip(data, weights)])

    def jacobian(theta):
        c = theta * scale
        return np.vstack([w * np.asarray(sim.jac(run.x1_initial_k, c, W), float) * scale
                          for (run, sim, W), w in zip(data, weights)])

    res1 = least_squares(residuals, theta0, jac=jacobian, bounds=(lo, hi), x_scale='jac', max_nfev=max_nfev)
    c_f1 = res1.x * scale

    # f2: equation error on the soc rate.
    rows = []
    for run in runs:
        soc_prev = np.concatenate([[run.soc_initial], run.soc[:-1]])
        rate = (run.soc - soc_prev) / run.dt_s
        keep = ~run.generator_overridden
        rows.append((run.u[keep], run.v[keep, 3], rate[keep]))
    u_all = np.vstack([r[0] for r in rows])
    v4_all = np.concatenate([r[1] for r in rows])
    rate_all = np.concatenate([r[2] for r in rows])
    d0 = np.array([getattr(initial, n) for n in F2_NAMES])
    scale2 = np.maximum(d0, 1e-12)
    lo2 = np.array([BOUNDS[n][0] for n in F2_NAMES]) / scale2
    hi2 = np.array([BOUNDS[n][1] for n in F2_NAMES]) / scale2
    rate_scale = max(float(np.std(rate_all)), 1e-12)

    def res2(theta):
        p = _with(initial, c_f1, theta * scale2)
        return (cm.f2(u_all[:, 0], u_all[:, 1], u_all[:, 2], v4_all, p) - rate_all) / rate_scale

    res_2 = least_squares(res2, np.clip(np.ones(5), lo2 + 1e-9, hi2 - 1e-9), bounds=(lo2, hi2), x_scale='jac',
                          max_nfev=max_nfev)
    fitted = _with(initial, c_f1, res_2.x * scale2)
    figures = {
        'runs': [run.name for run in runs],
        'samples': int(sum(len(run.x1_k) for run in runs)),
        'x1': {run.name: run_figures(run, fitted, sims) for run in runs},
        'f1_cost': float(res1.cost), 'f1_status': res1.message, 'f2_status': res_2.message,
        'soc_rate_rmse_per_s': float(np.sqrt(np.mean((res2(res_2.x) * rate_scale) ** 2))),
    }
    return fitted, figures


def _with(initial, c_f1, c_f2) -> cm.ControlModelParams:
    values = dict(zip(F1_NAMES, (float(c) for c in c_f1)))
    values.update(zip(F2_NAMES, (float(c) for c in c_f2)))
    return dataclasses.replace(initial, **values)


def run_figures(run: FitRun, params: cm.ControlModelParams, sims: dict | None = None) -> dict:
    x1 = simulate_x1(run, params, sims)
    x2 = simulate_x2(run, params)
    err = x1 - run.x1_k
    return {'nrmse_x1': nrmse(run.x1_k, x1), 'rmse_x1_k': float(np.sqrt(np.mean(err ** 2))),
            'max_abs_error_x1_k': float(np.max(np.abs(err))),
            'x1_range_k': [float(run.x1_k.min()), float(run.x1_k.max())],
            'rmse_soc': float(np.sqrt(np.mean((x2 - run.soc) ** 2)))}


def plot_validation(run: FitRun, params: cm.ControlModelParams, path, title: str = '') -> None:
    """Figure-11-style plot: plant coolant temperature (thin) vs model (1) (thick), soc, inputs."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    x1 = simulate_x1(run, params)
    x2 = simulate_x2(run, params)
    t = (np.arange(len(run.x1_k)) + 1) * run.dt_s
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    amb = run.ambient_temp_degc
    axes[0].plot(t, run.x1_k + amb, 'k-', lw=0.8, label='plant (truth model)')
    axes[0].plot(t, x1 + amb, 'b-', lw=2.0, label='control-design model (1)')
    axes[0].set_ylabel('coolant temperature [degC]')
    axes[0].legend(loc='best')
    axes[0].set_title(title or f'{run.name}: NRMSE x1 = {100 * nrmse(run.x1_k, x1):.1f} %')
    axes[1].plot(t, run.soc, 'k-', lw=0.8, label='plant')
    axes[1].plot(t, x2, 'b-', lw=2.0, label='model (1)')
    axes[1].set_ylabel('state of charge [-]')
    axes[1].legend(loc='best')
    axes[2].plot(t, run.u[:, 0], label='u1 pump')
    axes[2].plot(t, run.u[:, 1], label='u2 fan')
    axes[2].plot(t, run.v[:, 0] / 200e3, 'k:', label='v1 / 200 kW')
    axes[2].set_ylabel('[-]')
    axes[2].set_xlabel('time [s]')
    axes[2].legend(loc='best')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# The default data set: the bundled routes through the vehicle simulation (route, ambient [degC],
# longest duration [s]) and synthetic motorway profiles (seed, ambient, duration). The validation
# route, Sodertalje-Norrkoping (the paper's Figure 15 route), is not used in the fit.
FIT_ROUTES = (('koblenz_trier', 20.0, 10800.0), ('sodertalje_gothenburg', 10.0, 8000.0),
              ('vecto_long_haul', 35.0, 6000.0))
FIT_SYNTHETIC = ((11, 25.0, 3600.0), (13, 30.0, 3600.0))
VALIDATION_ROUTES = (('sodertalje_norrkoping', 25.0, 6000.0),)
VALIDATION_SYNTHETIC = ((21, 28.0, 3600.0),)


def route_trace(name: str, ambient_temp_degc: float, max_duration_s: float) -> VehicleTrace:
    """A bundled route through the vehicle simulation, cut to max_duration_s."""
    from aux_truck.routes import load_route
    from aux_truck.simulation import simulate_route
    trace = simulate_route(load_route(name), ambient_temp_degc=ambient_temp_degc)
    n = min(len(trace), int(max_duration_s / trace.dt_s))
    return trace.slice(0, n)


def default_runs(params: PlantParams | None = None, fit_routes=FIT_ROUTES, fit_synthetic=FIT_SYNTHETIC,
                 validation_routes=VALIDATION_ROUTES, validation_synthetic=VALIDATION_SYNTHETIC):
    """(fit runs, validation runs): routes and synthetic profiles, excitation seeded per run."""
    from aux_truck.synthetic import hilly_profile
    params = params or load_plant_params('electric')

    def runs(routes, synthetic, seed0):
        out = [record_run(route_trace(name, amb, dur), params, seed=seed0 + i, ambient_temp_degc=amb)
               for i, (name, amb, dur) in enumerate(routes)]
        out += [record_run(hilly_profile(seed, dur, amb), params, seed=100 + seed, ambient_temp_degc=amb)
                for seed, amb, dur in synthetic]
        return out

    return runs(fit_routes, fit_synthetic, 200), runs(validation_routes, validation_synthetic, 300)
