"""Auto targets: genuine higher-order NLOS targets, and a fallback that says so."""

from __future__ import annotations

import json

import numpy as np
import zarr
from click.testing import CliRunner

from wdtgen.cli import cli
from wdtgen.floorplan import load_floorplan, rx_grid
from wdtgen.pipeline.config import TargetsConfig
from wdtgen.pipeline.targets import auto_targets
from wdtgen.scene import build_scene
from wdtgen.trace import NLOS2, TraceConfig, trace


def test_higher_order_targets_are_genuine_on_a_procedural_map():
    fp = load_floorplan("synth-C")
    scene, rx = build_scene(fp), rx_grid(fp)
    t = auto_targets(fp, scene, rx, TargetsConfig(), TraceConfig())
    assert not t.report["notes"], t.report["notes"]
    assert (t.category[-4:] == NLOS2).all()
    start = np.array([*t.start_xy_m, 1.5])
    p = trace(scene, start, t.positions[-4:], TraceConfig())
    assert (p.strongest_n_interactions >= 2).all()  # the strongest path has 2+ interactions


def test_fallback_is_reported_on_the_command_line_and_in_the_store(tmp_path):
    # Without reflections and diffraction nothing is NLOS: both NLOS slots fall back to LOS.
    args = [
        "build",
        "--map",
        "demo",
        "-o",
        str(tmp_path),
        "--workers",
        "1",
        "--no-progress",
        "--set",
        "rx.spacing_m=0.6",
        "--set",
        "targets.n_los=1",
        "--set",
        "targets.n_nlos1=1",
        "--set",
        "targets.n_nlos2=1",
        "--max-reflections",
        "0",
        "--no-diffraction",
    ]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 0, r.output
    notes = json.loads(json.dumps(dict(zarr.open_group(str(tmp_path / "demo.zarr")).attrs)))[
        "targets"
    ]["notes"]
    assert notes and any("higher-order NLOS" in n for n in notes)
    for n in notes:
        assert f"warning: demo auto targets: {n}" in r.output
