# Constants c1..c11 of the paper's control-design model (1), fitted to the plant by
# fit_control_model (aux_plant.control_model_fit). Units as in aux_plant.control_model.
constants:
  c1: 1.930547976421665e-06
  c2: 0.03869278313823814
  c3: 0.022178636542643043
  c4: 3.103563095118259
  c5: 0.8038995780973213
  c6: 0.00012805183950574436
  c7: 17.99999999999803
  c8: 0.005000000000000028
  c9: 2.7777777777780677e-07
  c10: 0.0006172839506173949
  c11: 0.0037037037037036063
fit:
  generated: '2026-12-12T12:53:12Z'
  plant_params: plant_electric.yaml
  method: least_squares (output error on x1 for c1..c6, equation error on the soc rate for c7..c11)
  data: synthetic hilly motorway profiles (aux_plant.synthetic), electric variant, random piecewise-constant u1/u2/u3
  nrmse_definition: RMSE of x1 over (max - min) of the plant x1 on the run
  fit_runs:
    hilly_11@10C:
      nrmse_x1: 0.0449700098728512
      rmse_x1_k: 2.165014647707278
      max_abs_error_x1_k: 8.458249872797055
      x1_range_k:
      - 38.13005336068088
      - 86.27357509502492
      rmse_soc: 3.729095588870852e-14
    hilly_12@20C:
      nrmse_x1: 0.08142828524413935
      rmse_x1_k: 2.4313064493403087
      max_abs_error_x1_k: 10.19997284237408
      x1_range_k:
      - 48.53401044098422
      - 78.3922647570457
      rmse_soc: 7.512400743861526e-14
    hilly_13@35C:
      nrmse_x1: 0.04685482518017682
      rmse_x1_k: 1.9154590499929218
      max_abs_error_x1_k: 6.005132090258726
      x1_range_k:
      - 22.55743147677571
      - 63.43815278193827
      rmse_soc: 1.2188493686715042e-13
    hilly_14@25C:
      nrmse_x1: 0.049633123572781934
      rmse_x1_k: 2.1330740338553653
      max_abs_error_x1_k: 6.361166926616491
      x1_range_k:
      - 30.16095782002433
      - 73.1377821725644
      rmse_soc: 3.427497071706879e-14
  validation_runs:
    hilly_21@28C:
      nrmse_x1: 0.04747107726929176
      rmse_x1_k: 2.1827293452862606
      max_abs_error_x1_k: 6.514510266545791
      x1_range_k:
      - 24.338357506066124
      - 70.31855157042605
      rmse_soc: 7.044131544687858e-14
  validation_figure: control_model_validation.png
  soc_rate_rmse_per_s: 1.7857236446974434e-16
