"""Array alias shared by the arm_model modules (float64 in practice; complex under complex-step)."""

from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.floating[Any]]
