# Cooling and electrical plant with the electric drive of the paper's section 4: water pump and
# fan driven by electric motors from the bus at commanded speeds u1, u2; generator commanded (u3).
# The thermostat is locked open (the pump speed does its job). 40 t long-haul tractor, 13 l engine.
# The paper publishes no values; each one names where it comes from (a public reference, "estimate" =
# engineering estimate, "slack" = a value the paper's Table 2 also leaves to tuning); the references
# are written out in doc/sources.md, section 7. Flow resistances are quadratic: dp = R Q^2 [Pa s^2/m^6].
# One truck: the water pump, the fan wheel, the viscous clutch and the electrical load are not in
# this file; they are the fuel audit's (src/aux_truck/config/auxiliaries_new.yaml), filled in by
# aux_plant.plant_params.shared_truck_values (doc/truck.md, "One truck").
variant: electric
# The electrical system (generator, buffer, fan drive) of a sourced variant, aux_plant
# config/electrical_<name>.yaml: it replaces the generator.*, buffer.* (but for the soc window and the
# initial charge) and regulator.charge_power_w values below, which stay for files without a variant.
# Why this default: doc/controller.md, section 13.
electrical_variant: 48v_bsg_li_ion
integration:
  max_substep_s: {value: 0.5, source: "numerics: RK4 sub-step, well below the fastest time constant (~2.5 s, retarder)"}
coolant:
  specific_heat_j_per_kg_k: {value: 3600.0, source: "50 % ethylene glycol / water at 80 C, about 3.5-3.7 kJ/(kg K) (standard property tables)"}
  density_kg_per_m3: {value: 1040.0, source: "50 % ethylene glycol / water at 80 C (standard property tables)"}
air:
  specific_heat_j_per_kg_k: {value: 1006.0, source: "dry air at 20-40 C (standard property tables)"}
  density_kg_per_m3: {value: 1.2, source: "air at 20 C, 1 atm"}
engine:
  coolant_mass_kg: {value: 24.0, source: "estimate: engine jacket, hoses and expansion tank of a 13 l engine (system ~35-40 l)"}
  metal_heat_capacity_j_per_k: {value: 2.8e+5, source: "estimate (slack, Table 2): ~600 kg of block/head iron at 460 J/(kg K) in thermal contact"}
  metal_to_coolant_ua_w_per_k: {value: 20000.0, source: "estimate: jacket film coefficient ~7-10 kW/(m2 K) over ~2-3 m2 wetted area (150 kW at 7.5 K)"}
  flow_resistance_pa_s2_per_m6: {value: 1.67e+9, source: "estimate: 60 kPa across the jacket at 6 l/s"}
  max_coolant_rise_k: {value: 10.0, source: "engine outlet minus inlet held to about 5.6-6.7 K by most engine makers (pump handbook, doc/sources.md); 10 K taken as the upper end of the 5-10 K band of truck practice"}
  min_coolant_flow_kg_per_s: {value: 2.2, source: "derived: the flow this circuit's crankshaft pump gives at the engine's 560 rpm idle (VECTO 40t .veng IdlingSpeed; 2.17 kg/s measured in the plant, 0.28 of the electric pump's 7.83 kg/s at full speed), the least flow the engine is built to run on (doc/plant.md)"}
retarder:
  heat_capacity_j_per_k: {value: 4.0e+4, source: "estimate (slack, Table 2): ~10 kg oil at 2 kJ/(kg K) + 40 kg steel/aluminium exchanger"}
  to_coolant_ua_w_per_k: {value: 1.5e+4, source: "estimate: 400 kW braking (retarder, doc/sources.md) through the oil-water exchanger at 27 K"}
  flow_resistance_pa_s2_per_m6: {value: 5.6e+8, source: "estimate: 20 kPa at 6 l/s"}
  derate_start_degc: {value: 97.0, source: "estimate: retarders are derated at the coolant limit (99-100 C; doc/sources.md)"}
  derate_zero_degc: {value: 105.0, source: "estimate: no retarder braking left 5 K above the limit"}
  oil_derate_start_degc: {value: 149.0, source: "Allison retarder: capacity reduction starts at retarder-out oil 149 C (300 F) (Allison operator manual, doc/sources.md)"}
  oil_derate_floor_degc: {value: 166.0, source: "Allison: over-temperature indicator at 166 C (330 F) (Allison operator manual, doc/sources.md); the ramp is taken to reach its floor there (estimate)"}
  oil_cutoff_degc: {value: 180.0, source: "estimate: no retarder braking left at an oil temperature near the fluid's limit"}
  oil_derate_floor: {value: 0.27, source: "Allison retarder: capacity reduced to about 27 % (Allison operator manual, doc/sources.md)"}
thermostat:
  locked_open: {value: true, source: "electric variant: a commanded bypass valve replaces the wax thermostat; the radiator gets the flow u1 asks for, the rest of the pump's flow bypasses it (doc/plant.md)"}
  opening_start_degc: {value: 84.0, source: "thermostats start to open at 82-85 C (Cummins ISX, DD15; doc/sources.md)"}
  full_open_degc: {value: 95.0, source: "DD15 thermostat fully open at 95 C, 10 K above its start (doc/sources.md)"}
  time_constant_s: {value: 20.0, source: "estimate: wax-element response, first order"}
  leak_opening: {value: 0.02, source: "estimate: jiggle-valve leakage to the radiator when closed"}
  open_flow_resistance_pa_s2_per_m6: {value: 8.3e+8, source: "estimate: 30 kPa across the open valve at 6 l/s"}
  bypass_flow_resistance_pa_s2_per_m6: {value: 1.94e+9, source: "estimate: bypass equal in resistance to the open radiator path (70 kPa at 6 l/s)"}
