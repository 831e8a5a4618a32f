# Electrical variant: the generator and buffer of the project before issue 14 (unsourced), kept so the
# earlier results can be reproduced. Not a machine that exists at 24 V (750 A).
name: legacy_18kw
description: "the project's earlier 18 kW generator on a 1 kWh buffer without power limits (unsourced)"
bus:
  voltage_v: {value: 24.0, source: "24 V truck system; at 18 kW that is 750 A (why this variant is not the default)"}
generator:
  machine: {value: "Lundell-shaped map, size unsourced", source: "plant_electric.yaml before issue 14"}
  rated_speed_rpm: {value: [0.0, 5000.0], source: "flat rating (plant_electric.yaml before issue 14)"}
  rated_power_w: {value: [18000.0, 18000.0], source: "estimate: sized to run pump, fan and other loads together (2.2 + 13.3 + 1.2 kW)"}
  min_engine_speed_rpm: {value: 400.0, source: "estimate: no output below this engine speed (engine stopped)"}
  efficiency_speed_rpm: {value: [500.0, 1000.0, 1500.0, 2000.0, 2500.0], source: "grid of the efficiency map (engine speed)"}
  efficiency_power_fraction: {value: [0.0, 0.25, 0.5, 0.75, 1.0], source: "grid of the efficiency map (electrical power over maximum)"}
  efficiency: {value: [[0.50, 0.60, 0.58, 0.55, 0.52], [0.55, 0.68, 0.66, 0.62, 0.58], [0.55, 0.70, 0.68, 0.64, 0.60], [0.52, 0.66, 0.65, 0.62, 0.58], [0.48, 0.60, 0.60, 0.57, 0.54]], source: "estimate shaped as a Lundell map: 50-55 % typical (Remy white paper), peak 0.7 (VECTO ALT-Tech; doc/sources.md)"}
buffer:
  chemistry: {value: "unspecified", source: "plant_electric.yaml before issue 14"}
  capacity_j: {value: 3.6e+6, source: "estimate: 1 kWh usable (control_model c8..c11 defaults)"}
  charge_power_max_w: {value: 1.0e+6, source: "no limit (the earlier plant had none: 18 C)"}
  discharge_power_max_w: {value: 1.0e+6, source: "no limit (the earlier plant had none)"}
  loss_coefficient_per_w: {value: 5.0e-6, source: "estimate: 5 % loss at 10 kW (I^2 R form, gives c7 = 18 s for 1 kWh)"}
pump:
  electric: {value: true, source: "electric pump of the paper's section 4"}
fan:
  electric: {value: true, source: "electric fan of the paper's section 4"}
regulator:
  charge_power_w: {value: 1500.0, source: "estimate: charging power of the regulator when below target"}
