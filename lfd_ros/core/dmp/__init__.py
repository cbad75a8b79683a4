r"""Discrete Dynamic Movement Primitives (joint space and Cartesian).

Notation (as in the paper [1]_ and movement_primitives):

- ``y`` position (n_dims), ``yd`` velocity, ``ydd`` acceleration, ``z = tau * yd``;
- ``g`` goal, ``y0`` start, ``tau`` temporal scaling (the movement's duration);
- ``x`` phase, from 1 down to ``exp(-alpha_x)`` at ``t = tau``;
- ``alpha_z``, ``beta_z = alpha_z / 4`` (critical damping), ``alpha_x``;
- ``weights_`` the learned forcing-term weights, shape (n_basis, n_dims).

Transformation and canonical systems, Eqs. (1)-(3) of [1]_:

.. math::

    \tau \dot z = \alpha_z (\beta_z (g - y) - z) + f(x), \quad \tau \dot y = z, \quad
    \tau \dot x = -\alpha_x x.

Modules: :mod:`.basis` (Eqs. (4), (5), (8)), :mod:`.discrete` (joint-space DMP, Eqs. (6)-(7)),
:mod:`.integrators` (exact vectorized rollout and step integrators), :mod:`.quaternion`
(quaternion algebra and logarithm), :mod:`.cartesian` (position + orientation DMP),
:mod:`.coupling` (phase stopping, Eq. (9); goal switching, Eq. (10); obstacle avoidance).

References
----------
.. [1] Task learning through teleoperation (the project's paper), Sec. II-B.
.. [2] A. J. Ijspeert, J. Nakanishi, H. Hoffmann, P. Pastor, S. Schaal, "Dynamical movement
   primitives: learning attractor models for motor behaviors", Neural Computation 25(2), 2013.
.. [3] A. Ude, B. Nemec, T. Petric, J. Morimoto, "Orientation in Cartesian space dynamic movement
   primitives", ICRA 2014.
.. [4] M. Saveriano, F. J. Abu-Dakka, A. Kramberger, L. Peternel, "Dynamic movement primitives in
   robotics: a tutorial survey", IJRR 42(13), 2023.
"""

from lfd_ros.core.dmp.basis import BasisFunctions
from lfd_ros.core.dmp.cartesian import CartesianDMP
from lfd_ros.core.dmp.coupling import GoalSwitching, ObstacleAvoidance, PhaseStopping
from lfd_ros.core.dmp.discrete import DMP, DMPState, Trajectory
from lfd_ros.core.dmp.errors import DMPError, NotFittedError

__all__ = ['DMP', 'BasisFunctions', 'CartesianDMP', 'DMPError', 'DMPState', 'GoalSwitching',
           'NotFittedError', 'ObstacleAvoidance', 'PhaseStopping', 'Trajectory']
