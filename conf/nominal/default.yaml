# The nominal control of eq. (31): receding-horizon search for the elevator held over N samples.
# The horizon N is the top-level key `horizon`; docs/nominal.md explains every key and its effect.
method: bounded        # bounded: Brent; secant: bounded secant (faster); nelder-mead: the paper's
bounds: [-0.25, 0.25]  # elevator bounds (rad), |delta_E| <= 0.25
xatol: 1.0e-5          # tolerance on delta_E (rad), every method
fatol: 1.0e-6          # Nelder-Mead only: spread of the cost over the simplex (m^2)
maxiter: 200           # evaluations (bounded, secant) / iterations (Nelder-Mead) of one search
window: 0.01           # bounded: half-width (rad) of the warm-start bracket at the previous solution
simplex_step: 0.01     # nelder-mead: width (rad) of the initial simplex at the previous solution
snap: 1.0e-3           # a solution within this (rad) of a bound is compared with the bound itself
n_sub: null            # steps of the plant's integrator per sample of the prediction (null: the
                       # plant's own, 5 DOP853 steps on the Aerosonde)
infeasible_run: 20     # consecutive samples on a bound or domain-limited (10 s) flag infeasibility
on_infeasible: warn    # "warn": record a warning in the log; "error": stop with an error
