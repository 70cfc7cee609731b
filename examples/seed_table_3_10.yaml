# The seed's optimised machine given directly by its parameters (seed Table 3.10, with the
# resistance, currents and speed of Table 3.14), for users who have a motor and no design.
# Table 3.10 is in the seed's power-invariant dq frame: frame: seed_power_invariant makes the
# toolkit multiply L_d, L_q by 3/2 (psi_m is unchanged; seed-guide erratum 7).
name: seed-table-3-10
description: Seed Table 3.10 machine (48 V, 4 poles, 6 slots, N = 2), maps only.

machine:
  notes: Seed Tables 3.10 and 3.14; no iron data in the seed, so no iron loss.
  pole_pairs: 2
  frame: seed_power_invariant
  R_s_mOhm: 0.87                 # Table 3.14
  L_d_uH: 17                     # Table 3.10: 0.017 mH
  L_q_uH: 17
  psi_m_mWb: 28.1                # Table 3.10: 0.0281 Wb
  current_rms_peak_A: 779        # Table 3.14, transient
  current_rms_continuous_A: 251  # Table 3.14, continuous
  current_density_peak_A_mm2: 20 # Table 3.7
  speed_max_rpm: 14000           # Table 3.14
  mass_kg: 26                    # Table 3.14 (Motor-CAD)

supply:
  dc_voltage_V: 48
  modulation: seed               # (V_DC/2)/sqrt(3/2) = 19.6 V peak phase voltage

maps:
  n_speed: 201
  n_torque: 201
  current_densities_A_mm2: [0.5, 1, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20]   # seed Fig 3.23

cooling:                         # seed Tables 3.11 and 3.12
  coolant_inlet_C: 50
  coolant_flow_l_min: 30
  ambient_air_C: 50
  winding_limit_C: 180
  magnet_limit_C: 100
