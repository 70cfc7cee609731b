# The stand-in C-segment SUV of the seed (chapters 2-4) with the seed's P4 machine.
#
# The seed keeps its vehicle confidential. Mass, road load and wheel inertia are a STAND-IN
# CALIBRATED TO THE SEED (Tables 3.2-3.4: about 30 kW at 40 km/h, 80-90 Nm at ratio 12,
# 30 Nm at 130 km/h), not measured data; the rolling radius 0.300 m is the one Tables 3.3
# and 3.4 imply. Geometry: wheelbase and centre of gravity typical of a front-engined C-SUV
# (60 % of the static load on the front axle), dry asphalt. The motor design spec
# examples/seed_48V.yaml reads its vehicle from this file.
name: c-suv-p4-48V
description: Seed stand-in C-SUV, 1.4 l turbo, 6-speed AMT, 48 V P4 rear machine (seed chapters 2 and 4).

chassis:
  notes: >-
    Stand-in calibrated to seed Tables 3.2-3.4 (mass within the 1400-1600 kg C-class range
    of seed chapter 5; f0 and f2 chosen to give 30 Nm at 130 km/h with ratio 12).
  mass_kg: 1600
  # f2: the aerodynamic drag of a published C-SUV, 0.5 rho CdA with the 2016 Ford Escape's
  # CdA = 0.355 x 3.066 m^2 (NREL FASTSim vehicle database, rho 1.2 kg/m^3): 0.653.
  # f0: 250 N is what seed Table 3.4's 30 N m at 130 km/h needs (28.9 N m here); the Escape's
  # rolling resistance (0.006) at 1600 kg is 94 N, which gives 24.8 N m at 130 km/h but meets
  # the seed's Fig 4.5 better (method 1: NEDC 8.4 Ah, WLTC 7.6 Ah where 250 N gives no size,
  # Artemis 26 Ah). One road load cannot meet both chapters (tests/test_sizing_method1.py).
  road_load_f0_N: 250
  road_load_f1_N_per_mps: 0
  road_load_f2_N_per_mps2: 0.65
  rolling_radius_m: 0.300
  wheel_inertia_kg_m2: 4.0          # four wheels with tyres, 1.0 kg m^2 each (typical 16-17 in)
  wheelbase_m: 2.64
  cg_to_front_axle_m: 1.056         # 60 % of the static load on the front axle
  cg_height_m: 0.60
  tyre_road_friction: 1.0
  brake_split_rear: 0.3             # K_sr (assumed)

rear_axle:
  ratio: 12                         # seed Table 3.4
  efficiency: 0.95                  # reduction + differential (assumed, seed 3.2 uses eta_t)
  motor_map: ../../out/seed_48V/maps.h5  # written by: design-motor examples/seed_48V.yaml -o out/seed_48V

p1f:
  max_torque_Nm: 60
  max_power_kW: 12
  ideal: true                       # seed 2.3: machines lossless for the regeneration study

driver:
  kp_per_s: 1.0
  ki_per_s2: 0.1

battery:
  n_parallel: 5                     # 5 x 4.4 Ah = 22 Ah: the smallest pack with an equilibrium point on all four sizing cycles at SoC0 70 % (p4-vehicle battery-sizing)
  soc_initial_percent: 60
  temperature_C: 25

ems:
  strategy: simple_hybrid           # seed 4.3.2
  max_electric_speed_kmh: 35        # V_max,PE (seed: 20-40 km/h); equilibrium speeds at 22 Ah are 31-40 km/h by cycle
  start_stop: true
  clutch_open_braking: true
  aux_power_W: 0                    # no electrified accessories: the 12 V network keeps its alternator on the FEAD (seed 4.2.3)

coolant_temperature_C: 50           # seed Table 3.11
time_step_s: 0.1
