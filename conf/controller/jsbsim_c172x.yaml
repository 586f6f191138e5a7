# The weights of every controller on JSBSim's Cessna 172 (plant=jsbsim plant.aircraft=c172x), tuned by msev tune under the
# matched-effort protocol (docs/tuning.md, JSBSim's aircraft), for make compare PLANT=jsbsim
# AIRCRAFT=c172x. A shipped preset (msev tune --preset never overwrites it); the command:
#   msev tune pid plant=armax model.order=2 controller.du_max=null controller.W=1.0 controller.S=0.0 controller.U=0.5 samples=200 --trials 1 --jobs 1 --storage /tmp/pytest-of-root/pytest-332/popen-gw1/test_a_shipped_preset_is_never0/s.db --preset jsbsim_c172x --force
# Budget per case and sampler seed: 1 trials, training seeds [0, 1, 2, 3, 4], sampler seeds [0]; see docs/tuning.md.
# Each case's weights: the point of least J of its front (below).
# Studies in /tmp/pytest-of-root/pytest-332/popen-gw1/test_a_shipped_preset_is_never0/s.db: pid-armax-f8a4a7846fd6
state_estimate: predicted
estimator: {forgetting: null, max_trace: null, reset_trace: null}
lqg: {riccati: full}
gmv: {lam: 0.1}
pid: {kp: 0.01, ki: 0.001, kd: 0.01}
W: 1.0
S: 0.0
U: 0.5
du_max: null
project_d: true
denominator_min: null
case_overrides:
  pid:
    pid: {kp: 0.01, ki: 0.001, kd: 0.01}
# front: per tuned case, its Pareto set (the feasible non-dominated trials, pooled over the
# sampler seeds), one row per point: [rms_e, rms_du, J, sampler_seed, trial] = the means over
# the training seeds of the RMS tracking error and of the RMS correction, the mean evaluation
# cost J, and the study's sampler seed and trial number; 4 significant digits. The case's
# weights above are its row of least J (an empty list: no feasible trial, untuned weights
# kept). Not read by any run (docs/tuning.md).
front:
  pid:
  - [4.963, 0.08475, 24.79, 0, 0]
