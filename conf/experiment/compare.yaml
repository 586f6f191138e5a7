# @package _global_
# The paper's comparison done fairly (docs/tuning.md): every controller with its own tuned weights
# (the default controller preset holds them, one case_overrides entry per case) on the held-out
# seeds 100-119, which no tuning used (tuning uses seeds 0-4).
#
#   msev run -m +experiment=compare       # 20 jobs into runs/compare/seed=<s>/log.h5
#   msev report runs/compare              # the comparison tables and figures
#
# `make compare` does both, with the jobs in parallel on every core.
cases: [adaptive, fixed, lqg, lqg_fixed, gmv, gmv_fixed, mv, pid, open_loop]

hydra:
  sweeper:
    params:
      seed: range(100,120)
  sweep:
    dir: runs/compare
    subdir: seed=${seed}
