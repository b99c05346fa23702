"""cli: thin click adapters over the library API (errors -> exit codes in :mod:`.errors`)."""

from .app import cli


def main() -> None:
    import sys

    from .errors import EXIT_PIPE, quiet_broken_pipe

    try:
        cli(prog_name="wdtgen")
    except BrokenPipeError:  # raised while click itself writes (help, usage errors)
        quiet_broken_pipe()
        sys.exit(EXIT_PIPE)


__all__ = ["cli", "main"]
