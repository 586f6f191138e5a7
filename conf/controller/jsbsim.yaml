# The weights of a JSBSim aircraft: its preset's (plant.presets.<preset>.controller in
# conf/plant/jsbsim.yaml, which selects this file). controller.U=... still wins; so does
# controller=paper. See docs/aircraft.md (JSBSim) and docs/tuning.md. (oc.select takes the path
# as a string, so that an aircraft named by a number, plant.aircraft=737, is found; a preset
# that does not exist falls back to the c172x's here, and plant.preset is refused by its owner.)
W: ${oc.select:'plant.presets.${plant.preset}.controller.W',${plant.presets.c172x.controller.W}}
S: ${oc.select:'plant.presets.${plant.preset}.controller.S',${plant.presets.c172x.controller.S}}
U: ${oc.select:'plant.presets.${plant.preset}.controller.U',${plant.presets.c172x.controller.U}}
du_max: ${oc.select:'plant.presets.${plant.preset}.controller.du_max',${plant.presets.c172x.controller.du_max}}
project_d: true
denominator_min: null
case_overrides: ${oc.select:'plant.presets.${plant.preset}.controller.case_overrides',${plant.presets.c172x.controller.case_overrides}}
