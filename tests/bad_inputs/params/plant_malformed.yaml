variant: mechanical
radiator:
  air_side_ua_design_w_per_k: {value: 3000, source: "x"
