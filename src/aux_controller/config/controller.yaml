# Controller settings (aux_controller.settings: problem, solver options, supervision, by their flat
# names); the node declares every one as a parameter with these defaults (ranges and units:
# `ros2 run aux_controller controller --help`; the supervision settings change at run time with
# `ros2 param set`, the others are read-only). The node's own parameters: controller_node.yaml.
#   ros2 run aux_controller controller --ros-args --params-file <this file> Sources: doc/sources.md; the measured trade-offs behind
# each choice: doc/controller.md.
controller:
  ros__parameters:
    solver: nlp                 # nlp (direct multiple shooting) | pmp (the paper's lambda2 iteration)
    nlp_backend: fatrop         # fatrop (IPOPT is the fallback) | ipopt
    horizon_s: 600.0            # [s] prediction horizon tp (paper: 600 s)
    control_horizon_s: 100.0    # [s] control horizon tc (paper: 100 s)
    step_s: 1.0                 # [s] optimisation grid step
    grid: graded                # graded (step_s over grid_fine_s, then growing; doc/controller.md 17) | uniform; pmp: uniform
    grid_fine_s: 200.0          # [s] graded: the fine part (at least control_horizon_s)
    grid_max_step_s: 10.0       # [s] graded: the longest stage
    grid_growth: 2.0            # [-] graded: each coarse stage this many times the one before
    coolant_min_degc: 70.0      # [degC] paper Fig. 14
    coolant_max_degc: 95.0      # [degC] top of the normal band (doc/sources.md)
    soc_min: 0.2                # [-] estimate
    soc_max: 0.9                # [-] estimate
    pump_min: 0.02              # [-] estimate: u1 is the radiator flow; the plant's pump holds its own floor (bypass)
    fan_min: 0.1                # [-] estimate
    pump_floor_min: 0.281       # [-] the plant's flow floor 2.2 kg/s over its full pump flow 7.83 kg/s (doc/controller.md)
    pump_rise_heat_w: 2.76e+5   # [W] 7.83 kg/s x 3.6 kJ/(kg K) x 9.8 K: the pump's speed floor v1 / it (doc/controller.md)
    coolant_margin_k: 1.0       # [K] plan this far inside the coolant limits (fitted, doc/controller.md)
    soc_margin: 0.04            # [-] the same for the state of charge (fitted on koblenz_trier, 48 V; doc/controller.md 13)
    terminal: soft              # soft (L1 penalty, meets (3) whenever it can be met) | exact (paper (3))
    state_constraints: hard_first  # hard_first (soft when infeasible or x0 outside) | soft (doc/controller.md)
    time_budget_s: 1.0          # [s] per solve; later -> rule-based fallback
    prediction_max_age_s: 25.0  # [s] above twice the predictor's 10 s period: one lost prediction is bridged
    max_iterations: 1000        # cold solves; a hot day's soft problem needed 340 (doc/controller.md, section 5)
    solver_tolerance: 1.0e-4    # [-] fatrop's KKT tolerance; 1e-6 stalls (measured, doc/controller.md)
    guard_band_k: 0.5           # [K] g: pump and fan blend to full / least cooling from 2 g to g off a limit
    guard_release_per_s: 0.1    # [1/s] release rate of an engaged guard blend (chosen on koblenz_trier)
    guard_slew_zone_k: 3.0      # [K] pump and fan rate-limited this close to a limit (0: off; chosen)
    guard_slew_per_s: 0.1       # [1/s] (chosen on koblenz_trier)
    resolve_coolant_error_k: 1.5  # [K] re-solve before tc this far off the plan (measured, doc/controller.md)
    resolve_soc_error: 0.02     # [-] the same for the state of charge
    solve_ahead_s: 0.0          # [s] start the next scheduled solve this long before it is due, from the plan's state (0: off; doc/controller.md 7)
    barrier_init: 1.0e-3        # [-] fatrop's mu_init (measured, doc/controller.md)
    soft_barrier_init: 0.1      # [-] the same for the soft problem (measured, doc/controller.md 5)
    warm_max_iterations: 60     # warm fatrop and hard-problem solves; past it: cold, then soft (measured)
    compiled_functions: false   # stage functions as compiled C: slower with fatrop here (measured, doc/controller.md 16)
    state_penalty: 100.0        # [1/(K s)] L1 weight of state-bound violations
    terminal_penalty: 70.0      # [s per band width] (terminal: soft only; fitted, doc/controller.md)
    terminal_coolant_penalty: 70.0  # [s per band width] its coolant part; a variant scales it by generator power only (doc/controller.md 11)
    terminal_soc_value: lookahead  # chosen by the rule of doc/controller.md 11 (2026-12-17); band_l1: the charge in terminal_penalty's L1 | recharge: at the SOC correction's price | lookahead: that price scaled by the free energy after the horizon | threshold: that price below the lowest end state it overflows (doc/controller.md 4)
    terminal_surplus_credit: 1.0  # [-] recharge: a surplus's credit over a shortfall's price (1: linear; doc/controller.md 4)
    terminal_lookahead_s: 600.0  # [s] lookahead, threshold: the window after the horizon, the horizon itself (doc/controller.md 4)
    electrical_regularisation: 0.001
    generator_max_power_w: 18000.0  # [W] u3 = 1 without a variant; a variant sets it (its largest rating)
    electrical: 48v_bsg_li_ion  # electrical variant (aux_plant config/electrical_*.yaml; doc/controller.md, section 13)
    generator_efficiency: 0.7   # [-] VECTO ALT-Tech (doc/sources.md); only without a variant: a variant takes its map at cruise speed and half its cruise command
    free_energy: paper          # paper: free whenever delta = 0 | braking: free up to the predicted braking (doc/controller.md, 13)
    cold_running: true          # the engine's extra friction below 84 degC in the cost (measured: doc/controller.md 18)
