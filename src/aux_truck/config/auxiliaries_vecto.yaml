# Auxiliary set "vecto": VECTO's default long-haul technologies for a class 5 tractor
# (crankshaft e-visco fan, fixed-displacement steering pump, standard electric system at alternator
# efficiency 0.7, medium 1-stage compressor, HVAC), with the water and oil pumps as the new set has
# them (VECTO counts those inside the engine map).
# Every leaf is {value, source}. SI units with the unit in the key; speeds in rad/s (rpm in the source text).
# The sources written out in full: doc/sources.md, section 5.
# The water pump, fan and clutch entries are read by the cooling plant too (aux_truck.auxiliaries.water_pump,
# cooling_fan, fan_clutch): keep the keys equal to the Turbomachine / ViscousClutch field names.
name: vecto
description: VECTO default long-haul auxiliary technologies (targets 618 / 720 / 1200/0.7 / 1600 / 350 W)

generator:
  base_load_w: {value: 1200.0, source: "VECTO ES-Tech.csv (current regulation table, doc/sources.md): standard technology 1200 W electrical, long haul"}
  fridge_power_w: {value: 0.0, source: "none: VECTO books the electric system as one constant mean"}
  fridge_duty: {value: 0.5, source: "estimate"}
  fridge_period_s: {value: 1200.0, source: "estimate: 10 min on / 10 min off"}
  efficiency: {value: 0.7, source: "VECTO ALT-Tech.csv: standard alternator 0.7"}
  min_electrical_w: {value: 600.0, source: "estimate: ECUs, engine management and lights only"}
  max_electrical_w: {value: 3080.0, source: "28 V x 110 A, typical heavy-truck alternator rating"}

water_pump:
  machine:
    design_speed_rad_per_s: {value: 235.619, source: "2250 rpm pump = 1800 rpm engine (rated speed of the VECTO generic engine, .vfld) x drive ratio 1.25"}
    design_flow_m3_per_s: {value: 0.0075, source: "450 l/min at rated speed: between Q/(cp 10 K) = 5.9 l/s for 220 kW to the coolant at rated and 9.3 l/s scaled from the Cummins K19 pump (830 l/min, 18.9 l) to 12.7 l (doc/sources.md)"}
    design_pressure_rise_pa: {value: 172000.0, source: "Cummins K19 cooling-system data: 172 kPa (25 psi) block pressure at rated flow (doc/sources.md)"}
    design_power_w: {value: 2550.0, source: "derived: dp Q / 0.506 = 2.55 kW (pump efficiency about 0.5; 1-3 kW for a 13 l engine at rated speed, doc/sources.md)"}
    max_speed_rad_per_s: {value: 274.889, source: "2100 rpm engine (end of the VECTO full-load curve) x 1.25"}
    drive_ratio: {value: 1.25, source: "estimate: belt ratio crank to pump"}
    shutoff_flow_factor: {value: 2.0, source: "estimate: zero-head flow twice the design flow (components.py default)"}

cooling_fan:
  machine:
    design_speed_rad_per_s: {value: 209.440, source: "2000 rpm fan wheel: 2100 rpm engine x drive ratio 1.0 x 0.95 (e-visco fully engaged)"}
    design_flow_m3_per_s: {value: 13.5, source: "derived: 800 mm axial fan at 2000 rpm (tip 84 m/s), flow coefficient 0.32 (doc/sources.md)"}
    design_pressure_rise_pa: {value: 1350.0, source: "derived: pressure coefficient 0.32 at that tip speed; equals the plant's air path (7.4 Pa s2/m6) at 13.5 m3/s (doc/sources.md)"}
    design_power_w: {value: 41000.0, source: "lower end of the 41-67 kW (55-90 hp) that truck fans take at full speed (doc/sources.md); dp Q / P = 0.44 fan efficiency"}
    max_speed_rad_per_s: {value: 209.440, source: "as design speed: the fan wheel's top speed on this truck"}
    drive_ratio: {value: 1.0, source: "crankshaft mounted fan (VECTO default fan technology)"}
    shutoff_flow_factor: {value: 2.0, source: "estimate"}
  clutch:
    disengaged_speed_ratio: {value: 0.2, source: "estimate for an electronically controlled visco clutch (lower idle slip speed than a bimetal clutch's ~33 %, doc/sources.md)"}
    engaged_speed_ratio: {value: 0.95, source: "estimate: e-visco clutch fully engaged slips ~5 %"}
    engage_start_temp_degc: {value: 88.0, source: "estimate: 3 K above the thermostat regulating point"}
    engage_full_temp_degc: {value: 95.0, source: "estimate: full engagement at the top of the normal band (85-95 C, doc/sources.md)"}
    time_constant_s: {value: 15.0, source: "estimate: fluid filling the working chamber (components.py default)"}
  proxy:
    note: {value: "audit-only stand-in for the cooling plant's coolant temperature", source: "aux_truck.auxiliaries.coolant_temperature_proxy_degc"}
    regulating_temp_degc: {value: 85.0, source: "thermostats open at 82-85 C (doc/sources.md)"}
    heat_lag_s: {value: 240.0, source: "estimate: coolant and block thermal mass over the radiator conductance, a few minutes"}
    ram_ua_w_per_k: {value: 4560.0, source: "fitted: the vecto set's fan mean = VECTO's 618 W (Fan-Tech, crankshaft e-visco, long haul) on vecto_long_haul with the 41 kW fan (doc/sources.md)"}
    ram_ref_speed_mps: {value: 24.72, source: "89 km/h"}
    excess_w_per_k: {value: 7000.0, source: "fitted together with ram_ua_w_per_k: 7 kW of unrejected heat per K of coolant rise"}

