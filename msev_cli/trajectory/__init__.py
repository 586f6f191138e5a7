"""The nominal trajectory Z_nom in the vertical (X, Z) plane, Fig. 3.

A trajectory is a handful of waypoints ``(X, h)``: ``X`` is the north (Earth-axis) distance in metres and
``h`` the altitude in metres above the origin, positive up. The Earth axes are NED, so the nominal
coordinate that eq. (31) tracks is ``Z_nom = -h``.

Between the waypoints the altitude is a monotone piecewise-cubic Hermite interpolant (PCHIP, Fritsch and
Carlson). The slopes at the first and last waypoint are set to zero, so the profile starts and ends in
level flight, and beyond the end waypoints the altitude is held constant; the curve stays C¹ everywhere.
Where a waypoint has a level neighbour, PCHIP gives it a zero slope, so a ramp between two level
segments is a smooth cubic S-curve whose steepest slope is 1.5 times the mean slope of the ramp.

Along what is ``Z_nom`` evaluated? With ``along: x`` (the default) the trajectory is a path in the (X, Z)
plane and ``Z_nom`` is evaluated at the aircraft's own ``X``: ``Z_nom(X(t))``. This is the reading of
Fig. 3 (a profile over X), and it does not depend on how fast the aircraft flies along the path; the
thrust rule holds the airspeed only approximately in climbs and descents. With ``along: time`` the path
is run through at the constant trim airspeed: ``Z_nom(t) = Z_path(X0 + V t)``.

The configuration section (``conf/trajectory/*.yaml``)::

    name: paper
    kind: waypoints
    along: x                # or "time"
    waypoints:              # [X north (m), altitude h (m)], X strictly increasing
      - [0.0, 100.0]
      - [2000.0, 100.0]
    airspeed: 25.0          # trim airspeed (m/s) of the initial state
    altitude0: 100.0        # altitude (m) of the initial state; the aircraft starts at X = first X
    samples: 1200           # default number of samples K for this trajectory

The package's modules: :mod:`~msev_cli.trajectory.settings` (the configuration section and its
rules, without numba or SciPy) and :mod:`~msev_cli.trajectory.path` (the :class:`Trajectory`:
the interpolant, its compiled evaluation for eq. (31), the initial state). The names below are
loaded when first used, so that ``from msev_cli.trajectory import validate`` loads neither numba
nor SciPy.

``Trajectory.from_config`` trusts its section: validate it first (the run schema does, once), or
use :func:`load`, which validates::

    from msev_cli import trajectory
    traj = trajectory.load("paper")                                # conf/trajectory/paper.yaml
    traj = trajectory.load("short", along="time")                  # with a key replaced
    traj = trajectory.Trajectory.from_config(trajectory.validate(section))
"""

from ..lazy import lazy_namespace

_HOMES = {
    "ALONG": "settings",
    "load_config": "settings",
    "validate": "settings",
    "Trajectory": "path",
    "load": "path",
}


__all__, __getattr__, __dir__ = lazy_namespace(__name__, _HOMES)
