"""Energy-optimal receding-horizon control of pump, fan and generator, its baselines and the clairvoyant bound."""
