"""The ``hairsketch`` subcommands, registered by the modules that define them."""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["COMMANDS", "command", "registrar"]

#: name -> (help, fn(args), configure(parser)), in the order the modules register them.
COMMANDS: dict[str, tuple[str, Callable, Callable]] = {}


def registrar(table: dict[str, tuple[str, Callable, Callable]], what: str = "a subcommand"):
    """A decorator factory that registers ``fn(args)`` in ``table`` under a name, with its help and
    ``configure(parser)`` (which adds its options)."""

    def register(name: str, help: str, configure: Callable = lambda parser: None):
        def wrap(fn):
            table[name] = (help, fn, configure)
            return fn

        return wrap

    register.__doc__ = f"Register ``fn(args)`` as {what}; ``configure(parser)`` adds its options."
    return register


command = registrar(COMMANDS)
