# No events: the true plant stays as it starts (the `mismatch` or `truth`) for the whole run.
# A scenario is a name and a list of events, each applied to the TRUE plant only, from the first
# sample at or after its time t on (docs/config.md, scenario):
#   msev run scenario=payload_drop
#   msev run plant=armax 'scenario.events=[{t:600.0,b:[0.8,0.3]}]' scenario.name=b_jump
#   msev run plant=jsbsim scenario=elevator_loss   # the same files on JSBSim (docs/aircraft.md)
name: calm
events: []
