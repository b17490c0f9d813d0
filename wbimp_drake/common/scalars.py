"""Float values of Drake scalars, for code that runs as double and as AutoDiffXd."""

import numpy as np

from pydrake.autodiffutils import AutoDiffXd, ExtractValue


def float_value(scalar):
    """The value of a float or AutoDiffXd scalar, as a float."""
    return scalar.value() if isinstance(scalar, AutoDiffXd) else float(scalar)


def float_values(array):
    """The values of an array of floats or AutoDiffXd, as a float array of its shape."""
    array = np.asarray(array)
    if array.dtype != object:
        return array.astype(float)
    return ExtractValue(array.reshape(-1, 1)).reshape(array.shape)
