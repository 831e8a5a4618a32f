# The vehicle's state on the road at one instant, as a road bag or a real truck reports it.
# Sign conventions: powers positive when they flow in the direction named; grade positive uphill.
# NaN marks a value that is unknown.

std_msgs/Header header            # stamp: simulated (or real) time of the sample
float64 time_s                    # [s] time since the start of the route
float64 distance_m                # [m] distance travelled along the route
float64 speed_mps                 # [m/s] vehicle speed
float64 acceleration_mps2         # [m/s^2] longitudinal acceleration
float64 grade                     # [-] road grade, rise over run (0.01 = 1 %), positive uphill
float64 altitude_m                # [m] road altitude above sea level
int32 gear                        # [-] engaged gear, 0 = neutral
float64 engine_speed_rad_per_s    # [rad/s] engine crankshaft speed
float64 engine_torque_nm          # [N m] engine brake torque delivered to the driveline (negative when motored)
float64 fuel_rate_kg_per_s        # [kg/s] fuel mass flow into the engine
bool fuel_injected                # the paper's delta: true when fuel is injected (false when motored or braking)
float64 drive_power_w             # [W] traction power at the wheels (negative when braking)
float64 retarder_power_w          # [W] braking power of the hydrodynamic retarder (>= 0)
float64 engine_heat_to_coolant_w  # [W] heat emitted from combustion into the coolant
float64 retarder_heat_w           # [W] heat from the retarder into the coolant (>= 0)
float64 charge_air_heat_w         # [W] heat rejected in the charge-air cooler (>= 0)
float64 ambient_temp_degc         # [degC] ambient air temperature
float64 electrical_load_w         # [W] electrical consumers other than pump and fan (the paper's v4)
