# A different machine for the same car: 12 slots / 10 poles tooth-coil SPM on a 400 V
# DC link with space-vector modulation, stack length from L/D_ro, turns chosen by the
# base-speed rule. Vehicle and duty as in seed_48V.yaml (stand-in calibrated to the seed).
name: p4-400V-12s10p
description: 12-slot / 10-pole SPM on 400 V (SVPWM), same vehicle and duty as the seed machine.

vehicle:
  notes: Stand-in calibrated to seed Tables 3.2-3.4 (as in seed_48V.yaml).
  mass_kg: 1600
  road_load_f0_N: 250
  road_load_f1_N_per_mps: 0
  road_load_f2_N_per_mps2: 0.65
  rolling_radius_m: 0.300
  wheel_inertia_kg_m2: 4.0
  motor_inertia_estimate_kg_m2: 0.005
  rear_transmission_efficiency: 0.95

duty:
  cycle: wltc_class3b
  rear_ratio_candidates: [10, 11, 12, 13]
  rear_ratio: 12
  max_electric_speed_kmh: 40
  hill_start_grade_percent: 15
  hill_start_acceleration_kmh_s: 1
  top_speed_check_kmh: 130
  time_0_50_max_s: 10

motor:
  topology: spm
  poles: 10
  slots: 12
  magnet: NdFeB-seed
  steel: M400-50A
  current_density_peak_A_mm2: 15
  current_density_continuous_A_mm2: 5
  length_to_diameter: 1.5
  rotor_to_stator_radius_ratio: 0.6
  air_gap_mm: 0.7
  magnet_fraction: 0.85
  packing_factor: 0.45
  stacking_factor: 0.95
  slot_opening_mm: 2.5
  shoe_depth_fraction: 0.3
  permeance_coefficient: 5
  optimise_magnet_length: false
  resistance_temperature_C: 20

supply:
  dc_voltage_V: 400
  modulation: svpwm

cooling:
  coolant_inlet_C: 65
  coolant_flow_l_min: 10
  ambient_air_C: 50
  winding_limit_C: 180
  magnet_limit_C: 120
