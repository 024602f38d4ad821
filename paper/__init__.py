"""The paper's parameter values, in one place: Madeiras et al., Drones 2024, 8(4), 163,
Section 5 ("Simulation Results") and Table 1.

The models' defaults, the FMUs' start values and the reports all take them from here, so
that a value is written once. Conventions as in docs/ERRATA.md: NED-like inertial frame
(z down, gravity +g e3), scalar-last quaternions, body-frame torques and rates.

This module is bundled inside every FMU: it imports nothing.
"""

# -- the vehicle (Section 5) ------------------------------------------------------------
#: mass, kg
M = 0.55
#: inertia, kg m^2: J = diag(2.2, 2.9, 5.3) 1e-3
J_DIAG = (2.2e-3, 2.9e-3, 5.3e-3)
J = ((J_DIAG[0], 0.0, 0.0), (0.0, J_DIAG[1], 0.0), (0.0, 0.0, J_DIAG[2]))
#: gravitational acceleration, m/s^2 (the paper does not state it; the standard value)
G = 9.81
#: thrust bound, N; k_min = T_max/m - g ~ 2.008 m/s^2 (48)
T_MAX = 6.5

# -- the position law (Section 3.2, Table 1) --------------------------------------------
#: weights of the LQR cost (56): position, velocity, integral
Q1, Q2, Q3 = 93.0, 20.0, 0.1
#: share of k_min for the feedback saturation in (45); eps2 = 1 - eps1
EPS1 = 0.8
#: exponent of the smooth saturation (44)
P = 30.0

# -- the attitude law (Section 4, Table 1) ----------------------------------------------
#: LQR weights of (78) per body axis: quaternion error, rate error, quaternion integral, input
Q_Q = (1e-2, 1e-2, 1e-2)
Q_W = (5.5, 5.5, 5.5)
Q_QI = (1.0, 1.0, 1.0)
R_Q = (1e-4, 1e-4, 8e-4)
#: backstepping coupling gain k1 of (66)
K1 = 0.02

# -- the reference (Section 5) ------------------------------------------------------------
#: natural frequency of the reference filter, Hz (a 2 Hz low-pass filter in the paper)
F_N = 2.0
#: the lemniscate (81) starts from the hover point p_d(0) = [-1, -1, -0.8] m (0.8 m up)
P0_LEMNISCATE = (-1.0, -1.0, -0.8)

# -- the robustness comparisons (Section 5, Figures 11-12) --------------------------------
#: k_min = 3 m/s^2 there, i.e. T_max = m (g + 3), and eps2 k_min = 1 m/s^2
K_MIN_ROBUSTNESS = 3.0
