# State of the cooling and electrical plant (the truth model of section 3).
# Powers are mechanical or electrical as named; energies accumulate from the start of the run.

std_msgs/Header header
string drive_variant              # "mechanical" (reference truck) or "electric" (pump and fan on the bus)
float64 coolant_temp_degc         # [degC] coolant temperature at the engine outlet (the controlled temperature)
float64 soc                       # [-] state of charge of the energy buffer, 0..1
float64 engine_block_temp_degc    # [degC] engine metal temperature
float64 retarder_temp_degc        # [degC] retarder heat-exchanger temperature
float64 radiator_temp_degc        # [degC] coolant temperature leaving the radiator
float64 thermostat_opening        # [-] thermostat opening, 0 closed .. 1 fully open (radiator path)
float64 coolant_flow_kg_per_s     # [kg/s] coolant mass flow delivered by the pump
float64 radiator_coolant_flow_kg_per_s  # [kg/s] part of the coolant flow through the radiator
float64 air_flow_kg_per_s         # [kg/s] air mass flow through the radiator
float64 heat_to_coolant_w         # [W] heat into the coolant from engine and retarder
float64 radiator_heat_w           # [W] heat rejected by the radiator to the air
float64 pump_speed                # [-] pump speed normalised by its maximum, 0..1
float64 fan_speed                 # [-] fan speed normalised by its maximum, 0..1
float64 fan_clutch_engagement     # [-] viscous clutch engagement 0..1 (NaN in the electric variant)
float64 pump_power_w              # [W] power taken by the water pump (shaft or electrical)
float64 fan_power_w               # [W] power taken by the cooling fan, clutch slip included
float64 generator_power_w         # [W] electrical power produced by the generator
float64 generator_input_power_w   # [W] mechanical power the generator takes from the engine
float64 electrical_load_w         # [W] other electrical consumers (v4)
float64 buffer_power_w            # [W] net electrical power into the buffer (positive = charging)
float64 aux_power_from_engine_w   # [W] pump + fan + generator power taken from the engine now
float64 energy_from_engine_j      # [J] accumulated pump + fan + generator energy while fuel is injected
bool fallback_active              # true when the plant runs on its mechanical-reference fallback
string fallback_reason            # why the fallback is active (empty when not)
float64 engine_coolant_rise_k     # [K] coolant outlet minus inlet across the engine jacket
float64 coolant_flow_floor_kg_per_s  # [kg/s] least coolant flow the engine needs now (0 with the engine stopped)
float64 retarder_heat_accepted_w  # [W] retarder braking heat the cooling system takes (after derating)
float64 retarder_derating         # [-] share of the requested retarder braking refused, 0..1 (coolant or oil limit)
float64 retarder_oil_derating     # [-] share refused because of the retarder oil temperature (its exchanger's flow), 0..1
float64 service_brake_power_w     # [W] braking the retarder refused, taken by the service brakes (outside the cooling system)
