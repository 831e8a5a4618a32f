"""
Cooling-system truth model (the paper's section 3, Figure 7 and Table 2), built with CasADi.

``CoolingModel`` compiles the equations of one parameter set (``config/plant_<variant>.yaml``):
water pump, coolant circuit with the thermostat and its bypass, engine metal and jacket, retarder
with derating, radiator by effectiveness-NTU (cross-flow, both fluids unmixed), air path with ram
air, charge-air cooler and fan with its viscous clutch. State (``STATE_NAMES``): four temperatures
[degC], thermostat opening and clutch engagement [-], then four accumulated energies [J]
(``ENERGY_NAMES``), so the energy balance is kept by the same integrator. The inputs are held over a
step; CasADi's fixed-step Runge-Kutta integrator ('rk') integrates it, ``mapaccum`` a whole route.
The components, what is neglected and why: doc/plant.md.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from aux_plant.plant_params import PlantParams

STATE_NAMES = ('coolant_temp_degc', 'engine_metal_temp_degc', 'retarder_temp_degc', 'radiator_temp_degc',
               'thermostat_opening', 'clutch_engagement')
ENERGY_NAMES = ('heat_in_j', 'heat_rejected_j', 'pump_drive_energy_j', 'fan_drive_energy_j')
INPUT_NAMES = ('speed_mps', 'engine_speed_rad_per_s', 'engine_heat_w', 'retarder_heat_w', 'charge_air_heat_w',
               'ambient_temp_degc', 'pump_command', 'fan_command', 'commanded')
OUTPUT_NAMES = ('coolant_flow_kg_per_s', 'radiator_coolant_flow_kg_per_s', 'air_flow_kg_per_s',
                'radiator_heat_w', 'heat_to_coolant_w', 'pump_speed', 'fan_speed', 'pump_power_w',
                'fan_power_w', 'radiator_air_in_temp_degc', 'radiator_ua_w_per_k', 'radiator_effectiveness',
                'retarder_heat_accepted_w', 'engine_coolant_rise_k', 'coolant_flow_floor_kg_per_s',
                'retarder_derating', 'retarder_oil_derating', 'service_brake_power_w', 'engine_inlet_temp_degc')
N_STATE, N_ENERGY, N_INPUT = len(STATE_NAMES), len(ENERGY_NAMES), len(INPUT_NAMES)
FALLBACK_MIN_PUMP_FRACTION = 0.15  # [-] least pump speed share in the electric fallback (estimate)
FLOOR_RISE_MARGIN_K = 0.2         # [K] the pump's control aims this far below the rise limit
RISE_BISECTION_STEPS = 16         # [-] bisection steps of the pump's rise control (flow to 1e-4 of its range)
ENGINE_RUNNING_RAD_PER_S = 10.0    # [rad/s] below this the engine is taken as stopped (no flow floor)
IDX = {name: i for i, name in enumerate(STATE_NAMES + ENERGY_NAMES)}
IN = {name: i for i, name in enumerate(INPUT_NAMES)}
OUT = {name: i for i, name in enumerate(OUTPUT_NAMES)}


def crossflow_unmixed_effectiveness(ntu, cr):
    """eps-NTU, cross-flow, both fluids unmixed (doc/plant.md); floats, arrays or CasADi."""
    if isinstance(ntu, (ca.SX, ca.MX, ca.DM)) or isinstance(cr, (ca.SX, ca.MX, ca.DM)):
        return 1.0 - ca.exp(ntu ** 0.22 / cr * ca.expm1(-cr * ntu ** 0.78))
    ntu = np.asarray(ntu, dtype=float)
    cr = np.asarray(cr, dtype=float)
    return 1.0 - np.exp(ntu ** 0.22 / cr * np.expm1(-cr * ntu ** 0.78))


def radiator_heat_w(params: PlantParams, coolant_temp_degc, radiator_flow_kg_per_s, air_flow_kg_per_s,
                    ambient_temp_degc, charge_air_heat_w) -> np.ndarray:
    """
    Heat [W] the radiator passes to the air, from its own effectiveness-NTU model (numpy).

    For the conservation check (aux_plant.plant.cooling_energy_balance): evaluated from the parameter
    file and the plant's flows and temperatures, not from the compiled equations. The air reaches the
    radiator warmed by the charge-air cooler in front of it.
    """
    v = params.values
    cp_c, cp_a = v['coolant.specific_heat_j_per_kg_k'], v['air.specific_heat_j_per_kg_k']
    m_air = np.asarray(air_flow_kg_per_s, dtype=float)
    m_rad = np.maximum(np.asarray(radiator_flow_kg_per_s, dtype=float), 1e-6)
    t_air_in = np.asarray(ambient_temp_degc, dtype=float) + np.asarray(charge_air_heat_w, dtype=float) / (m_air * cp_a)
    ua_air = v['radiator.air_side_ua_design_w_per_k'] * (m_air / v['radiator.air_flow_design_kg_per_s']) ** \
        v['radiator.air_side_flow_exponent']
    ua_cool = v['radiator.coolant_side_ua_design_w_per_k'] * \
        (m_rad / v['radiator.coolant_flow_design_kg_per_s']) ** v['radiator.coolant_side_flow_exponent']
    ua = 1.0 / (1.0 / ua_air + 1.0 / ua_cool)
    c_min = np.minimum(m_air * cp_a, m_rad * cp_c)
    c_max = np.maximum(m_air * cp_a, m_rad * cp_c)
    eps = crossflow_unmixed_effectiveness(ua / c_min, c_min / c_max)
    return eps * c_min * (np.asarray(coolant_temp_degc, dtype=float) - t_air_in)


def heat_capacities_j_per_k(params: PlantParams) -> np.ndarray:
    """Heat capacities [J/K] of the four thermal control volumes in STATE_NAMES order."""
    v = params.values
    cp = v['coolant.specific_heat_j_per_kg_k']
    return np.array([v['engine.coolant_mass_kg'] * cp,
                     v['engine.metal_heat_capacity_j_per_k'],
                     v['retarder.heat_capacity_j_per_k'],
                     v['radiator.coolant_mass_kg'] * cp + v['radiator.metal_heat_capacity_j_per_k']])


class CoolingModel:
    """
    The cooling-system equations of one parameter set, compiled into CasADi functions.

    ``rhs(x, u)`` and ``outputs(x, u)`` take the state (STATE_NAMES + ENERGY_NAMES) and the input
    vector (INPUT_NAMES); ``step(x, u, dt_s)`` integrates over one step with the input held.
    """

    def __init__(self, params: PlantParams):
        self.params = params
        self.variant = params.variant
        self.pump = params.pump()
        self.fan = params.fan()
        self.clutch = params.clutch()
        self.capacities_j_per_k = heat_capacities_j_per_k(params)
        self.max_substep_s = params['integration.max_substep_s']
        self.floor_protection = self.variant == 'electric' and bool(params['electric_drive.pump_floor_protection'])
        self.valve_protection = self.floor_protection and bool(params['electric_drive.valve_rise_protection'])
        x = ca.SX.sym('x', N_STATE + N_ENERGY)
        u = ca.SX.sym('u', N_INPUT)
        dxdt, outputs = self._equations(x, u)
        self._x, self._u, self._dxdt = x, u, dxdt
        self.rhs = ca.Function('cooling_rhs', [x, u], [dxdt])
        self.outputs = ca.Function('cooling_outputs', [x, u], [outputs])
        self._integrators: dict[int, ca.Function] = {}
        self._step_outputs: dict[int, ca.Function] = {}
        self._step_buffers: dict[int, tuple] = {}   # n -> (evaluate, x, u, dt, x_end, outputs, buffer)
        self._accumulators: dict[tuple[int, int], tuple[ca.Function, ca.Function]] = {}

    # ----------------------------------------------------------------------------------------
    def _equations(self, x, u):
        v = self.params.values
        pump, fan, clutch = self.pump, self.fan, self.clutch
        cp_c = v['coolant.specific_heat_j_per_kg_k']
        rho_c = v['coolant.density_kg_per_m3']
        cp_a = v['air.specific_heat_j_per_kg_k']
        rho_a = v['air.density_kg_per_m3']
        t_c, t_m, t_r, t_rad, s, e = (x[i] for i in range(N_STATE))
        speed, n_eng, q_eng, q_ret, q_cac, t_amb, u1, u2, commanded = (u[i] for i in range(N_INPUT))
        n_eng = ca.fmax(n_eng, 0.0)

        # Machine speeds: crankshaft-driven reference, or the commanded normalised speeds.
        pump_speed_mech = ca.fmin(n_eng * pump.drive_ratio, pump.max_speed_rad_per_s)
        fan_speed_mech = ca.fmin(n_eng * fan.drive_ratio * clutch.speed_ratio(e), fan.max_speed_rad_per_s)
        if self.variant == 'electric':
            # Fallback without a command: crankshaft-equivalent pump speed throttled by a virtual
            # thermostat (the opening state s follows the thermostat curve), fan as the viscous
            # clutch would run it. u1 asks for a radiator flow; the pump runs at least at its floor.
            throttle = ca.fmin(ca.fmax(s, FALLBACK_MIN_PUMP_FRACTION), 1.0)
            radiator_speed = ca.if_else(commanded > 0.5, u1 * pump.max_speed_rad_per_s, pump_speed_mech * throttle)
            fan_speed = (ca.if_else(commanded > 0.5, u2 * fan.max_speed_rad_per_s, fan_speed_mech)
                         if v['fan.electric'] else fan_speed_mech)   # fan.electric false: the viscous fan kept
        else:
            radiator_speed, fan_speed = pump_speed_mech, fan_speed_mech

        # Coolant circuit: thermostat splits radiator path and bypass (parallel quadratic resistances);
        # in the electric variant a commanded valve sends the flow u1 asks for to the radiator and the
        # rest of the pump's flow (the floor) through the bypass (doc/plant.md, "Coolant floor").
        floor = self._flow_floor_kg_per_s(n_eng)
        if v['thermostat.locked_open']:
            r_total = v['engine.flow_resistance_pa_s2_per_m6'] + v['retarder.flow_resistance_pa_s2_per_m6'] + \
                v['radiator.coolant_flow_resistance_pa_s2_per_m6'] + v['thermostat.open_flow_resistance_pa_s2_per_m6']
            m_full = rho_c * pump.operating_flow_m3_per_s(pump.max_speed_rad_per_s, r_total)
            m_asked = m_full * radiator_speed / pump.max_speed_rad_per_s
            m_floor = ca.fmax(m_asked, floor)
            m_floor = self._flow_for_rise_kg_per_s(m_asked, m_floor, ca.fmax(m_floor, m_full), t_c, t_rad, t_r, t_m)
            speed_floor = pump.max_speed_rad_per_s * m_floor / m_full if self.floor_protection else 0.0
            pump_speed = ca.fmin(ca.fmax(radiator_speed, speed_floor), pump.max_speed_rad_per_s)
            m_cool = rho_c * pump.operating_flow_m3_per_s(pump_speed, r_total)
            m_rad = m_cool * radiator_speed / ca.fmax(pump_speed, 1e-9)
            if self.valve_protection:
                m_rad = self._radiator_flow_for_rise_kg_per_s(m_cool, m_rad, t_c, t_rad, t_r, t_m)
        else:
            pump_speed = radiator_speed
            m_cool, m_rad = self._thermostat_split(pump_speed, s)

        # Air path: ram pressure + fan head curve against the path resistance.
        dp_ram = v['air_path.ram_pressure_recovery'] * 0.5 * rho_a * speed ** 2
        q_d = fan.design_flow_m3_per_s
        fan_droop = float(fan.pressure_rise_pa(fan.design_speed_rad_per_s, 0.0)
                          - fan.pressure_rise_pa(fan.design_speed_rad_per_s, q_d)) / q_d ** 2
        dp_fan0 = fan.pressure_rise_pa(fan_speed, 0.0)
        q_air = ca.sqrt(ca.fmax(dp_ram + dp_fan0, 0.0) / (v['air_path.flow_resistance_pa_s2_per_m6'] + fan_droop))
        m_air = ca.fmax(rho_a * q_air, v['air_path.min_air_flow_kg_per_s'])
        t_air_in = t_amb + q_cac / (m_air * cp_a)

        # Radiator: effectiveness-NTU, cross-flow, both unmixed.
        ua_air = v['radiator.air_side_ua_design_w_per_k'] * (m_air / v['radiator.air_flow_design_kg_per_s']) ** \
            v['radiator.air_side_flow_exponent']
        m_rad_pos = ca.fmax(m_rad, 1e-6)
        ua_cool = v['radiator.coolant_side_ua_design_w_per_k'] * \
            (m_rad_pos / v['radiator.coolant_flow_design_kg_per_s']) ** v['radiator.coolant_side_flow_exponent']
        ua = 1.0 / (1.0 / ua_air + 1.0 / ua_cool)
        c_air, c_cool = m_air * cp_a, m_rad_pos * cp_c
        c_min, c_max = ca.fmin(c_air, c_cool), ca.fmax(c_air, c_cool)
        ntu = ua / c_min
        eps = crossflow_unmixed_effectiveness(ntu, c_min / c_max)
        q_rad = eps * c_min * (t_c - t_air_in)

        # Retarder derating: its control reduces braking (and so heat) as the coolant nears its limit
        # or its oil gets too hot; the rest of the braking is the service brakes'.
        derate_span = v['retarder.derate_zero_degc'] - v['retarder.derate_start_degc']
        coolant_derate = ca.fmin(ca.fmax((v['retarder.derate_zero_degc'] - t_c) / derate_span, 0.0), 1.0)
        oil_derate = self._oil_derate(t_r)
        derate = ca.fmin(coolant_derate, oil_derate)
        q_ret_request = q_ret
        q_ret = q_ret * derate

        # Control-volume energy balances.
        cap = self.capacities_j_per_k
        q_retarder, q_metal, t_in = self._series_exchangers(m_cool, m_rad, t_c, t_rad, t_r, t_m)
        q_return = m_rad * cp_c * (t_rad - t_c)   # radiator return mixed with the bypass flow
        rise = q_metal / (ca.fmax(m_cool, 1e-6) * cp_c)
        d_tc = (q_metal + q_retarder + q_return) / cap[0]
        d_tm = (q_eng - q_metal) / cap[1]
        d_tr = (q_ret - q_retarder) / cap[2]
        d_trad = (m_rad * cp_c * (t_c - t_rad) - q_rad) / cap[3]
        span = v['thermostat.full_open_degc'] - v['thermostat.opening_start_degc']
        target = ca.fmin(ca.fmax((t_c - v['thermostat.opening_start_degc']) / span, 0.0), 1.0)
        d_s = (target - s) / v['thermostat.time_constant_s']
        d_e = clutch.engagement_rate(e, t_c)

        # Drive powers: mechanical from the engine (fan through the clutch), electric from the bus.
        pump_shaft = pump.shaft_power_w(pump_speed)
        fan_shaft = fan.shaft_power_w(fan_speed)
        if self.variant == 'electric':
            eta = v['electric_drive.motor_efficiency']
            pump_drive = pump_shaft / eta
            fan_drive = fan_shaft / eta if v['fan.electric'] else clutch.input_power_w(fan_shaft, e)
        else:
            pump_drive = pump_shaft
            fan_drive = clutch.input_power_w(fan_shaft, e)

        dxdt = ca.vertcat(d_tc, d_tm, d_tr, d_trad, d_s, d_e, q_eng + q_ret, q_rad, pump_drive, fan_drive)
        outputs = ca.vertcat(m_cool, m_rad, m_air, q_rad, q_metal + q_retarder, pump_speed / pump.max_speed_rad_per_s,
                             fan_speed / fan.max_speed_rad_per_s, pump_drive, fan_drive, t_air_in, ua, eps, q_ret,
                             rise, floor, 1.0 - derate, 1.0 - oil_derate, q_ret_request - q_ret, t_in)
        return dxdt, outputs

    def _flow_floor_kg_per_s(self, n_eng):
        """Least coolant flow with the engine running [kg/s] (0 with the engine stopped)."""
        return ca.if_else(n_eng > ENGINE_RUNNING_RAD_PER_S, self.params['engine.min_coolant_flow_kg_per_s'], 0.0)

    def _flow_for_rise_kg_per_s(self, m_asked, m_low, m_high, t_c, t_rad, t_r, t_m):
        """
        Least pump flow [kg/s] in [m_low, m_high] that holds the jacket's rise within the limit.
        Less a margin, with m_asked of it through the radiator: bisection on the rise, which falls as
        the flow grows (m_high when even that is not enough).
        """
        v = self.params.values
        target = v['engine.max_coolant_rise_k'] - FLOOR_RISE_MARGIN_K
        cp = v['coolant.specific_heat_j_per_kg_k']
        lo, hi = m_low, m_high
        for _ in range(RISE_BISECTION_STEPS):
            mid = 0.5 * (lo + hi)
            _, q_metal, _ = self._series_exchangers(mid, ca.fmin(m_asked, mid), t_c, t_rad, t_r, t_m)
            ok = q_metal / (ca.fmax(mid, 1e-6) * cp) <= target
            lo, hi = ca.if_else(ok, lo, mid), ca.if_else(ok, mid, hi)
        _, q_low, _ = self._series_exchangers(m_low, ca.fmin(m_asked, m_low), t_c, t_rad, t_r, t_m)
        return ca.if_else(q_low / (ca.fmax(m_low, 1e-6) * cp) <= target, m_low, hi)

    def _radiator_flow_for_rise_kg_per_s(self, m_cool, m_rad, t_c, t_rad, t_r, t_m):
        """
        The radiator flow [kg/s] the valve passes of the m_rad asked for, at the pump flow m_cool.
        All of it unless the rise would pass the limit (less the margin) even so, as with the pump at full speed
        and a radiator much colder than the coolant; then the largest share that holds it (the rest through the
        bypass). At one pump flow the rise is linear in the radiator flow (the inlet mixes the radiator
        return with the bypass), so two evaluations give it exactly; none when even no radiator flow holds it.
        """
        v = self.params.values
        target = v['engine.max_coolant_rise_k'] - FLOOR_RISE_MARGIN_K
        c_flow = ca.fmax(m_cool, 1e-6) * v['coolant.specific_heat_j_per_kg_k']
        _, q0, _ = self._series_exchangers(m_cool, 0.0, t_c, t_rad, t_r, t_m)
        _, q1, _ = self._series_exchangers(m_cool, m_rad, t_c, t_rad, t_r, t_m)
        rise0, rise1 = q0 / c_flow, q1 / c_flow
        held = m_rad * ca.fmin(ca.fmax((target - rise0) / ca.fmax(rise1 - rise0, 1e-12), 0.0), 1.0)
        return ca.if_else(rise1 <= target, m_rad, held)

    def _thermostat_split(self, pump_speed, s):
        """Pump flow and its radiator part with the wax thermostat (parallel quadratic resistances)."""
        v = self.params.values
        leak = v['thermostat.leak_opening']
        s_eff = ca.fmin(ca.fmax(s, 0.0), 1.0)
        open_rad = leak + (1.0 - leak) * s_eff
        open_bp = leak + (1.0 - leak) * (1.0 - s_eff)
        r_rad = v['radiator.coolant_flow_resistance_pa_s2_per_m6'] + \
            v['thermostat.open_flow_resistance_pa_s2_per_m6'] / open_rad ** 2
        r_bp = v['thermostat.bypass_flow_resistance_pa_s2_per_m6'] / open_bp ** 2
        g_rad, g_bp = 1.0 / ca.sqrt(r_rad), 1.0 / ca.sqrt(r_bp)
        r_total = (v['engine.flow_resistance_pa_s2_per_m6'] + v['retarder.flow_resistance_pa_s2_per_m6']
                   + 1.0 / (g_rad + g_bp) ** 2)
        m_cool = v['coolant.density_kg_per_m3'] * self.pump.operating_flow_m3_per_s(pump_speed, r_total)
        return m_cool, m_cool * g_rad / (g_rad + g_bp)

    def _oil_derate(self, t_r):
        """Share of the requested retarder braking its control allows at oil temperature t_r [-]."""
        v = self.params.values
        t0, t1 = v['retarder.oil_derate_start_degc'], v['retarder.oil_derate_floor_degc']
        t2, floor = v['retarder.oil_cutoff_degc'], v['retarder.oil_derate_floor']
        to_floor = 1.0 - (1.0 - floor) * ca.fmin(ca.fmax((t_r - t0) / (t1 - t0), 0.0), 1.0)
        to_zero = floor * ca.fmin(ca.fmax((t2 - t_r) / (t2 - t1), 0.0), 1.0)
        return ca.if_else(t_r < t1, to_floor, to_zero)

    def _series_exchangers(self, m_cool, m_rad, t_c, t_rad, t_r, t_m):
        """
        Heat [W] into the coolant from the retarder's oil-water exchanger and the engine jacket.
        In series on the pump flow (retarder first); each an exchanger against a wall (or oil volume)
        at one temperature, effectiveness 1 - exp(-UA / (m cp)), so each is limited by the coolant's
        capacity rate. Also returns the engine-circuit inlet temperature [degC].
        """
        v = self.params.values
        c_flow = ca.fmax(m_cool, 1e-6) * v['coolant.specific_heat_j_per_kg_k']
        t_in = t_c + m_rad / ca.fmax(m_cool, 1e-6) * (t_rad - t_c)   # radiator return mixed with the bypass
        q_retarder = -ca.expm1(-v['retarder.to_coolant_ua_w_per_k'] / c_flow) * c_flow * (t_r - t_in)
        t_jacket_in = t_in + q_retarder / c_flow
        q_metal = -ca.expm1(-v['engine.metal_to_coolant_ua_w_per_k'] / c_flow) * c_flow * (t_m - t_jacket_in)
        return q_retarder, q_metal, t_in

    # ----------------------------------------------------------------------------------------
    def integrator(self, n_substeps: int) -> ca.Function:
        """F(x, u, dt) -> x after dt with u held: CasADi's 'rk' with n_substeps finite elements."""
        if n_substeps not in self._integrators:
            dt = ca.SX.sym('dt')
            dae = {'x': self._x, 'p': ca.vertcat(self._u, dt), 'ode': dt * self._dxdt}
            raw = ca.integrator('cooling_rk', 'rk', dae, 0.0, 1.0, {'number_of_finite_elements': int(n_substeps)})
            xs, us, dts = ca.MX.sym('x', N_STATE + N_ENERGY), ca.MX.sym('u', N_INPUT), ca.MX.sym('dt')
            xf = raw(x0=xs, p=ca.vertcat(us, dts))['xf']
            self._integrators[n_substeps] = ca.Function('cooling_step', [xs, us, dts], [xf])
        return self._integrators[n_substeps]

    def substeps(self, dt_s: float) -> int:
        return max(1, int(math.ceil(dt_s / self.max_substep_s - 1e-9)))

    def step(self, x: np.ndarray, u: np.ndarray, dt_s: float) -> np.ndarray:
        """Integrate one step of dt_s [s] with the inputs held."""
        n = self.substeps(dt_s)
        # A long step is split into chunks of at most 8 sub-steps to keep the compiled set small.
        chunks = max(1, int(math.ceil(n / 8)))
        f = self.integrator(int(math.ceil(n / chunks)))
        xk = x
        for _ in range(chunks):
            xk = f(xk, u, dt_s / chunks)
        return np.asarray(xk, dtype=float).ravel()

    def step_with_outputs(self, x: np.ndarray, u: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """
        ``step`` and the algebraic outputs at the end of the step.
        One CasADi call when the step needs at most 8 sub-steps, on arrays the model holds: one
        model is not for steps in several threads at once.
        """
        n = self.substeps(dt_s)
        if n > 8:
            x_new = self.step(x, u, dt_s)
            return x_new, np.asarray(self.outputs(x_new, u), dtype=float).ravel()
        if n not in self._step_buffers:
            self._step_buffers[n] = self._step_buffer(n)
        evaluate, xa, ua, dta, xf, out, _ = self._step_buffers[n]
        xa[:] = x
        ua[:] = u
        dta[0] = dt_s
        evaluate()     # the same compiled function as step_outputs(n), called on preallocated arrays
        return xf.copy(), out.copy()

    def step_outputs(self, n: int) -> ca.Function:
        """F(x, u, dt) -> (x after dt with u held, outputs there): n sub-steps of the 'rk' integrator."""
        if n not in self._step_outputs:
            f = self.integrator(n)
            xs, us, dts = ca.MX.sym('x', N_STATE + N_ENERGY), ca.MX.sym('u', N_INPUT), ca.MX.sym('dt')
            xf = f(xs, us, dts)
            self._step_outputs[n] = ca.Function('cooling_step_outputs', [xs, us, dts], [xf, self.outputs(xf, us)])
        return self._step_outputs[n]

    def _step_buffer(self, n: int) -> tuple:
        """step_outputs(n) bound to its own argument and result arrays (CasADi's Function.buffer)."""
        buf, evaluate = self.step_outputs(n).buffer()
        arrays = (np.zeros(N_STATE + N_ENERGY), np.zeros(N_INPUT), np.zeros(1), np.zeros(N_STATE + N_ENERGY),
                  np.zeros(len(OUTPUT_NAMES)))
        for i, a in enumerate(arrays[:3]):
            buf.set_arg(i, memoryview(a))
        for i, a in enumerate(arrays[3:]):
            buf.set_res(i, memoryview(a))
        return (evaluate, *arrays, buf)   # buf: kept alive with the arrays it points to

    def simulate(self, x0: np.ndarray, inputs: np.ndarray, dt_s: float):
        """
        Whole-route run with piecewise-constant inputs [n, N_INPUT] on a uniform step.

        Returns (states [n+1, N_STATE+N_ENERGY] at the step boundaries, outputs [n, ...] at the
        start of each step, outputs_end [n, ...] at the end of each step).
        """
        inputs = np.asarray(inputs, dtype=float)
        n = inputs.shape[0]
        key = (self.substeps(dt_s), n)
        if key not in self._accumulators:
            f = self.integrator(key[0])
            xs, us = ca.MX.sym('x', N_STATE + N_ENERGY), ca.MX.sym('u', N_INPUT + 1)
            step = ca.Function('s', [xs, us], [f(xs, us[:N_INPUT], us[N_INPUT])])
            self._accumulators[key] = (step.mapaccum('cooling_route', n), self.outputs.map(n))
        acc, out_map = self._accumulators[key]
        u_aug = np.hstack([inputs, np.full((n, 1), float(dt_s))])
        xs = np.asarray(acc(np.asarray(x0, dtype=float), u_aug.T), dtype=float).T
        states = np.vstack([np.asarray(x0, dtype=float)[None, :], xs])
        outputs = np.asarray(out_map(states[:-1].T, inputs.T), dtype=float).T
        outputs_end = np.asarray(out_map(states[1:].T, inputs.T), dtype=float).T
        return states, outputs, outputs_end

    def initial_state(self, coolant_temp_degc: float, ambient_temp_degc: float) -> np.ndarray:
        """
        A consistent start for a coolant temperature.
        Metal, retarder and radiator at the coolant temperature; thermostat and clutch at their steady
        positions for it; accumulated energies zero.
        """
        v = self.params.values
        span = v['thermostat.full_open_degc'] - v['thermostat.opening_start_degc']
        s = min(max((coolant_temp_degc - v['thermostat.opening_start_degc']) / span, 0.0), 1.0)
        e = float(self.clutch.target_engagement(coolant_temp_degc))
        t = coolant_temp_degc
        return np.array([t, t, t, t, s, e, 0.0, 0.0, 0.0, 0.0])

    def stored_heat_j(self, states: np.ndarray) -> np.ndarray:
        """Sensible heat [J] of the four control volumes relative to 0 degC, per state row."""
        states = np.atleast_2d(states)
        return states[:, :4] @ self.capacities_j_per_k
