# The weights of every controller on JSBSim's F-16 (plant=jsbsim plant.aircraft=f16), tuned by msev tune under the
# matched-effort protocol (docs/tuning.md, JSBSim's aircraft), for make compare PLANT=jsbsim
# AIRCRAFT=f16. A shipped preset (msev tune --preset never overwrites it); the command:
#   msev tune adaptive fixed lqg lqg_fixed gmv gmv_fixed pid plant=jsbsim plant.aircraft=f16 controller.du_max=0.1 --trials 40 --seeds 0-1 --sampler-seed 0,1 --jobs 1 --preset jsbsim_f16 --force
# Budget per case and sampler seed: 40 trials, training seeds [0, 1], sampler seeds [0, 1]; see docs/tuning.md.
# Each case's weights: the point of least J of its front (below).
# Studies (each sampler seed one, in the tuner's --storage): adaptive-jsbsim-f16-6c69a8613e09, adaptive-jsbsim-f16-22c1cde3e9ca, fixed-jsbsim-f16-d22f0e75cfb6, fixed-jsbsim-f16-b8179899edce, lqg-jsbsim-f16-43537ad16036, lqg-jsbsim-f16-e9328e7d6ae2, lqg_fixed-jsbsim-f16-3a35e094bc82, lqg_fixed-jsbsim-f16-a0d4a9964a62, gmv-jsbsim-f16-d4f706dae66e, gmv-jsbsim-f16-c3a72637cf53, gmv_fixed-jsbsim-f16-29cbb9bde524, gmv_fixed-jsbsim-f16-bd9eea0e1763, pid-jsbsim-f16-ec7ce2f42920, pid-jsbsim-f16-c5ce50390b94
# The matched-effort protocol on the f16 (docs/tuning.md, JSBSim's aircraft): the same budget for
# every tunable case, du_max a tenth of the command's travel (not tuned). lqg_fixed, gmv and
# gmv_fixed had no feasible trial (their untuned settings kept: relays on the bound). The tuning's
# spread (least J, max/min over the sampler seeds): adaptive 1.30, fixed 1.50, lqg 1.36, pid 4.03:
# the PID's three gains are not converged at this budget.
state_estimate: predicted
estimator: {forgetting: null, max_trace: null, reset_trace: null}
lqg: {riccati: full}
gmv: {lam: 0.1}
pid: {kp: 0.01, ki: 0.001, kd: 0.01}
W: 0.007265
S: 0.7971
U: 92.37
du_max: 0.1
project_d: true
denominator_min: null
case_overrides:
  fixed: {W: 9.495314057269266e-05, U: 1.0, S: 0.0007679917172072058}
  adaptive: {W: 0.0002779170204913688, U: 1.0, S: 0.004476749980089817}
  lqg: {W: 9.541704242701841e-06, U: 1.0, S: 0.0024910476011873765}
  pid:
    pid: {kp: 0.00019685703999896287, ki: 3.466281066314826, kd: 0.0004162379724131277}
