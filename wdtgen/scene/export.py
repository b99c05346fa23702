"""Scene export: one PLY and one OBJ mesh per material, a Mitsuba 3 XML scene that Sionna RT
2.x loads as is (``sionna.rt.load_scene(path/"scene.xml")``), and a top-view PNG.

Sionna RT reads ``radio-material`` BSDFs with ``relative_permittivity``, ``conductivity`` [S/m]
and ``thickness`` [m]; the values are the ones wdtgen evaluated at the carrier frequency (written
with full precision), so both tracers see the same materials. Ids follow Sionna's rules: a
material id without ``mat-`` must be neither a built-in ITU name nor start with ``itu_``, and no
object (mesh id without ``mesh-``) may share a material's name; see :func:`material_id`,
:func:`mesh_id`. Every file is written to a temporary name and renamed into place at the end,
so a failed export leaves nothing half-written.
"""

from __future__ import annotations

import contextlib
import shutil
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from ..atomic import atomic_path, save_figure
from ..errors import OutputError
from .model import FACE_KIND_NAMES, Scene


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in name)


#: Material names Sionna RT 2.x reserves for its built-in ITU materials (a ``radio-material``
#: BSDF whose id, without ``mat-``, is one of these is refused; one starting with ``itu_`` /
#: ``itu-`` is replaced by Sionna's own ITU material, dropping our parameters).
SIONNA_ITU_NAMES = frozenset(
    {
        "asphalt_concrete",
        "brick",
        "carpet_tile",
        "ceiling_board",
        "chipboard",
        "clear_acrylic",
        "concrete",
        "floorboard",
        "glass",
        "marble",
        "medium_dry_ground",
        "metal",
        "plasterboard",
        "plywood",
        "vacuum",
        "very_dry_ground",
        "vinyl_tile",
        "wet_ground",
        "wood",
    }
)

#: Prefix of every exported radio material name: never an ITU name, never ``itu_``.
MATERIAL_PREFIX = "wdtgen-"


def material_id(name: str) -> str:
    """XML id of a radio material: ``mat-wdtgen-<name>``; Sionna RT names it
    ``wdtgen-<name>`` (it strips ``mat-``), which no built-in ITU material uses."""
    return "mat-" + MATERIAL_PREFIX + _safe(name)


def mesh_id(scene: Scene, material_index: int) -> str:
    """XML id of the mesh of one material: ``mesh-<kinds>-<material>`` (e.g.
    ``mesh-walls-layered-drywall``); Sionna RT names the object without ``mesh-``, distinct from
    every material name (those start with ``wdtgen-``)."""
    kinds = sorted(
        {
            FACE_KIND_NAMES[k]
            for k in np.unique(scene.face_kind[scene.face_material == material_index])
        }
    )
    label = "_".join("walls" if k == "wall" else k for k in kinds) or "surfaces"
    return f"mesh-{label}-{_safe(scene.materials[material_index].name)}"


