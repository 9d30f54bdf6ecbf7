"""Many samples of the nine constants at once, for the model's vectorised (numpy) path.

The model reads the constants only as attributes (``c.c_l_i``, ...) inside numpy arithmetic
(:mod:`flapping_ros.model.dynamics`, :mod:`flapping_ros.model.coefficients`), so an object
whose attributes are 1-D arrays, one entry per sample, evaluates eq. 2.3 for every sample in
one call: arrays shaped ``(..., n)`` (sample axis last) broadcast against them. Functions
with a Python ``if`` on a constant (the step-count check, the blend slope at 90 deg) are
called per sample on :attr:`ConstantsBatch.samples` instead.
"""
import numpy as np

from flapping_ros.model.constants import CONSTANT_SPECS


class ConstantsBatch:
    """The nine constants of ``n`` samples as 1-D float arrays (attribute access as AeroConstants).

    Parameters
    ----------
    samples : sequence of AeroConstants
        The samples (already validated by AeroConstants).
    """

    def __init__(self, samples):
        self.samples = tuple(samples)
        for name in CONSTANT_SPECS:
            setattr(self, name, np.array([getattr(s, name) for s in self.samples], dtype=float))

    @classmethod
    def from_rows(cls, names, rows, base):
        """Samples of ``base`` with the columns ``names`` replaced by the rows of ``rows``."""
        return cls([base.replace(**{n: float(v) for n, v in zip(names, row)}) for row in rows])

    def __len__(self):
        return len(self.samples)

    def take(self, index):
        """The samples at the integer array ``index`` (repeats allowed), as a new batch."""
        index = np.asarray(index, dtype=int).ravel()
        batch = object.__new__(ConstantsBatch)
        batch.samples = tuple(self.samples[i] for i in index)
        for name in CONSTANT_SPECS:
            setattr(batch, name, getattr(self, name)[index])
        return batch



def half_stroke_map_samples(v0, mass, amplitude, re_f, batch, n_steps, warp=None):
    """:func:`~flapping_ros.model.return_map.half_stroke_map` with per-sample constants.

    ``v0`` (and ``re_f``, ``warp`` if arrays) have the shape ``(..., len(batch))``. A single
    plate is evaluated as two identical ones: the core's one-plate shortcut runs on floats,
    which a batch of constants is not.
    """
    from flapping_ros.model.return_map import half_stroke_map

    v0 = np.asarray(v0, dtype=float)
    if v0.size != 1:
        return half_stroke_map(v0, mass, amplitude, re_f, constants=batch, n_steps=n_steps,
                               warp=warp)
    pair = batch.take(np.zeros(2, dtype=int))
    p, mean = half_stroke_map(np.full(2, v0.flat[0]), mass, amplitude,
                              np.full(2, np.asarray(re_f, dtype=float).flat[0]), constants=pair,
                              n_steps=n_steps,
                              warp=None if warp is None else np.full(2, np.asarray(warp).flat[0]))
    return p[:1].reshape(v0.shape), mean[:1].reshape(v0.shape)
