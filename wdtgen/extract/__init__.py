"""extract stage: beam-sweep tensors -> the top-5 paths (SNR, AoA, AoD, delay) of every link.

``estimate(measurement, rx_device, tx_device, ExtractConfig()) -> Estimates``; the default
method is a batched CP (PARAFAC) decomposition, ``ExtractConfig(method="svd")`` the original
study's SVD estimator.
"""

from .config import ExtractConfig
from .estimates import Estimates
from .estimator import estimate

__all__ = ["Estimates", "ExtractConfig", "estimate"]
