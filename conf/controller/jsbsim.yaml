# The weights of a JSBSim aircraft: its preset's (plant.presets.<preset>.controller in
# conf/plant/jsbsim.yaml, which selects this file). controller.U=... still wins; so does
# controller=paper. See docs/aircraft.md (JSBSim) and docs/tuning.md.
W: ${plant.presets.${plant.preset}.controller.W}
S: ${plant.presets.${plant.preset}.controller.S}
U: ${plant.presets.${plant.preset}.controller.U}
du_max: ${plant.presets.${plant.preset}.controller.du_max}
project_d: true
denominator_min: null
case_overrides: ${plant.presets.${plant.preset}.controller.case_overrides}
