"""Plant kind ``jsbsim``: an aircraft of the JSBSim flight-dynamics engine flown through msev's
pipeline. The only place in msev that imports :mod:`jsbsim`.

Modules: :mod:`.config` (the section and the aircraft presets, found without importing jsbsim),
:mod:`.fdm` (a sanitised FGFDMExec, the state of eq. (29), trim and forked predictions),
:mod:`.linearize` (central differences of its state derivative, for Fig. 14), :mod:`.fork` (work
on a forked copy), :mod:`.units`,
:mod:`.nominal` (eq. (31) on forked copies), :mod:`.prior` (the prior model identified on the
model aircraft), :mod:`.scenario` (a scenario's events on the truth) and :mod:`.loop` (the loop
plant of Fig. 1). Nothing is imported here.
"""
