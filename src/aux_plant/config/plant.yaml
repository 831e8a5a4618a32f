# ROS parameters of the plant node (aux_plant.plant_node.PARAMETERS, with these defaults):
#   ros2 run aux_plant plant --ros-args --params-file <this file>
# The plant's physics is not here: it is in the plant parameter files plant_electric.yaml and
# plant_mechanical.yaml beside this one (a value and a source for every parameter), chosen by
# drive_variant or given with plant_params_file.
plant:
  ros__parameters:
    drive_variant: electric          # electric | mechanical (the reference truck); read-only
    plant_params_file: ''            # plant physics YAML; empty: config/plant_<drive_variant>.yaml; read-only
    command_timeout_s: 1.5           # [s] sim time after which a command (bridged by its plan) is stale
    lockstep: false                  # graph runs in lockstep (run_graph sets it); read-only
    command_wait_s: 0.5              # [s] lockstep: wall time a step waits for the command of its start
    initial_coolant_temp_degc: .nan  # [degC] NaN: the plant parameter file's; read-only
    initial_soc: .nan                # [-] NaN: the plant parameter file's; read-only
