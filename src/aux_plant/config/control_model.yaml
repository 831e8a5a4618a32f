# Constants c1..c11 of the paper's control-design model (1), fitted to the plant by
# fit_control_model (aux_plant.control_model_fit). Units as in aux_plant.control_model.
constants:
  c1: 1.980044177810494e-06
  c2: 0.017512063254050653
  c3: 0.018261349015995253
  c4: 0.8550460005892041
  c5: 0.3334601216818203
  c6: 0.00012087364173097422
  c7: 17.999999999995566
  c8: 0.005000000000000079
  c9: 2.777777777777937e-07
  c10: 0.0006172839506172208
  c11: 0.003703703703703776
fit:
  generated: '2026-12-12T13:03:12Z'
  plant_params: plant_electric.yaml
  method: least_squares (output error on x1 for c1..c6, equation error on the soc rate for c7..c11)
  data: bundled routes through aux_plant.vehicle.simulate_route (koblenz_trier at 20 C, sodertalje_gothenburg at
    10 C, vecto_long_haul at 35 C) and synthetic hilly profiles (aux_plant.synthetic); electric variant, random
    piecewise-constant u1/u2/u3
  nrmse_definition: RMSE of x1 over (max - min) of the plant x1 on the run
  fit_runs:
    koblenz_trier@20C:
      nrmse_x1: 0.03081154290140394
      rmse_x1_k: 1.7807622040787416
      max_abs_error_x1_k: 6.34803654651239
      x1_range_k:
      - 20.025899338364994
      - 77.8211941010171
      rmse_soc: 1.5886940649079586e-13
    sodertalje_gothenburg@10C:
      nrmse_x1: 0.03241586119165764
      rmse_x1_k: 0.9296276575757005
      max_abs_error_x1_k: 3.971831925242846
      x1_range_k:
      - 47.909533583421904
      - 76.58770603977929
      rmse_soc: 7.690615974180192e-14
    vecto_long_haul@35C:
      nrmse_x1: 0.046094737393716584
      rmse_x1_k: 1.6632338073988628
      max_abs_error_x1_k: 5.436303274870106
      x1_range_k:
      - 28.145492353874495
      - 64.2284359053782
      rmse_soc: 1.682993948308994e-14
    hilly_11@25C:
      nrmse_x1: 0.043928817854665965
      rmse_x1_k: 1.7802083964466988
      max_abs_error_x1_k: 6.5029233421456
      x1_range_k:
      - 31.622043076900006
      - 72.14688493211081
      rmse_soc: 5.124509467746813e-14
    hilly_13@30C:
      nrmse_x1: 0.04963173695862691
      rmse_x1_k: 2.1153983093146302
      max_abs_error_x1_k: 7.077745103058419
      x1_range_k:
      - 25.629481998644252
      - 68.25136950336788
      rmse_soc: 6.27414460269127e-14
  validation_runs:
    sodertalje_norrkoping@25C:
      nrmse_x1: 0.056350382304123134
      rmse_x1_k: 1.275880810834475
      max_abs_error_x1_k: 5.359744983836151
      x1_range_k:
      - 42.37370452826126
      - 65.01562386695436
      rmse_soc: 6.150404535154279e-14
    hilly_21@28C:
      nrmse_x1: 0.044219102895073345
      rmse_x1_k: 1.9357571615799591
      max_abs_error_x1_k: 6.986830098517899
      x1_range_k:
      - 25.397536794700763
      - 69.17402783237016
      rmse_soc: 2.255749578136148e-14
  validation_figure: control_model_validation.png
  soc_rate_rmse_per_s: 1.428447338351554e-16
