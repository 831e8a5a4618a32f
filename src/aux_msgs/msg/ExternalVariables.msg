# The external (uncontrollable) variables of the paper's control-design model (1), section 4.1.

std_msgs/Header header
float64 v1_heat_to_coolant_w      # [W] v1: sum of heat flows into the coolant (engine + retarder)
float64 v2_charge_air_heat_w      # [W] v2: heat emitted in the charge-air cooler, upstream of the radiator
float64 v3_vehicle_speed_mps      # [m/s] v3: vehicle speed (ram air through the radiator)
float64 v4_electrical_load_w      # [W] v4: electrical consumption of units other than pump and fan
bool fuel_injected                # delta: true when fuel is injected (electricity then costs fuel)
float64 ambient_temp_degc         # [degC] ambient air temperature (x1 is coolant minus ambient)
