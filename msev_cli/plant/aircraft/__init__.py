"""Plant kind ``aircraft``: the nonlinear 6-DOF aircraft of eqs. (14)–(28), as corrected, with the
state order of eq. (29) and the inputs of eq. (30) (default airframe: the Aerosonde UAV).

Modules, from the equations up: :mod:`.params` (the parameter vector's layout),
:mod:`.rigid_body` (the flat-Earth rigid-body equations), :mod:`.aerosonde` (the airframe's
forces and moments), :mod:`.jit` (how the kernels are compiled), :mod:`.dop853_tableau` and
:mod:`.integrate` (one sampling period, compiled), :mod:`.trim`, :mod:`.linearize`,
:mod:`.numpy_model` (the same right-hand side in plain NumPy, for the tests), :mod:`.model` (the
:class:`~msev_cli.plant.aircraft.model.Aircraft` object), :mod:`.config` (its configuration
section), :mod:`.nominal_kernels` and :mod:`.nominal` (the compiled search of eq. (31)) and
:mod:`.loop` (the loop plant of Fig. 1). Nothing is imported here: validating a configuration
loads neither numba nor SciPy.
"""