# front: per tuned case, its Pareto set (the feasible non-dominated trials, pooled over the
# sampler seeds), one row per point: [rms_e, rms_du, J, sampler_seed, trial] = the means over
# the training seeds of the RMS tracking error and of the RMS correction, the mean evaluation
# cost J, and the study's sampler seed and trial number; 4 significant digits. The case's
# weights above are its row of least J (an empty list: no feasible trial, untuned weights
# kept). Not read by any run (docs/tuning.md).
front:
  adaptive:
  - [19.48, 0.02912, 419.2, 1, 27]
  - [22.55, 0.02264, 545.9, 1, 36]
  - [22.58, 0.02144, 527.2, 1, 31]
  - [22.93, 0.02103, 544.0, 0, 5]
  - [23.4, 0.02087, 565.7, 1, 19]
  - [29.12, 0.01915, 902.2, 0, 36]
  - [31.9, 0.0191, 1035.0, 1, 33]
  - [32.15, 0.0185, 1121.0, 1, 22]
  - [32.65, 0.01841, 1156.0, 0, 20]
  - [32.97, 0.01828, 1174.0, 1, 32]
  - [33.54, 0.01822, 1220.0, 1, 30]
  - [41.05, 0.01754, 1836.0, 1, 6]
  - [55.83, 0.01653, 3163.0, 1, 21]
  - [68.18, 0.01616, 4662.0, 1, 17]
  - [108.7, 0.007872, 11820.0, 0, 26]
  - [110.3, 0.007766, 12190.0, 0, 24]
  - [110.5, 0.007755, 12250.0, 0, 22]
  - [115.8, 0.007578, 13630.0, 0, 30]
  - [130.1, 0.007448, 17480.0, 0, 38]
  - [156.3, 0.007311, 25280.0, 1, 39]
  - [229.7, 0.006935, 54440.0, 0, 32]
  - [371.5, 0.006263, 141100.0, 0, 15]
  - [643.8, 0.005009, 418900.0, 0, 21]
  - [1206.0, 0.002286, 1456000.0, 0, 31]
  fixed:
  - [45.49, 0.02814, 2134.0, 0, 31]
  - [56.59, 0.01204, 3211.0, 1, 33]
  - [211.5, 0.007404, 44740.0, 0, 30]
  - [533.8, 0.006259, 285000.0, 1, 16]
  - [837.6, 0.004286, 701600.0, 0, 15]
  - [1268.0, 0.002083, 1609000.0, 0, 13]
  - [1326.0, 0.002003, 1757000.0, 1, 25]
  - [1464.0, 0.001312, 2142000.0, 1, 24]
  - [1513.0, 0.00105, 2290000.0, 0, 25]
  - [1519.0, 0.000994, 2307000.0, 0, 26]
  - [1619.0, 0.0001642, 2621000.0, 0, 39]
  - [1637.0, 9.611e-05, 2680000.0, 1, 10]
  - [1643.0, 8.81e-05, 2700000.0, 1, 11]
  lqg:
  - [20.28, 0.02972, 441.6, 1, 31]
  - [23.93, 0.02661, 599.8, 0, 16]
  - [25.78, 0.02414, 680.9, 1, 14]
  - [33.15, 0.02053, 1111.0, 0, 1]
  - [36.54, 0.02009, 1347.0, 1, 26]
  - [44.68, 0.02004, 2009.0, 0, 36]
  - [46.7, 0.02003, 2193.0, 1, 17]
  - [51.12, 0.01988, 2625.0, 0, 22]
  - [53.67, 0.01947, 2891.0, 1, 7]
  - [58.99, 0.01947, 3490.0, 0, 6]
  - [65.27, 0.0193, 4275.0, 1, 33]
  - [75.14, 0.01882, 5660.0, 1, 25]
  - [81.45, 0.01865, 6663.0, 0, 19]
  lqg_fixed: []
  gmv: []
  gmv_fixed: []
  pid:
  - [39.74, 0.01237, 1587.0, 0, 39]
  - [66.33, 0.008366, 4403.0, 0, 34]
  - [67.42, 0.008083, 4548.0, 0, 33]
  - [84.49, 0.008046, 7141.0, 0, 38]
  - [134.0, 0.00773, 17950.0, 0, 36]
  - [153.1, 0.007656, 23450.0, 0, 35]
  - [167.7, 0.007572, 28120.0, 1, 35]
  - [186.7, 0.007468, 34860.0, 0, 32]
  - [207.7, 0.007334, 43160.0, 0, 23]
  - [213.2, 0.007286, 45440.0, 0, 31]
  - [230.6, 0.007193, 53200.0, 1, 29]
  - [231.6, 0.007188, 53620.0, 0, 25]
  - [236.7, 0.007161, 56050.0, 1, 25]
  - [254.7, 0.007099, 64890.0, 1, 28]
  - [325.1, 0.006704, 105700.0, 1, 27]
  - [525.7, 0.005755, 276400.0, 1, 26]
  - [536.6, 0.005736, 287900.0, 1, 34]
  - [550.9, 0.005636, 303500.0, 1, 31]
