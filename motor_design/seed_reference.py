"""The seed's published numbers that reports compare against (SI units).

Source: the seed dissertation, chapter 3 (Politecnico di Torino, 2017). Table 3.10 is given
in the seed's power-invariant dq frame; the amplitude-invariant values used by this project
are L' = 3/2 L and psi_m = lambda_m (seed-guide erratum 7).
"""

from math import pi, sqrt

RPM = pi / 30

TABLE_3_2_MAX_SPEED = {10: 11026 * RPM, 11: 12129 * RPM, 12: 13232 * RPM, 13: 14334 * RPM}
TABLE_3_3_BASE_SPEED = {10: 3537 * RPM, 11: 3890 * RPM, 12: 4244 * RPM, 13: 4598 * RPM}
TABLE_3_4 = {
    "peak_power": 30e3,
    "ratio": 12,
    "peak_torque": 90.0,
    "nominal_power": 10e3,
    "nominal_torque": 30.0,
    "base_speed": 4244 * RPM,
    "max_speed": 13930 * RPM,
    "torque_at_top_speed": 30.0,
    "max_acceleration": 7.3 / 3.6,  # eq 3.13
}
TABLE_3_8 = {"torque": 90.0, "D_so": 0.164, "D_ro": 0.082, "L": 0.200}
TABLE_3_9 = {"torque": 90.0, "D_so": 0.148, "D_ro": 0.074, "L": 0.200}
TABLE_3_10_SEED_FRAME = {"turns_per_coil": 2, "L_d": 0.017e-3, "L_q": 0.017e-3, "lambda_m": 0.0281}
TABLE_3_10 = {"turns_per_coil": 2, "L_d": 1.5 * 0.017e-3, "L_q": 1.5 * 0.017e-3, "psi_m": 0.0281}
TABLE_3_14 = {
    "dc_voltage": 48.0,
    "pole_pairs": 2,
    "slots": 6,
    "turns_per_coil": 2,
    "D_so": 0.144,
    "D_ro": 0.072,
    "L": 0.200,
    "g": 0.5e-3,
    "base_speed_continuous": 3000 * RPM,
    "max_speed": 14000 * RPM,
    "torque_continuous": 30.0,
    "current_continuous_rms": 251.0,
    "base_speed_transient": 2350 * RPM,
    "torque_transient": 93.0,
    "current_transient_rms": 779.0,
    "R_ph": 0.87e-3,
    "winding_steady_C": 160.0,
    "magnet_steady_C": 72.0,
    "mass": 26.0,
}
TABLE_3_13 = {"power_transient": 31e3, "torque_at_max_speed": 21.0, "shear_stress": 18e3}
PEAK_CURRENT_TRANSIENT = sqrt(2) * 779.0
