# What VECTO's declaration mode adds to this job's own files (Class5_Tractor_DECL.vecto), read by
# aux_truck.vehicle.load_vehicle('vecto_class5_tractor'). The rest is read from the job's files and
# the declaration tables in ../vecto_declaration/. Every value's source: doc/sources.md, section
# "VECTO class-5 tractor".
segment:
  vehicle_category: Tractor        # Class5_Tractor.vveh VehCat
  axle_configuration: 4x2          # Class5_Tractor.vveh AxleConfig.Type
  gross_vehicle_mass_t: 18.0       # Class5_Tractor.vveh MassMax: the tractor's GVW (selects HDV class 5)
rim: "5° DC Rims"                  # not in the .vveh; the rim of the same 315/70 R22.5 tyre in the 2015 truck's .vveh
trailer_axles:                     # VECTO DeclarationData.Trailer: the declaration semitrailer's tyres
  rrc: 0.00555                     # [-] RRC_ISO of the trailer tyres
  fz_iso_n: 37500.0                # [N] tyre load at which RRC_ISO holds
rolling_resistance_exponent: 0.9   # [-] VECTO Physics.RollResistanceExponent (beta)
fuel_density_kg_per_l: 0.832       # [kg/l] vsum FC-Final 313.04 g/km / 37.625 l/100 km (VECTO Physics.FuelDensity)
retarder_loss_map: ../vecto/Retarder.vrlm  # the job's Default.vrlm is not in the data: the 2015 truck's map (estimate)
# Class5_Tractor_DECL.xml, gearbox MainCertificationMethod "Standard values": torque loss at the
# input = c0 + per_rpm max(n, 600 rpm) + per_nm max(|T| - 200 N m, 0) [N m]; axle: c0 + per_nm |T|
# above a 48.4 N m floor. load_vehicle fits them as the 2015 maps are fitted (loss = c0 + c1 n + c2 |T|).
standard_losses:
  indirect_gear: {c0_nm: 20.0, per_rpm_nm: 0.012, per_nm: 0.04}
  direct_gear: {c0_nm: 14.0, per_rpm_nm: 0.012, per_nm: 0.01}
  axle: {c0_nm: 45.6, per_nm: 0.02, floor_nm: 48.4}
# [W] crank power of the job's auxiliary technologies by mission (VAUX tables of the fork):
# fan Fan-Tech "Belt driven ... Electronically controlled visco clutch"; steering pump SP-Table
# class 5 U+F/B/S x SP-Tech "Fixed displacement elec. controlled" (0.95/1/1); HVAC HVAC-Table
# "Default" group 5; pneumatic PS-Table "Medium Supply 2-stage + ESS + AMS"; electric system
# ES-Tech "Standard technology" / ALT-Tech 0.7.
auxiliaries_w:
  long_haul: {fan: 989.0, steering_pump: 690.0, hvac: 350.0, pneumatic: 700.0, electric: 1714.2857}
  regional_delivery: {fan: 1044.0, steering_pump: 643.0, hvac: 200.0, pneumatic: 850.0, electric: 1428.5714}
