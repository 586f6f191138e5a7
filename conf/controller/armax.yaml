# The weights of the known linear test plants (plant=armax, plant=armax_nmp select this preset):
# msev's MSEV weights before the Aerosonde's were tuned per case, kept for the test plants, whose
# tests set the weights they need. Every case uses them (no case_overrides).
W: 0.01            # scalar: W = diag{W, 0, ..., 0}; or an explicit list of n diagonal entries
S: 0.02            # scalar: S = S * [1, ..., 1]^T; or an explicit list of length n
U: 10.0            # input weight, > 0 (the paper's 1000 gives a very weak loop on this airframe)
du_max: 0.1        # rad, bound on the correction |du|
project_d: true    # project D-hat onto stable polynomials before the predictor uses it
denominator_min: null  # safeguard (off): zero the gain when the eq. (3b) denominator falls below
