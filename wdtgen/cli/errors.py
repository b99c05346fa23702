"""The one place where library errors become messages and exit codes.

0 ok, 2 bad input (:class:`wdtgen.errors.InputError`, click usage errors), 1 internal error,
141 (128 + SIGPIPE, as other Unix tools) quietly when the reader of the output went away
(``wdtgen maps list | head``). Set ``WDTGEN_DEBUG=1`` to see the traceback of an internal error.
"""

from __future__ import annotations

import os
import sys
import traceback

import click

from ..errors import InputError

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_PIPE = 0, 1, 2, 141


def quiet_broken_pipe() -> None:
    """Point stdout at /dev/null so the interpreter's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # e.g. a test runner's captured stdout
        pass


class ErrorMappingGroup(click.Group):
    """A click group whose invocation maps wdtgen errors to exit codes."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except (click.exceptions.Exit, click.exceptions.Abort, click.ClickException):
            raise
        except BrokenPipeError:
            quiet_broken_pipe()
            ctx.exit(EXIT_PIPE)
        except InputError as exc:
            click.secho(f"error: {exc}", fg="red", err=True)
            ctx.exit(EXIT_INPUT)
        except KeyboardInterrupt:
            click.echo("interrupted", err=True)
            ctx.exit(130)
        except Exception as exc:  # noqa: BLE001 - the one catch-all, by design
            if os.environ.get("WDTGEN_DEBUG"):
                traceback.print_exc(file=sys.stderr)
            click.secho(
                f"internal error: {type(exc).__name__}: {exc}\n"
                "This is a bug in wdtgen; rerun with WDTGEN_DEBUG=1 for the traceback and "
                "report it.",
                fg="red",
                err=True,
            )
            ctx.exit(EXIT_INTERNAL)
