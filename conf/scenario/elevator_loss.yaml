# A damaged elevator halfway through the default run (600 s: 1200 samples x 0.5 s).
#
# The value: from t = 300 s the elevator's deflection has 0.8 of its effect (C_L_delta_e,
# C_D_delta_e and C_m_delta_e x 0.8; the servo and its bound unchanged; docs/aircraft.md, scenario
# events): a fifth of the surface lost or ineffective, e.g. a torn or delaminated skin, or a
# trailing-edge section broken off in a hard landing of an earlier flight.
#
# Why not more: the Aerosonde trims at 25 m/s with delta_e = -0.128 rad; with 0.8 of the effect it
# needs -0.160 rad, 0.032 rad more, already beyond the correction's authority
# controller.du_max = 0.025 rad, which leaves a steady offset (measured on seed 0: the tracking
# bias +3.3 m adaptive, +6.0 m fixed). With 0.7 it needs 0.055 rad more and every law descends
# away (RMS e near 200 m); with 0.5 the trim needs -0.255 rad, beyond the elevator's own bound of
# 0.25 rad (plant.saturation): no law could hold the aircraft level.
#
# On plant=jsbsim (docs/aircraft.md, Scenario events on JSBSim): the aerodynamics read the
# elevator's position x 0.8, the FCS and the actuator unchanged. The c172x's trimmed surface goes
# from 0.067 to 0.083 rad (extra command +0.042 of du_max 0.05); the f16's tables take the
# effective deflection 0.8 x delta_h, and its fly-by-wire law moves the surface itself (-0.014 to
# -0.017 rad; extra command -0.006 of du_max 0.029).
name: elevator_loss
events:
  - {t: 300.0, elevator_effectiveness: 0.8}
