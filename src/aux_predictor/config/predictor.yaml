# Parameters of the predictor node (defaults of aux_predictor.predictor.PredictorConfig /
# MatcherConfig; units in the names; all estimates, with their reasoning in doc/sources.md, section 10).
# Load with: ros2 run aux_predictor predictor --ros-args --params-file <this file>
predictor:
  ros__parameters:
    mode: map
    sim_dt_s: 1.0
    default_ambient_temp_degc: 20.0
    max_fix_age_s: 30.0
    min_confidence: 0.3
    max_state_age_s: 5.0
    matcher:
      gps_sigma_m: 5.0
      speed_sigma_mps: 0.2
      speed_bias_sigma_mps: 0.8
      speed_bias_drift_mps: 0.005
      standstill_mps: 0.2
      accel_sigma_mps2: 0.5
      gate_chi2: 16.0
      max_cross_track_m: 30.0
      window_m: 300.0
      window_sigmas: 6.0
      lock_fixes: 3
      lost_after_rejections: 8
      reinit_after_rejections: 2
      lost_sigma_m: 1000.0
      confidence_sigma_m: 20.0
      max_stamp_lag_s: 0.5
      max_speed_age_s: 2.0
      initial_speed_sigma_mps: 15.0
      max_speed_mps: 35.0
      max_ambiguous_fixes: 60
    traffic:                      # traffic factor of the map forecast (doc/predictor.md, section 7)
      enabled: true
      window_s: 60.0
      decay_tau_s: 180.0
      min_factor: 0.05
      max_factor: 1.2
      deadband: 0.03
      min_reference_speed_mps: 5.0
      grid_m: 50.0
    trust:                        # trusted horizon in the Prediction (doc/predictor.md, section 7)
      enabled: true
      window_s: 60.0
      error_m: 250.0
    estimate_mass: true           # online mass estimate (doc/predictor.md, section 9)
    mass:
      forgetting: 0.999
      window_s: 10.0
      min_speed_mps: 5.0
      min_drive_power_w: 20000.0
      max_retarder_power_w: 1.0
      min_excitation_mps2: 0.05
      min_mass_kg: 7100.0
      max_mass_kg: 80000.0
      max_step_s: 5.0
      trust_samples: 5
      trust_relative_std: 0.02
      initial_p: 10000.0
