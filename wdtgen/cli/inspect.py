"""``wdtgen inspect STORE``: schema, attributes, counts by link state, completeness, size."""

from __future__ import annotations

import json

import click


@click.command("inspect")
@click.argument("store", type=click.Path(path_type=str))
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
def inspect_command(store: str, as_json: bool) -> None:
    """Describe a wdtgen store: variables, attributes, link-state counts, completeness, size.

    \b
    Example:
      wdtgen inspect out/Bowlus.zarr
      wdtgen inspect out/Bowlus.zarr --json | jq .link_state_counts
    """
    from ..store.export import format_inspect, inspect_store

    summary = inspect_store(store)
    if as_json:
        click.echo(json.dumps(summary, indent=2, sort_keys=True, default=str))
    else:
        click.echo(format_inspect(summary))
