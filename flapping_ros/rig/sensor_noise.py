"""A force sensor's white noise and bias, added to the rig's published wrenches (no ROS).

The live rig's physics (:mod:`flapping_ros.rig.engine`) computes the exact lift and drag of eq. 2.3;
a real force sensor reports them with noise and an offset. :func:`measured_forces` turns the
exact forces of one state into what the rig publishes:

* each of the four in-plane force components (lift x, lift z, drag x, drag z) [N] gets
  ``bias + std * z_k``, with ``z = numpy.random.default_rng([seed, steps]).standard_normal(4)``
  (in that order), ``steps`` being the state's physics step count since the rig started;
* the total aerodynamic force is the sum of the two measured forces, so ``aero = lift + drag``
  holds for the published values (its components carry a bias ``2 bias`` and a standard
  deviation ``sqrt(2) std``);
* the y components (out of the plate's plane) and the torques are not touched (they stay 0).

The noise is white (independent between states, and between components) and a pure function
of (seed, step count): a re-run with the same seed gives the same noise on every stamp it
publishes, whatever its publish rate, real-time factor or catch-up after a stall. With
``std = 0`` no random number is drawn.
"""
import numpy as np

#: Components that carry noise and bias, in the order of the standard normal draws.
NOISY_COMPONENTS = ('lift x', 'lift z', 'drag x', 'drag z')


def standard_draws(seed, steps):
    """The four standard normal draws z of the state at ``steps`` (see the module docstring).

    Parameters
    ----------
    seed : int
        The rig's ``noise_seed`` (>= 0).
    steps : int
        Physics steps since the rig started (>= 0).

    Returns
    -------
    numpy.ndarray
        Shape (4,), order :data:`NOISY_COMPONENTS`.
    """
    return np.random.default_rng([int(seed), int(steps)]).standard_normal(4)


def measured_forces(lift_n, drag_n, steps, std, bias, seed):
    """The forces a sensor with white noise and a bias reports for one state.

    Parameters
    ----------
    lift_n, drag_n : tuple of float
        Exact (x, z) lift and drag [N] (whole span) of the state.
    steps : int
        The state's physics step count since the rig started (keys the noise).
    std : float
        Standard deviation of the noise of each component [N] (>= 0).
    bias : float
        Offset added to each component [N].
    seed : int or float
        Noise seed (an integer value >= 0).

    Returns
    -------
    tuple
        (lift, drag, aero), each an (x, z) tuple of floats [N]; aero = lift + drag.
    """
    lx, lz = lift_n
    dx, dz = drag_n
    if std:
        z0, z1, z2, z3 = standard_draws(seed, steps).tolist()
        lx, lz, dx, dz = lx + std * z0, lz + std * z1, dx + std * z2, dz + std * z3
    if bias:
        lx, lz, dx, dz = lx + bias, lz + bias, dx + bias, dz + bias
    return (lx, lz), (dx, dz), (lx + dx, lz + dz)
