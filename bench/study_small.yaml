# A small study for the engine's benchmark on a loaded machine (bench/bench_study.py with
# AUX_BENCH_STUDY_SPEC=bench/study_small.yaml): VECTO Regional Delivery at two ambients and two
# payloads, the rule-based controller against the traditional truck; 8 tasks on 4 roads.
name: bench_small
routes:
  - {route: vecto_regional_delivery}
ambient: {values_degc: [0.0, 30.0]}
payload: [low, reference]
controllers: [rule_based]
baseline: traditional
plant: truth
settings: {time_budget_s: 30.0}
