# The centre of gravity moves aft halfway through the default run (600 s: 1200 samples x 0.5 s).
#
# The value: 5 mm aft (cg_shift [-0.005, 0, 0] m, body axes x forward) at t = 300 s: 2.6 % of the
# Aerosonde's 0.19 m mean chord (c = 0.18994 m, Beard & McLain), what 0.5 kg of equipment or fuel
# sliding 11 cm aft in the 11.1 kg aircraft does. The moments are then taken about the new CG,
# M - r x F (docs/aircraft.md, scenario events): the lift, now 5 mm ahead of the CG, pitches the
# nose up. The static margin, -C_m_alpha / C_L_alpha = 0.49 chords, shrinks by 0.026: the
# aircraft stays very stable.
#
# Why not more: at the 25 m/s trim each mm aft needs 2.8 mrad more (nose-down) elevator, so 9 mm
# (4.7 % of the chord) already needs more than the correction's authority controller.du_max =
# 0.025 rad; measured on seed 0 with 8 mm, every law climbs away (RMS e above 70 m).
#
# On plant=jsbsim (docs/aircraft.md, Scenario events on JSBSim): the same 5 mm is 0.34 % of the
# c172x's 1.49 m chord (extra elevator command +0.004, du_max 0.05) and 0.15 % of the f16's
# 3.45 m (+0.001, du_max 0.029): mild there; the mass and the inertia about the CG are kept.
name: cg_shift
events:
  - {t: 300.0, cg_shift: [-0.005, 0.0, 0.0]}
