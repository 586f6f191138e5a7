# The MSEV weights of a grid sweep for the adaptive case alone (bench/tune_weights.py, results in
# docs/model.md): msev's default before every controller was tuned with the same budget
# (conf/controller/aerosonde.yaml, docs/tuning.md). Every case uses these weights.
W: 0.01            # scalar: W = diag{W, 0, ..., 0}; or an explicit list of n diagonal entries
S: 0.02            # scalar: S = S * [1, ..., 1]^T; or an explicit list of length n
U: 10.0            # input weight, > 0 (the paper's 1000 gives a very weak loop on this airframe)
du_max: 0.1        # rad, bound on the correction |du|
project_d: true    # project D-hat onto stable polynomials before the predictor uses it
denominator_min: null  # safeguard (off): zero the gain when the eq. (3b) denominator falls below
