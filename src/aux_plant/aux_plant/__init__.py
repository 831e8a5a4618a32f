"""Vehicle, auxiliaries, cooling and electrical plant of a 40 t long-haul truck: routes, fuel audit, road bags, the truth model and the control-design model."""
