"""CLI: help texts, exit codes, messages, nothing half-written."""

from __future__ import annotations

import subprocess
import sys

import pytest
from click.testing import CliRunner

from wdtgen.cli import cli


def run(*args, **kw):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False, **kw)


def all_commands(group=cli, prefix=()):
    for name, cmd in group.commands.items():
        yield (*prefix, name)
        if hasattr(cmd, "commands"):
            yield from all_commands(cmd, (*prefix, name))


@pytest.mark.parametrize("path", list(all_commands()), ids=" ".join)
def test_every_command_has_help(path):
    r = run(*path, "--help")
    assert r.exit_code == 0 and "Usage:" in r.output and len(r.output) > 150


def test_console_script_runs():
    r = subprocess.run(
        [sys.executable, "-m", "wdtgen", "--version"], capture_output=True, text=True
    )
    assert r.returncode == 0 and "wdtgen" in r.stdout


def test_maps_list_builtin():
    r = run("maps", "list", "--maps-dir", "/nonexistent-dir-for-test")
    assert r.exit_code == 0
    assert "synth-A" in r.output and "synth-U" in r.output and "demo" in r.output


def test_maps_list_shared(shared_data):
    r = run("maps", "list", "--no-area", "--maps-dir", str(shared_data / "gibson-topdown"))
    assert r.exit_code == 0 and "Bowlus" in r.output


def test_maps_show_writes_png(tmp_path):
    out = tmp_path / "demo.png"
    r = run("maps", "show", "demo", "-o", str(out))
    assert r.exit_code == 0 and out.read_bytes()[:4] == b"\x89PNG"
    assert [p.name for p in tmp_path.iterdir()] == ["demo.png"]


@pytest.mark.parametrize(
    "args, fragment",
    [
        (("maps", "show", "NoSuchMap"), "unknown map 'NoSuchMap'"),
        (("maps", "show", "demo", "-o", "/nonexistent-dir/x.png"), "does not exist"),
        (("scene", "export", "--map", "demo", "-o", "OUT", "--height", "-2"), "height"),
        (("scene", "export", "--map", "demo", "-o", "OUT", "--frequency", "0.001"), "frequency"),
        (("scene", "export", "--map", "demo", "-o", "OUT", "--wall-material", "cheese"), "cheese"),
        (("scene", "export", "--map", "BAD", "-o", "OUT"), "malformed|not a top-down map|holds"),
    ],
)
def test_bad_input_exit_2(tmp_path, monkeypatch, args, fragment):
    import re

    monkeypatch.chdir(tmp_path)
    (tmp_path / "BAD.glb_topdownmap.out").write_text("0,1,9\n1,1,1\n")
    args = tuple("BAD.glb_topdownmap.out" if a == "BAD" else a for a in args)
    r = CliRunner().invoke(cli, list(args))
    assert r.exit_code == 2, r.output
    assert re.search(fragment, r.output)
    assert not (tmp_path / "OUT").exists()  # nothing half-written


def test_scene_export_cli(tmp_path):
    out = tmp_path / "demo-scene"
    r = run("scene", "export", "--map", "demo", "-o", str(out))
    assert r.exit_code == 0
    assert (out / "scene.xml").is_file() and (out / "meshes" / "concrete.ply").is_file()


def test_internal_error_exit_1(monkeypatch):
    import wdtgen.cli.maps as maps_mod

    def boom(*a, **k):
        raise RuntimeError("kaboom")

    monkeypatch.setattr(maps_mod, "load_floorplan", boom)
    r = CliRunner().invoke(cli, ["maps", "show", "demo"])
    assert r.exit_code == 1 and "internal error" in r.output and "kaboom" in r.output


def test_shared_options_parse_alike(monkeypatch, tmp_path):
    """cli/options.py: --maps resolves study labels, -o/--output (and build's old --out), X,Y."""
    from wdtgen.cli.build import build_cmd
    from wdtgen.cli.options import map_names
    from wdtgen.floorplan.catalogue import MAPS_DIR_ENV

    monkeypatch.delenv(MAPS_DIR_ENV, raising=False)
    assert map_names("A..C") == ["synth-A", "synth-B", "synth-C"]  # no Gibson maps around
    (tmp_path / "Bowlus.glb_topdownmap.out").write_text("0\n")
    assert map_names("A..B", tmp_path) == ["Bowlus", "synth-B"]  # study label A is Bowlus
    assert map_names("synth-D,demo") == ["synth-D", "demo"] and map_names(None) == []
    for flag in ("-o", "--output", "--out"):
        ctx = build_cmd.make_context("build", ["--maps", "A..B", flag, "x", "--start", "1,-2"])
        assert ctx.params["output"] == "x" and ctx.params["maps_spec"] == "A..B"
        assert ctx.params["start"] == (1.0, -2.0)
    r = CliRunner().invoke(cli, ["build", "--map", "demo", "--start", "1"])
    assert r.exit_code == 2 and "must be 2 comma-separated numbers" in r.output
