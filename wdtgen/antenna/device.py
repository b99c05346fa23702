"""A device: several arrays of one element type plus an optional beam codebook.

Channel order of a device (``n_channels``) is array-major: channel ``a * N + n`` is element ``n``
of array ``a`` (all arrays of a device have the same number of elements N).

Codebook: codeword ``c`` points at world direction (az_c, el_c) and is sent from array
``array_of_codeword[c]``; its weights are the conjugate normalised signature of that direction,
unit norm (``w_c = conj(s(u_c)) / |s(u_c)|``), so the codeword's complex amplitude gain toward u
is ``s(u) . w_c`` and its power gain at u_c is ``|s(u_c)|^2``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError
from .array import ArrayGeometry


@dataclass(frozen=True, eq=False)
class Codebook:
    """az_deg, el_deg (C,) float64 [deg] world pointing directions; array_index (C,) int64."""

    az_deg: np.ndarray
    el_deg: np.ndarray
    array_index: np.ndarray

    @property
    def n_codewords(self) -> int:
        return int(self.az_deg.shape[0])


@dataclass(frozen=True, eq=False)
class Device:
    """name, arrays (tuple of :class:`ArrayGeometry`), optional codebook, description, source.

    weights (C, N) complex128: unit-norm codeword weights on the serving array's elements.
    """

    name: str
    arrays: tuple[ArrayGeometry, ...]
    codebook: Codebook | None = None
    description: str = ""
    source: str = ""
    path: str = ""
    weights: np.ndarray | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.arrays:
            raise ConfigError(f"device {self.name!r}: needs at least one array")
        if len({a.n_elements for a in self.arrays}) != 1:
            raise ConfigError(f"device {self.name!r}: all arrays must have the same element count")
        if self.codebook is not None:
            cb = self.codebook
            if cb.array_index.min() < 0 or cb.array_index.max() >= len(self.arrays):
                raise ConfigError(f"device {self.name!r}: codebook array index out of range")
            s = np.stack([a.signature(cb.az_deg, cb.el_deg) for a in self.arrays])  # (A, C, N)
            s = s[cb.array_index, np.arange(cb.n_codewords)]
            w = s.conj() / np.linalg.norm(s, axis=-1, keepdims=True)
            object.__setattr__(self, "weights", w)

    @property
    def n_arrays(self) -> int:
        return len(self.arrays)

    @property
    def n_elements(self) -> int:
        """Elements per array."""
        return self.arrays[0].n_elements

    @property
    def n_channels(self) -> int:
        return self.n_arrays * self.n_elements

    def signatures(self, az_deg: np.ndarray, el_deg: np.ndarray) -> np.ndarray:
        """(..., n_arrays, n_elements) complex128 normalised signatures toward world (az, el)."""
        return np.stack([a.signature(az_deg, el_deg) for a in self.arrays], axis=-2)

    def array_gain(self, az_deg: np.ndarray, el_deg: np.ndarray) -> np.ndarray:
        """(..., n_arrays) float64 matched-filter power gain |s_a(u)|^2 of each array."""
        return np.sum(np.abs(self.signatures(az_deg, el_deg)) ** 2, axis=-1)

    def codeword_response(self, az_deg: np.ndarray, el_deg: np.ndarray) -> np.ndarray:
        """(..., C) complex128 amplitude gain ``s_{a(c)}(u) . w_c`` of every codeword toward u."""
        if self.codebook is None:
            raise ConfigError(f"device {self.name!r} has no codebook; a TX device needs one")
        s = self.signatures(az_deg, el_deg)  # (..., A, N)
        per_array = np.einsum("...an,cn->...ac", s, self.weights)
        return per_array[..., self.codebook.array_index, np.arange(self.codebook.n_codewords)]

    def summary(self) -> dict:
        """Short description for listings."""
        a = self.arrays[0]
        return {
            "name": self.name,
            "arrays": f"{self.n_arrays} x {a.shape[0]}x{a.shape[1]}",
            "boresights_az_deg": [float(x.boresight_az_deg) for x in self.arrays],
            "element": a.element.name,
            "codewords": 0 if self.codebook is None else self.codebook.n_codewords,
            "description": self.description,
        }


def best_array(arrays: tuple[ArrayGeometry, ...], az_deg: np.ndarray, el_deg: np.ndarray):
    """(C,) int64 index of the array with the highest gain toward each direction (ties: first)."""
    g = np.stack([np.sum(np.abs(a.signature(az_deg, el_deg)) ** 2, axis=-1) for a in arrays])
    return np.argmax(np.round(g, 9), axis=0).astype(np.int64)
