"""cli: thin click adapters over the library API (errors -> exit codes in :mod:`.errors`)."""

from .app import cli


def main() -> None:
    cli(prog_name="wdtgen")


__all__ = ["cli", "main"]
