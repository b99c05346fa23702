"""``wdtgen antennas``: list the antenna definitions on the search path."""

from __future__ import annotations

import json

import click

from ..antenna.registry import antenna_dirs, list_antennas, load_any


@click.group("antennas")
def antennas_group() -> None:
    """Antenna elements and devices (TOML files in antennas/ or $WDTGEN_ANTENNAS_DIR)."""


@antennas_group.command("list")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def list_command(as_json: bool) -> None:
    """List registered antennas; every file is loaded and validated."""
    rows = []
    for e in list_antennas():
        obj = load_any(e)
        if e.kind == "device":
            s = obj.summary()
            detail = f"{s['arrays']} arrays, element {s['element']}, {s['codewords']} codewords"
        else:
            detail = f"{obj.model}, peak {obj.peak_gain_dbi:.1f} dBi"
        rows.append(
            {
                "name": e.name,
                "kind": e.kind,
                "detail": detail,
                "description": e.description,
                "path": str(e.path),
            }
        )
    if as_json:
        click.echo(json.dumps(rows, indent=2))
        return
    click.echo(f"search path: {', '.join(str(d) for d in antenna_dirs())}")
    for r in rows:
        click.echo(f"{r['name']:<22} {r['kind']:<8} {r['detail']}")
        click.echo(f"{'':<31} {r['description']}")
