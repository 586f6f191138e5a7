# A payload released halfway through the default run (600 s: 1200 samples x 0.5 s).
#
# The value: 5 % of the mass, 0.56 kg of the true aircraft's 11.11 kg (the model's 11.0 kg x the
# mismatch's 1.01), dropped at t = 300 s; the inertias drop with it (inertia proportional to the
# mass at fixed geometry; docs/aircraft.md, scenario events). The Aerosonde's airframe of Beard &
# McLain weighs 11.0 kg (the book's companion code); the aircraft flies at 13-14 kg (the Mark 2,
# Aerosonde's own specifications, quoted at http://www.tomw.net.au/travel/ara/), 13.1 kg
# (physicsworld.com, 14 Aug 1998) and 14.5 kg (Flight International, AAI's Aerosonde), so fuel and
# payload are 2-3.5 kg: half a kilogram (a sonde, a camera, a sample) is a payload it carries.
#
# Why not more: the lighter aircraft holds its height only if the elevator gives it less lift,
# and the correction's authority is controller.du_max = 0.025 rad. At the 25 m/s trim a drop
# to 0.95 needs 0.013 rad more elevator, 0.91 (1 kg) 0.024 rad and 0.82 (2 kg) 0.053 rad (the
# trim of the model with the drop); measured on seed 0, every law climbs away with 0.91 (RMS e
# above 100 m) and 0.82 (over 700 m within 90 s), so those drops compare no law with another.
#
# On plant=jsbsim (docs/aircraft.md, Scenario events on JSBSim): 5 % of the truth is 57 kg of the
# c172x's 1136 kg (about a passenger) and 473 kg of the f16's 9451 kg (about a 1000 lb store); the
# whole inertia tensor drops with it. Extra elevator command at the trim: +0.010 (c172x, du_max
# 0.05) and +0.002 (f16, du_max 0.029).
name: payload_drop
events:
  - {t: 300.0, mass_scale: 0.95}
