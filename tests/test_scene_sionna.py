"""`wdtgen scene export` for Sionna RT 2.x: the XML follows Sionna's id rules, its materials are
the scene's, and (when sionna-rt is importable) Sionna's PathSolver agrees with wdtgen.

Run the second test in an environment with sionna-rt (see docs/tracer.md):
    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM-19.so \
        python -m pytest tests/test_scene_sionna.py
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
import trimesh

from wdtgen.floorplan import load_floorplan, rx_grid
from wdtgen.pipeline.targets import clearance_m
from wdtgen.scene import build_scene, export_scene
from wdtgen.scene.export import SIONNA_ITU_NAMES
from wdtgen.trace import OUTAGE, TraceConfig, trace


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    scene = build_scene(load_floorplan("demo"))
    out = tmp_path_factory.mktemp("sionna") / "demo"
    export_scene(scene, out, png=False)
    return scene, out


def test_scene_xml_follows_sionna_rt_rules(exported):
    scene, out = exported
    root = ET.parse(out / "scene.xml").getroot()
    bsdfs = {b.get("id"): b for b in root.findall("bsdf")}
    names = {}
    for mat_id, b in bsdfs.items():
        assert b.get("type") == "radio-material", mat_id
        name = mat_id[4:] if mat_id.startswith("mat-") else mat_id
        # Sionna refuses a custom material named like a built-in ITU one, and replaces one
        # named itu_* / itu-* by its own ITU material (dropping our parameters)
        assert name not in SIONNA_ITU_NAMES and not name.startswith(("itu_", "itu-")), name
        assert name.replace("-", "_") not in SIONNA_ITU_NAMES or name.startswith("wdtgen-")
        names[name] = {f.get("name"): float(f.get("value")) for f in b.findall("float")}
    shapes = root.findall("shape")
    objects = [s.get("id")[5:] if s.get("id").startswith("mesh-") else s.get("id") for s in shapes]
    # object and material names share one namespace in Sionna: all distinct
    assert len(set(objects)) == len(objects)
    assert not set(objects) & set(names), set(objects) & set(names)
    # the material parameters are exactly the scene's (relative permittivity, sigma, thickness)
    used = set()
    for s in shapes:
        ref = s.find("ref").get("id")
        assert ref in bsdfs
        mesh = trimesh.load(out / s.find("string[@name='filename']").get("value"), process=False)
        i = next(i for i, m in enumerate(scene.materials) if ref == f"mat-wdtgen-{m.name}")
        assert len(mesh.faces) == int(np.sum(scene.face_material == i))
        m = scene.materials[i]
        assert names[ref[4:]] == {
            "relative_permittivity": m.relative_permittivity,
            "conductivity": m.conductivity_s_per_m,
            "thickness": m.thickness_m,
        }
        used.add(i)
    assert used == set(np.unique(scene.face_material).tolist())


def _sionna():
    try:
        import sionna.rt as rt
    except Exception as exc:  # noqa: BLE001 - ImportError, or drjit without a JIT backend
        pytest.skip(
            f"sionna-rt not importable ({type(exc).__name__}: {exc}); pip install sionna-rt, "
            "on CPU with DRJIT_LIBLLVM_PATH pointing at libLLVM 19 (docs/tracer.md)"
        )
    return rt


def test_sionna_rt_path_solver_agrees_with_wdtgen(exported):
    """20 links specular-only (LOS + up to 2 reflections): total path gain within 0.1 dB."""
    rt = _sionna()
    scene, out = exported
    fp = load_floorplan("demo")
    rx = rx_grid(fp).positions
    tx = rx[len(rx) // 2].copy()
    tx[2] = 2.0
    cfg = TraceConfig(max_reflections=2, diffraction=False, transmission=False)
    # receivers >= 0.25 m from walls: Sionna's ray shooting rarely samples the back-reflection
    # off a wall a few mm behind a receiver (wdtgen's exact image method finds it)
    rx = rx[clearance_m(fp, rx[:, :2]) >= 0.25]
    cand = rx[np.random.default_rng(0).choice(len(rx), 200, replace=False)]
    p = trace(scene, tx, cand, cfg)
    rxp = cand[p.link_state != OUTAGE][:20]
    assert len(rxp) == 20
    p = trace(scene, tx, rxp, cfg)
    power = np.sum(np.where(p.valid, np.abs(p.gain.astype(np.complex128)) ** 2, 0.0), axis=1)

    sc = rt.load_scene(str(out / "scene.xml"))
    sc.frequency = scene.frequency_hz
    sc.tx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
    sc.rx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
    sc.add(rt.Transmitter("tx", position=tx.tolist()))
    for i, r in enumerate(rxp):
        sc.add(rt.Receiver(f"rx{i}", position=r.tolist()))
    paths = rt.PathSolver()(
        sc,
        max_depth=2,
        los=True,
        specular_reflection=True,
        diffuse_reflection=False,
        refraction=False,
        synthetic_array=True,
    )
    a = np.asarray(paths.a[0].numpy()) + 1j * np.asarray(paths.a[1].numpy())  # (rx, 1, tx, 1, K)
    objects, prims = np.asarray(paths.objects.numpy()), np.asarray(paths.primitives.numpy())
    sionna_power = np.zeros(len(rxp))
    for r in range(len(rxp)):
        seen = set()  # Sionna can report one specular path twice: count each sequence once
        for k in np.flatnonzero(np.abs(a[r, 0, 0, 0]) > 0):
            key = tuple(zip(objects[:, r, 0, k].tolist(), prims[:, r, 0, k].tolist()))
            if key not in seen:
                seen.add(key)
                sionna_power[r] += abs(a[r, 0, 0, 0, k]) ** 2
    diff_db = 10 * np.log10(power) - 10 * np.log10(sionna_power)
    assert np.all(np.abs(diff_db) < 0.1), np.round(diff_db, 4)


def test_layered_material_is_exported_as_its_face_layer_with_a_note(exported):
    """A layer stack (the tracer's stud partition) has no Sionna equivalent: the XML says so."""
    import dataclasses

    from wdtgen.scene.export import mitsuba_xml
    from wdtgen.scene.materials import material

    scene, _ = exported
    stack = material("stud-partition", scene.frequency_hz)
    assert len(stack.layers) == 3  # plasterboard, air, plasterboard
    layered = dataclasses.replace(scene, materials=(stack, *scene.materials[1:]))
    xml = mitsuba_xml(layered, {0: "meshes/x.ply"})
    assert "3-layer stack" in xml and "single slabs" in xml
    root = ET.fromstring(xml)  # still well-formed
    assert root.find("bsdf").get("id") == "mat-wdtgen-stud-partition"
