"""The :class:`Scene` contract handed from ``scene`` to ``trace``.

A scene is extruded from a floorplan, so it is 2.5D by construction: every wall is a vertical
rectangle from the floor (z = 0) to the ceiling (z = ``height_m``), the floor and ceiling are
horizontal. The triangle mesh carries everything (for Embree and export); the wall segments carry
the same walls in 2D (for the image method and diffraction wedges), indexed consistently:
``face_wall[f] == w`` for both triangles of wall ``w``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..constants import EPS0

#: ``face_kind`` codes.
WALL, FLOOR, CEILING = 0, 1, 2
FACE_KIND_NAMES = ("wall", "floor", "ceiling")


@dataclass(frozen=True)
class Material:
    """A radio material evaluated at one carrier frequency (ITU-R P.2040 single layer or a stack).

    ``relative_permittivity`` is the real part eta' and ``conductivity_s_per_m`` sigma; the complex
    relative permittivity is ``eta' - j sigma / (eps0 omega)``. A layered material (a stud
    partition: plasterboard, air, plasterboard) lists its layers in ``layers`` (outermost first,
    each a single-layer :class:`Material`); then ``thickness_m`` is the total thickness and the
    permittivity fields are those of the face layer. :meth:`layer_stack` gives the stack the
    tracer's transfer-matrix coefficients use (one layer for a homogeneous slab).
    """

    name: str
    relative_permittivity: float
    conductivity_s_per_m: float
    thickness_m: float
    frequency_hz: float
    layers: tuple[Material, ...] = ()

    def complex_permittivity(self) -> complex:
        """Complex relative permittivity eta' - j sigma / (eps0 2 pi f), e^{jwt} convention."""
        omega = 2.0 * np.pi * self.frequency_hz
        return complex(self.relative_permittivity, -self.conductivity_s_per_m / (EPS0 * omega))

    def layer_stack(self) -> tuple[np.ndarray, np.ndarray]:
        """(complex permittivities (n,) complex128, thicknesses (n,) [m]) of the layers, n >= 1."""
        layers = self.layers or (self,)
        eta = np.array([m.complex_permittivity() for m in layers], dtype=np.complex128)
        return eta, np.array([m.thickness_m for m in layers], dtype=np.float64)

    def to_dict(self) -> dict:
        out = {
            "name": self.name,
            "relative_permittivity": self.relative_permittivity,
            "conductivity_s_per_m": self.conductivity_s_per_m,
            "thickness_m": self.thickness_m,
            "frequency_hz": self.frequency_hz,
        }
        if self.layers:
            out["layers"] = [m.to_dict() for m in self.layers]
        return out


@dataclass(frozen=True, eq=False)
class Scene:
    """A 2.5D indoor scene: triangles with materials plus the same walls as 2D segments.

    Mesh (for Embree, export):
        vertices      (V, 3) float64 [m], world frame, z up, floor at z = 0
        faces         (F, 3) int64, counter-clockwise seen from the free (air) side, so face
                      normals point into the room
        face_material (F,) int16, index into ``materials``
        face_kind     (F,) int8, WALL / FLOOR / CEILING
        face_wall     (F,) int32, index into the wall arrays, -1 for floor and ceiling
    Walls (2D, for the image method and edge diffraction):
        wall_start, wall_end (W, 2) float64 [m]; the free side is on the left of start -> end
        wall_normal   (W, 2) float64, unit normal pointing into the free side
        wall_material (W,) int16
        wall_next     (W,) int32, the wall that starts where this one ends (rings are closed)
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_material: np.ndarray
    face_kind: np.ndarray
    face_wall: np.ndarray
    wall_start: np.ndarray
    wall_end: np.ndarray
    wall_normal: np.ndarray
    wall_material: np.ndarray
    wall_next: np.ndarray
    materials: tuple[Material, ...]
    height_m: float
    frequency_hz: float
    floor_material: int
    ceiling_material: int
    name: str = "scene"
    metadata: dict = field(default_factory=dict)

    @property
    def n_walls(self) -> int:
        return int(self.wall_start.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    def bounds(self) -> np.ndarray:
        """(2, 3) float64 [m]: min and max corner of the mesh."""
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])

    def to_trimesh(self):
        """The mesh as a :class:`trimesh.Trimesh` (no vertex merging, faces kept in order)."""
        import trimesh

        return trimesh.Trimesh(self.vertices, self.faces, process=False, validate=False)
