# Ray on this machine, through hydra-ray-launcher (the optional extra: pip install msev[ray]),
# with msev's defaults: no dashboard, and a small object store (a job passes only its config).
# Use: msev run -m hydra/launcher=ray_local seed='range(0,20)'. For an existing Ray cluster use
# the plugin's own config: hydra/launcher=ray hydra.launcher.ray.init.address=auto (docs/sweeps.md).
defaults:
  - ray

ray:
  init:
    include_dashboard: false
    object_store_memory: 100000000   # bytes