radiator:
  coolant_mass_kg: {value: 10.0, source: "estimate: coolant held in a ~1 m2 truck radiator core and tanks"}
  metal_heat_capacity_j_per_k: {value: 2.2e+4, source: "estimate: 25 kg aluminium core at 900 J/(kg K)"}
  coolant_flow_resistance_pa_s2_per_m6: {value: 1.11e+9, source: "estimate: 40 kPa at 6 l/s"}
  air_side_ua_design_w_per_k: {value: 9000.0, source: "estimate (slack): air-side conductance hA at the design air flow"}
  coolant_side_ua_design_w_per_k: {value: 25000.0, source: "estimate: coolant-side conductance hA at the design coolant flow"}
  air_flow_design_kg_per_s: {value: 8.0, source: "estimate: reference air flow of the air-side conductance"}
  coolant_flow_design_kg_per_s: {value: 3.5, source: "estimate: reference coolant flow of the coolant-side conductance"}
  air_side_flow_exponent: {value: 0.6, source: "fin-and-tube air-side correlations, h ~ Re^0.5-0.7"}
  coolant_side_flow_exponent: {value: 0.8, source: "turbulent tube flow, Dittus-Boelter h ~ Re^0.8"}
air_path:
  flow_resistance_pa_s2_per_m6: {value: 7.4, source: "estimate: charge-air cooler + radiator + engine compartment + outlet, 600 Pa at 9 m3/s"}
  ram_pressure_recovery: {value: 0.45, source: "estimate (slack, Table 2 'air intake pressure build-up'): share of the dynamic pressure recovered"}
  min_air_flow_kg_per_s: {value: 0.3, source: "estimate: natural draught through the core at standstill"}
electric_drive:
  motor_efficiency: {value: 0.9, source: "estimate: motor + inverter of an electric pump or fan (no public figure for this size)"}
  pump_floor_protection: {value: true, source: "design: the pump's own control never runs below the coolant flow floor (engine.min_coolant_flow_kg_per_s, engine.max_coolant_rise_k) with the engine running"}
  valve_rise_protection: {value: true, source: "design: the valve passes no more radiator flow than the pump's flow holds within engine.max_coolant_rise_k (less the pump control's margin) with a radiator colder than the coolant; the rest through the bypass; part of the pump's control, off with pump_floor_protection (doc/plant.md)"}
  pump_motor_power_w: {value: 3700.0, source: "derived: the least round rating whose top speed gives the truck pump's design flow 7.5 l/s in this circuit (7.53 l/s = 7.83 kg/s, 282 kW at 10 K; the audit pump's design point, 2550 W at 7.5 l/s on its own system curve, gives 6.65 l/s here); 4.1 kW electrical = 86 A at 48 V; no public data sheet of a main coolant pump this size found; sets the pump's top speed; doc/sources.md"}
  fan_motor_power_w: {value: 12000.0, source: "estimate: electric fan motor rated for the 12 kW the plant had before; sets the fan's top speed; doc/sources.md"}
generator:
  max_power_w: {value: 18000.0, source: "estimate: sized to run pump, fan and other loads together (2.2 + 13.3 + 1.2 kW)"}
  min_engine_speed_rpm: {value: 400.0, source: "estimate: no output below this engine speed (engine stopped)"}
  efficiency_speed_rpm: {value: [500.0, 1000.0, 1500.0, 2000.0, 2500.0], source: "grid of the efficiency map (engine speed)"}
  efficiency_power_fraction: {value: [0.0, 0.25, 0.5, 0.75, 1.0], source: "grid of the efficiency map (electrical power over maximum)"}
  efficiency: {value: [[0.50, 0.60, 0.58, 0.55, 0.52], [0.55, 0.68, 0.66, 0.62, 0.58], [0.55, 0.70, 0.68, 0.64, 0.60], [0.52, 0.66, 0.65, 0.62, 0.58], [0.48, 0.60, 0.60, 0.57, 0.54]], source: "estimate shaped as a Lundell map: 50-55 % typical (Remy white paper), peak 0.7 (VECTO ALT-Tech; doc/sources.md)"}
regulator:
  soc_target: {value: 0.8, source: "estimate: voltage regulator keeps the buffer near this charge"}
  charge_power_w: {value: 1500.0, source: "estimate: charging power of the regulator when below target"}
buffer:
  capacity_j: {value: 3.6e+6, source: "estimate: 1 kWh usable (control_model c8..c11 defaults)"}
  soc_min: {value: 0.0, source: "usable window, 0 = lowest allowed charge (paper's x2)"}
  soc_max: {value: 1.0, source: "usable window, 1 = highest allowed charge"}
  initial_soc: {value: 0.5, source: "estimate"}
  loss_coefficient_per_w: {value: 5.0e-6, source: "estimate: 5 % loss at 10 kW (I^2 R form, gives c7 = 18 s for 1 kWh)"}
initial:
  coolant_temp_degc: {value: 85.0, source: "estimate: warm engine at the start of a route"}
