"""The ``hairsketch`` subcommands, registered by the modules that define them."""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["COMMANDS", "command"]

#: name -> (help, fn(args), configure(parser)), in the order the modules register them.
COMMANDS: dict[str, tuple[str, Callable, Callable]] = {}


def command(name: str, help: str, configure: Callable = lambda parser: None):
    """Register ``fn(args)`` as a subcommand; ``configure(parser)`` adds its options."""

    def wrap(fn):
        COMMANDS[name] = (help, fn, configure)
        return fn

    return wrap
