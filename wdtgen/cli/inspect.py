"""``wdtgen inspect STORE``: schema, attributes, counts by link state, completeness, size;
``--verify`` reads every chunk, ``--card`` prints the dataset card."""

from __future__ import annotations

import json

import click


@click.command("inspect")
@click.argument("store", type=click.Path(path_type=str))
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@click.option(
    "--verify",
    is_flag=True,
    help="Read every chunk: report missing or corrupt chunks (crc32c) and written units that "
    "hold only padding, by variable and unit; exit 2 when the store is damaged.",
)
@click.option(
    "--card",
    is_flag=True,
    help="Print the store's dataset card (provenance, "
    "schema, how to cite the map source, licence of the data).",
)
def inspect_command(store: str, as_json: bool, verify: bool, card: bool) -> None:
    """Describe a wdtgen store: variables, attributes, link-state counts, completeness, size.

    \b
    Examples:
      wdtgen inspect out/Bowlus.zarr
      wdtgen inspect out/Bowlus.zarr --verify        (exit 2 if any chunk is damaged)
      wdtgen inspect out/Bowlus.zarr --card
      wdtgen inspect out/Bowlus.zarr --json | jq .link_state_counts
    """
    from ..errors import StoreError
    from ..store.export import format_inspect, inspect_store
    from ..store.verify import verify_store

    if card:
        from ..store import store_status
        from ..store.card import dataset_card

        summary = inspect_store(store)
        text = summary["attributes"].get("dataset_card") or dataset_card(summary["attributes"])
        st = store_status(store)
        state = "complete" if st.complete else f"INCOMPLETE ({st.units_done}/{st.units_total})"
        click.echo(text.rstrip() + f"\n\nStatus: {state}.")
        return
    report = verify_store(store) if verify else None
    if as_json:
        summary = inspect_store(store)
        if report is not None:
            summary["verify"] = {
                "ok": report.ok,
                "seconds": report.seconds,
                "chunks_read": report.chunks_read,
                "damages": [d.__dict__ for d in report.damages],
            }
        click.echo(json.dumps(summary, indent=2, sort_keys=True, default=str))
    elif report is None or report.ok:
        click.echo(format_inspect(inspect_store(store)))
        if report is not None:
            click.echo("\nverify: " + report.format())
    if report is not None and not report.ok:
        raise StoreError(report.format())
