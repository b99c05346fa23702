"""Wall presets: the raster outline diffracts at the building's corners, and --walls works."""

from __future__ import annotations

import numpy as np
from click.testing import CliRunner

from wdtgen.cli import cli
from wdtgen.cli.build import resolve_config
from wdtgen.floorplan import WallConfig, load_floorplan, rx_grid
from wdtgen.floorplan.walls import WALL_PRESETS
from wdtgen.scene import SceneConfig, build_scene
from wdtgen.trace import TraceConfig, trace
from wdtgen.trace.geometry import Geometry


def test_raster_walls_diffract_at_the_corners_of_the_simplified_outline():
    fp = load_floorplan("synth-D")
    simple = build_scene(fp, SceneConfig(walls=WALL_PRESETS["simplified"]))
    raster = build_scene(fp, SceneConfig(walls=WallConfig(**WALL_PRESETS["raster"].to_dict())))
    assert raster.n_walls > 2 * simple.n_walls  # the pixel staircase
    gs, gr = Geometry.from_scene(simple), Geometry.from_scene(raster)
    # Every raster wedge is a vertex of the raster outline, and (nearly) every corner of the
    # simplified outline has a raster wedge within a pixel: no wedge per pixel step.
    assert 0.5 * len(gs.wedge_pos) <= len(gr.wedge_pos) <= 1.5 * len(gs.wedge_pos)
    verts = {tuple(p) for p in np.asarray(raster.wall_start)}
    assert all(tuple(p) in verts for p in gr.wedge_pos)
    d = np.linalg.norm(gs.wedge_pos[:, None] - gr.wedge_pos[None], axis=2).min(axis=1)
    assert np.mean(d < 0.08) > 0.8
    # The pixel-exact outline still traces, with diffraction, in strict mode.
    rx = rx_grid(fp).positions[::40]
    p = trace(raster, rx[0], rx[1:], TraceConfig(max_reflections=2, strict=True))
    assert p.valid.any()


def test_walls_option_sets_the_preset():
    config, _ = resolve_config(None, (), None, None, None, (), None, None, "raster")
    assert config.scene.walls.simplify_tolerance_m == 0.0
    config, _ = resolve_config(None, (), None, None, None, (), None, None, "simplified")
    assert config.scene.walls == WALL_PRESETS["simplified"]
    r = CliRunner().invoke(cli, ["build", "--map", "demo", "--walls", "pixel"])
    assert r.exit_code == 2 and "raster" in r.output
