"""Plant kind ``armax``: the known linear ARMAX test plant, A y = B u + D e, whose parameters the
estimator of eq. (12) should converge to (:mod:`.loop`). Nothing is imported here."""
