# The seed design (examples/seed_48V.yaml) given by the flux-linkage maps of its 2D field solution
# (examples/flux_maps/seed_48V_fem.csv) instead of L_d, L_q, psi_m: the saturated machine's maps in a
# few seconds, without the finite-element run. The other numbers are the design's (out/seed_48V/design.json,
# its maps at the 100 degC copper temperature); the flux maps stop at i_max, so the peak current is given
# a hair below the design's 840.60 A rms.
name: seed-48V-flux-map
description: Seed 48 V design, maps from its field solution's flux-linkage maps (2D, end winding added).

machine:
  notes: design-motor examples/seed_48V.yaml (N = 2, a = 1), field solution of motor_design.fem.
  pole_pairs: 2
  frame: amplitude_invariant
  R_s_mOhm: 1.1124               # the design's R_s at 100 degC (design.json maps.machine.R_s)
  current_rms_peak_A: 840.5      # i_max = 1188.6 A peak (design: 1188.8 A, 20 A/mm^2)
  current_rms_continuous_A: 252.2  # 6 A/mm^2
  current_density_peak_A_mm2: 20
  speed_max_rpm: 14000
  mass_kg: 23.57
  inertia_kg_m2: 0.004221
  flux_map:
    file: flux_maps/seed_48V_fem.csv
    end_winding_inductance_uH: 0.216   # the analytic end winding (design.json parameters.inductance.end_winding)
  iron:
    steel: M400-50A
    teeth_mass_kg: 4.244
    yoke_mass_kg: 10.781
    B_teeth_T: 1.711
    B_yoke_T: 1.711
    magnetizing_fraction: 0.6233
    source: the seed design's geometry and magnetic circuit (design-motor examples/seed_48V.yaml)

supply:
  dc_voltage_V: 48
  modulation: seed

maps:
  n_speed: 201
  n_torque: 201
  current_densities_A_mm2: [0.5, 1, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20]
