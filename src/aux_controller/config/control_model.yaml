# Constants c1..c11 of the paper's control-design model (1), fitted to the plant by
# fit_control_model (aux_bringup.control_model_fit). Units as in aux_controller.model.
# The fit: doc/plant.md. Command: ros2 run aux_bringup fit_control_model --output control_model.yaml (merged plant, 2.2 kg/s floor).
constants:
  c1: 2.0503051548045262e-06
  c2: 0.0200551863905033
  c3: 0.018562310871670235
  c4: 0.974653069296706
  c5: 0.3830099227256771
  c6: 0.0001314209647175306
  c7: 17.99098197275134
  c8: 0.0049999021576940545
  c9: 2.7778770726143274e-07
  c10: 0.0006179363478360344
  c11: 0.0037037151443799
fit:
  generated: '2026-12-16T13:19:51Z'
  plant_params: plant_electric.yaml
  method: least_squares (output error on x1 for c1..c6, equation error on the soc rate for c7..c11)
  data: bundled routes through aux_truck.simulation.simulate_route (koblenz_trier at 20 C, sodertalje_gothenburg
    at 10 C, vecto_long_haul at 35 C) and synthetic hilly profiles (aux_truck.synthetic); electric variant, random
    piecewise-constant u1/u2/u3
  nrmse_definition: RMSE of x1 over (max - min) of the plant x1 on the run
  fit_runs:
    koblenz_trier@20C:
      nrmse_x1: 0.05719751214464289
      rmse_x1_k: 1.8791101777142274
      max_abs_error_x1_k: 7.437503918376166
      x1_range_k:
      - 45.339296046528204
      - 78.19230148778365
      rmse_soc: 6.714247841256784e-05
    sodertalje_gothenburg@10C:
      nrmse_x1: 0.07172954597737512
      rmse_x1_k: 1.6836315126287282
      max_abs_error_x1_k: 6.657049578453652
      x1_range_k:
      - 59.454850813855316
      - 82.92678960404058
      rmse_soc: 3.1208153293843104e-05
    vecto_long_haul@35C:
      nrmse_x1: 0.06272636700986951
      rmse_x1_k: 1.871403942041664
      max_abs_error_x1_k: 4.650971029935725
      x1_range_k:
      - 34.37402112375541
      - 64.20842778957129
      rmse_soc: 0.0001030965486432647
    hilly_11@25C:
      nrmse_x1: 0.05673265905370061
      rmse_x1_k: 1.5394685199436058
      max_abs_error_x1_k: 4.237921400642591
      x1_range_k:
      - 44.4154426834519
      - 71.55093299224235
      rmse_soc: 8.338427730573838e-05
    hilly_13@30C:
      nrmse_x1: 0.060235303246835306
      rmse_x1_k: 1.70652235738062
      max_abs_error_x1_k: 4.743435331679734
      x1_range_k:
      - 39.14234559060742
      - 67.47327887050717
      rmse_soc: 0.00023716503635947883
  validation_runs:
    sodertalje_norrkoping@25C:
      nrmse_x1: 0.07773405702554595
      rmse_x1_k: 1.7466772862167874
      max_abs_error_x1_k: 7.06060921845728
      x1_range_k:
      - 45.798979150664636
      - 68.26888941976036
      rmse_soc: 0.00014996364113509795
    hilly_21@28C:
      nrmse_x1: 0.04774782325243353
      rmse_x1_k: 1.3921054327529352
      max_abs_error_x1_k: 4.498336177331467
      x1_range_k:
      - 39.98326399772283
      - 69.13863356071091
      rmse_soc: 4.562317949356888e-05
  validation_figure: control_model_validation.png
  soc_rate_rmse_per_s: 9.714006301234494e-07
