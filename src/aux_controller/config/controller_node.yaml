# ROS parameters of the controller node besides its settings (aux_controller.controller_node
# NODE_PARAMETERS, with these defaults; the settings are in controller.yaml beside this one):
#   ros2 run aux_controller controller --ros-args --params-file <this file>
controller:
  ros__parameters:
    controller: optimal          # optimal | rule_based | traditional; read-only
    settings_file: ''            # settings YAML giving the settings' defaults; empty: controller.yaml; read-only
    lockstep: false              # wait for the prediction of a due solve (run_graph sets it); read-only
    lockstep_wait_s: 5.0         # [s] lockstep: wall time a due solve waits for its prediction
    prediction_period_s: 10.0    # [s] the predictor's publish period
    plan_ahead_s: 10.0           # [s] plan sent with each command (0: none)
    solve_ahead_switch_interval_s: 0.0005  # [s] solve_ahead_s > 0: the thread switch interval (measured, doc/controller.md 7); read-only
    fault_kind: none             # fault injection for tests: none | fail | slow; read-only
    fault_from_s: 0.0            # [s]; read-only
    fault_until_s: .inf          # [s]; read-only