air_compressor:
  delivery_nl_per_s_at_1400rpm: {value: 6.0, source: "estimate: medium 1-stage compressor ~360 l/min free air at 1400 rpm"}
  loaded_power_w_at_1400rpm: {value: 4400.0, source: "derived: adiabatic compression of 6 Nl/s to 10 bar abs ~2.4 kW over mechanical/volumetric efficiency 0.55"}
  unloaded_power_w_at_1400rpm: {value: 1100.0, source: "estimate: medium 1-stage without energy saving, head unloader ~25 % of loaded (as the old set)"}
  cut_in_bar: {value: 7.6, source: "estimate: governor cut-in 110 psi (doc/sources.md)"}
  cut_out_bar: {value: 9.0, source: "estimate: governor cut-out 130 psi (doc/sources.md)"}
  tank_volume_l: {value: 160.0, source: "estimate: 4 x 40 l reservoirs on a tractor"}
  base_consumption_nl_per_s: {value: 0.95, source: "fitted: the vecto set's mean equals VECTO's 1600 W (PS-Table) on vecto_long_haul (doc/sources.md)"}
  brake_application_nl: {value: 40.0, source: "estimate: brake chambers of 6 axles filled to ~4 bar"}
  initial_pressure_bar: {value: 8.3, source: "mid-band"}

ac_compressor:
  capacity_w_at_1400rpm: {value: 5000.0, source: "estimate: truck cab A/C cooling capacity 5 kW"}
  cop: {value: 2.571, source: "derived: VECTO HVAC-Table class 5 long haul 350 W at this file's 900 W cab load at 20 C (900 / 350)"}
  cab_setpoint_degc: {value: 22.0, source: "estimate"}
  cab_ua_w_per_k: {value: 100.0, source: "estimate: sleeper cab envelope conductance"}
  solar_w: {value: 1000.0, source: "estimate: ~3 m2 glazing, ~400 W/m2 summer sun, transmission 0.8"}
  occupant_w: {value: 100.0, source: "one driver, sensible + latent"}
  hysteresis_j: {value: 60000.0, source: "estimate: evaporator cold store between clutch cut-in and cut-out"}
  clutch_drag_w: {value: 0.0, source: "electromagnetic clutch open: no drive"}

oil_pump:
  displacement_m3_per_rev: {value: 7.5e-05, source: "derived: ~170 l/min at 2100 rpm engine x 1.1 (piston cooling jets included), 12-13 l engine"}
  pressure_pa: {value: 500000.0, source: "estimate: 5 bar main gallery / relief pressure"}
  efficiency: {value: 0.6, source: "estimate: gear pump"}
  drive_ratio: {value: 1.1, source: "estimate: gear ratio crank to pump"}

power_steering_pump:
  unloaded_w_at_1400rpm: {value: 300.0, source: "derived: VECTO SP-Table class 5 long haul U share 270 W, scaled to 1400 rpm (doc/sources.md)"}
  friction_w_at_1400rpm: {value: 367.0, source: "derived: VECTO F share 330 W, fixed displacement (SP-Tech factor 1), scaled as U"}
  banking_w: {value: 120.0, source: "VECTO SP-Table class 5 long haul B share"}
  manoeuvre_w: {value: 0.0, source: "VECTO SP-Table: S share 0 W on long haul"}
  manoeuvre_below_mps: {value: 5.0, source: "estimate: 18 km/h"}
