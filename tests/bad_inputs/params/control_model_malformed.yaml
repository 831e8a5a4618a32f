constants:
  c1: 2e-6
   c2: [0.039
