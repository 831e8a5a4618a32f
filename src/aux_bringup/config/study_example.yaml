# The bundled example study (doc/studies.md): two VECTO missions, winter and summer mornings,
# low and reference payload, the energy-optimal controller and the rule-based one against the
# traditional truck. 24 closed-loop runs; a few minutes on 2 cores:
#   ros2 run aux_bringup study --spec src/aux_bringup/config/study_example.yaml    (or: make study)
name: example
description: >
  Example fleet: 60 % long haul (VECTO 3.3.9 Long Haul cycle, 100 km) and 40 % regional delivery
  (VECTO Regional Delivery, 26 km), at 0 and 20 degC ambient (the hourly climate file by month and
  hour needs a file not shipped here: doc/studies.md), VECTO's low and reference payloads (40/60 %).
routes:
  - {route: vecto339_long_haul, share: 0.6}          # mission long_haul (from the name)
  - {route: vecto_regional_delivery, share: 0.4}     # mission regional_delivery
ambient:
  values_degc: [0, 20]                               # winter and summer mornings (fleet_year: the climate file)
  weights: [1, 1]
payload:
  - {loading: low, share: 0.4}
  - {loading: reference, share: 0.6}
vehicle: generic_40t
driver: paper
electrical: [default]
controllers: [optimal, rule_based]
baseline: traditional
predictor: [oracle]
horizons: [{horizon_s: 600, control_horizon_s: 100}]
plant: truth
settings:
  # a generous wall-time budget per solve, so that no result depends on how loaded the machine is
  # (the controller's 1 s budget is for real time; doc/studies.md)
  time_budget_s: 30.0
