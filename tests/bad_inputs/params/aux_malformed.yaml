name: broken
generator:
  base_load_w: {value: 1800.0, source: "estimate"
  efficiency: [