def mitsuba_xml(scene: Scene, mesh_files: dict[int, str]) -> str:
    """The Mitsuba 3 / Sionna RT 2.x scene XML referencing ``mesh_files`` (material index ->
    path): one ``radio-material`` BSDF per used material (ids :func:`material_id`) with the
    scene's relative permittivity, conductivity [S/m] and thickness [m], and one PLY shape per
    material (ids :func:`mesh_id`)."""
    lines = [
        '<scene version="2.1.0">',
        f"    <!-- wdtgen scene {scene.name!s}, carrier {scene.frequency_hz / 1e9:g} GHz -->",
    ]
    for i, m in enumerate(scene.materials):
        if i not in mesh_files:
            continue
        if getattr(m, "layers", ()):  # a stack (e.g. a stud partition): Sionna has one slab
            lines.append(
                f"    <!-- {m.name} is a {len(m.layers)}-layer stack; Sionna RT radio materials "
                "are single slabs: exported as its face layer over the total thickness, so "
                "Sionna's reflection and transmission of it differ from wdtgen's -->"
            )
        lines += [
            f'    <bsdf type="radio-material" id={quoteattr(material_id(m.name))}>',
            f'        <float name="relative_permittivity" value="{m.relative_permittivity!r}"/>',
            f'        <float name="conductivity" value="{m.conductivity_s_per_m!r}"/>',
            f'        <float name="thickness" value="{m.thickness_m!r}"/>',
            "    </bsdf>",
        ]
    for i, path in mesh_files.items():
        m = scene.materials[i]
        lines += [
            f'    <shape type="ply" id={quoteattr(mesh_id(scene, i))}>',
            f'        <string name="filename" value={quoteattr(path)}/>',
            f'        <ref id={quoteattr(material_id(m.name))} name="bsdf"/>',
            '        <boolean name="face_normals" value="true"/>',
            "    </shape>",
        ]
    lines.append("</scene>")
    return "\n".join(lines) + "\n"


def _submesh(scene: Scene, mask: np.ndarray):
    import trimesh

    faces = scene.faces[mask]
    used, inverse = np.unique(faces, return_inverse=True)
    return trimesh.Trimesh(scene.vertices[used], inverse.reshape(-1, 3), process=False)


def export_scene(scene: Scene, out_dir: str | Path, png: bool = True) -> list[Path]:
    """Write ``meshes/<material>.ply|.obj``, ``scene.xml`` and ``top_view.png`` into ``out_dir``.

    Returns the written paths. Existing files of the same names are replaced, all of them only
    once every file is written (each through :func:`wdtgen.atomic.atomic_path`); a failure
    replaces none and removes ``out_dir`` again when this call created it.
    """
    out_dir = Path(out_dir)
    created = not out_dir.exists()
    try:
        (out_dir / "meshes").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(
            f"cannot write to {out_dir}: {exc.strerror}; choose a writable -o folder"
        ) from None
    written: list[Path] = []
    try:
        with contextlib.ExitStack() as files:  # every temporary renamed at the end, or none

            def target(relative: str) -> Path:
                written.append(out_dir / relative)
                return files.enter_context(atomic_path(out_dir / relative))

            mesh_files: dict[int, str] = {}
            for i, m in enumerate(scene.materials):
                mask = scene.face_material == i
                if not mask.any():
                    continue
                sub = _submesh(scene, mask)
                stem = _safe(m.name)
                sub.export(target(f"meshes/{stem}.ply"))
                sub.export(target(f"meshes/{stem}.obj"))
                mesh_files[i] = f"meshes/{stem}.ply"
            target("scene.xml").write_text(mitsuba_xml(scene, mesh_files))
            if png:
                save_top_view(scene, target("top_view.png"))
    except BaseException:
        if created:
            shutil.rmtree(out_dir, ignore_errors=True)
        raise
    return sorted(written)


def save_top_view(scene: Scene, path: str | Path, dpi: int = 150) -> Path:
    """A top view of the scene: floor triangles shaded, walls coloured by material."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PolyCollection

    fig, ax = plt.subplots(figsize=(7, 7))
    floor = scene.face_kind == FACE_KIND_NAMES.index("floor")
    tris = scene.vertices[scene.faces[floor]][:, :, :2]
    ax.add_collection(PolyCollection(tris, facecolors="0.93", edgecolors="0.8", linewidths=0.2))
    segs = np.stack([scene.wall_start, scene.wall_end], axis=1)
    ax.add_collection(LineCollection(segs, colors="k", linewidths=1.5))
    ax.autoscale()
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    walls_mat = scene.materials[int(scene.wall_material[0])].name if scene.n_walls else "-"
    ax.set_title(f"{scene.name}: {scene.n_walls} walls ({walls_mat}), height {scene.height_m:g} m")
    fig.tight_layout()
    return save_figure(fig, path, dpi=dpi)
