# A fleet's year, for a cluster (doc/studies.md): seven routes, a departure sampled in every week of
# the Germany 2017 climate, three payloads, the energy-optimal controller with both predictors and
# three horizons, the rule-based one, the traditional truck as the baseline.
# 7 routes x 52 departures x 3 payloads = 1092 missions x 8 runs = 8736 tasks, about 100 CPU hours
# (doc/studies.md); for example on a Slurm cluster through dask-jobqueue:
#   dask scheduler --scheduler-file ~/dask-scheduler.json &      (or dask_jobqueue.SLURMCluster)
#   ros2 run aux_bringup study --spec src/aux_bringup/config/study_fleet_year.yaml --scheduler tcp://HOST:8786
name: fleet_year
description: >
  A year of a mixed fleet: long haul on the reconstructed Koblenz-Trier and Swedish E4 routes and the
  VECTO Long Haul cycles, regional and urban delivery on the VECTO cycles; one departure per week
  drawn from the 2017 calendar between 05:00 and 20:00; VECTO's low, reference and full payloads.
routes:
  - {route: koblenz_trier, share: 0.15}
  - {route: sodertalje_gothenburg, share: 0.15}
  - {route: sodertalje_norrkoping, share: 0.10}
  - {route: vecto339_long_haul, share: 0.25}
  - {route: vecto_long_haul, share: 0.10}
  - {route: vecto_regional_delivery, share: 0.15}
  # VECTO's segment table has no class-5 payloads for urban delivery: loaded as regional delivery
  - {route: vecto_urban_delivery, share: 0.10, mission: regional_delivery}
ambient:
  climate: {samples: 52, seed: 2017, departure_hours: [5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]}
payload:
  - {loading: low, share: 0.3}
  - {loading: reference, share: 0.5}
  - {loading: full, share: 0.2}
vehicle: generic_40t
driver: paper
electrical: [default]       # add the electrical architecture variants here (doc/studies.md)
controllers: [optimal, rule_based]
baseline: traditional
predictor: [oracle, map]
horizons:
  - {horizon_s: 300, control_horizon_s: 100}
  - {horizon_s: 600, control_horizon_s: 100}
  - {horizon_s: 900, control_horizon_s: 100}
plant: truth
settings: {time_budget_s: 30.0}
