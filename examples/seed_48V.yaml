# The seed's P4 machine: a 48 V, 4-pole / 6-slot surface-mounted PMSM for the rear axle of a
# C-segment SUV (seed chapter 3, Tables 3.4, 3.7, 3.11 and 3.12).
#
# The seed keeps its vehicle confidential. The vehicle (examples/vehicle/c_suv_p4.yaml) is a
# STAND-IN CALIBRATED TO THE SEED, not measured data: mass, road load and wheel inertia were chosen so that the seed's
# method (eqs 3.1-3.13) on the WLTC gives Table 3.4 (about 30 kW at 40 km/h, 80-90 Nm at
# ratio 12, 30 Nm at 130 km/h, 7.3 km/h/s from 90 Nm). The rolling radius 0.300 m is the
# one Tables 3.3 and 3.4 imply (4244 rpm at 40 km/h and 13930 rpm at 131.3 km/h, ratio 12).
name: seed-p4-48V
description: Seed chapter 3 machine (Tables 3.4, 3.7, 3.11, 3.14) with a calibrated stand-in vehicle.

vehicle:
  from: vehicle/c_suv_p4.yaml       # chassis, road load, wheels, rear-path efficiency: one source
  motor_inertia_estimate_kg_m2: 0.005  # rotor inertia assumed for the requirements, before the motor exists

duty:
  cycle: wltc_seed_variant          # the WLTC whose statistics match seed Table 3.1
  rear_ratio_candidates: [10, 11, 12, 13]   # seed Tables 3.2, 3.3
  rear_ratio: 12                    # seed Table 3.4
  max_electric_speed_kmh: 40        # V_max,PE, seed 3.2.1
  hill_start_grade_percent: 15      # seed 3.2.1
  hill_start_acceleration_kmh_s: 1
  top_speed_check_kmh: 130          # seed eq 3.12
  time_0_50_max_s: 10               # seed 3.2.1
  nominal_power_fraction: 0.3333333333333333   # seed: nominal power is one third of peak

motor:
  topology: spm
  poles: 4                          # seed Table 3.7
  slots: 6
  phases: 3
  magnet: NdFeB-seed                # seed Table 3.6
  steel: M400-50A
  conductor: copper
  current_density_peak_A_mm2: 20    # seed Table 3.7 (liquid cooled)
  current_density_continuous_A_mm2: 6   # seed 3.3 ("nominal current density 6 A/mm^2")
  stack_length_mm: 200              # seed Tables 3.8 and 3.14
  rotor_to_stator_radius_ratio: 0.5 # seed Table 3.7
  air_gap_mm: 0.5
  magnet_fraction: 0.9
  # Not in the seed, which counts no magnet loss (3.6.2). Magnets cut into 4 pieces across the
  # pole (13 mm, below the 16 mm skin depth of the 4-pole-pair slot harmonic at 14,000 rpm)
  # and 10 along the 200 mm stack, as concentrated-winding SPM rotors at these speeds usually
  # are; 1 and 1 (one block per pole) raise the magnet-loss estimate about 2.5 times.
  magnet_segments_circumferential: 4
  magnet_segments_axial: 10
  packing_factor: 0.4
  stacking_factor: 0.95
  slot_opening_mm: 2
  # The seed leaves alpha_sd blank in Table 3.7. 0.1 is chosen so that the seed's final
  # machine (Table 3.14: D_so 144 mm, D_ro 72 mm, N = 2) carries 779 A rms at 20 A/mm^2 as
  # the seed says (we get 791 A); with it the Hanselman procedure gives D_ro = 74 mm for
  # 90 Nm, where Table 3.8 says 82 mm (see tests/test_sizing.py for the argument).
  shoe_depth_fraction: 0.1
  permeance_coefficient: 5          # seed eq 3.37: l_m = 5 g = 2.5 mm
  design_torque_Nm: 90              # seed Table 3.4 rounds the requirement up to 90 Nm
  turns_per_coil: 2                 # seed Table 3.10 / 3.14; remove to let N be chosen
  optimise_magnet_length: true      # seed eq 3.88
  resistance_temperature_C: 20

supply:
  dc_voltage_V: 48
  modulation: seed                  # the seed's convention, (V_DC/2)/sqrt(3/2) = 19.6 V peak

maps:
  speed_max_rpm: 14000              # seed Table 3.14
  copper_temperature_C: 100         # losses, DC current and efficiency with a warm winding (assumed)

cooling:                            # seed Tables 3.11 and 3.12
  coolant_inlet_C: 50
  coolant_flow_l_min: 30
  ambient_air_C: 50
  winding_limit_C: 180
  magnet_limit_C: 100
  # The seed's Motor-CAD analysis counts Joule and iron loss only (seed 3.6.2). Here the
  # magnet eddy loss of the stator MMF harmonics is estimated (for the segments above, an
  # upper estimate); it is in the map file's p_loss, DC current and efficiency, and the
  # report also gives the seed comparison without it. Set none to leave it out.
  magnet_loss_model: harmonic_estimate

fem:                                # the 2D finite-element check: design-motor --fem (about a minute)
  enabled: false
  seed_reference: true              # also the seed's Table 3.14 machine beside its Table 3.10 (COMSOL)
