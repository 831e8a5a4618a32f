# Predicted external variables over the horizon on the controller's time grid.
# All arrays have the length of time_from_stamp_s (engine_speed_rad_per_s may also be empty: unknown);
# sample k holds from time_from_stamp_s[k] to [k+1].

std_msgs/Header header            # stamp: the time the prediction starts from
string source                     # "oracle" (true future from the road bag) or "map" (GPS + digital map)
float64 confidence                # [-] 0..1: the predictor's confidence in its position on the route
float64 distance_m                # [m] matched position along the route at the stamp
float64[] time_from_stamp_s       # [s] time grid, increasing, starting at 0
float64[] distance_ahead_m        # [m] predicted position along the route
float64[] v1_heat_to_coolant_w    # [W] predicted v1
float64[] v2_charge_air_heat_w    # [W] predicted v2
float64[] v3_vehicle_speed_mps    # [m/s] predicted v3
float64[] v4_electrical_load_w    # [W] predicted v4
bool[] fuel_injected              # predicted delta
float64 ambient_temp_degc         # [degC] ambient temperature assumed over the horizon
float64[] engine_speed_rad_per_s   # [rad/s] predicted crankshaft speed (the generator's rating depends on it); empty: unknown
float64 trusted_horizon_s          # [s] how far ahead the predictor trusts the forecast, from its recent error; inf: all of it (older bags: read as inf)
