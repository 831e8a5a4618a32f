# The bundled example study (doc/studies.md): two VECTO delivery cycles, winter and summer mornings,
# low and reference payload, the energy-optimal controller and the rule-based one against the
# traditional truck. 24 closed-loop runs on 8 roads (how long on 2 cores: doc/studies.md, section 6):
#   ros2 run aux_bringup study --spec src/aux_bringup/config/study_example.yaml    (or: make study)
# (Until December 2026 the example drove the 100 km Long Haul cycle; a study that large never
# finished in a reasonable `make study` on this shared machine, so it now drives the two delivery
# cycles, about 26 km each. The fleet-year spec, study_fleet_year.yaml, keeps long haul.)
name: example
description: >
  Example fleet: 60 % regional delivery (VECTO Regional Delivery cycle, 26 km) and 40 % urban
  delivery (VECTO Urban Delivery, 28 km, at VECTO's regional-delivery payloads: the segment table has
  no class-5 urban payloads), at 0 and 20 degC ambient (the hourly climate file by month and hour
  needs a file not shipped here: doc/studies.md), VECTO's low and reference payloads (40/60 %).
routes:
  - {route: vecto_regional_delivery, share: 0.6}                               # mission regional_delivery
  - {route: vecto_urban_delivery, mission: regional_delivery, share: 0.4}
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
  time_budget_s: 120.0
