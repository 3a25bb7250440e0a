"""What every ``hairsketch`` command shares around its work: one-line errors, warnings and no partial outputs.

:func:`guarded` runs a parsed command:

- its output files are checked first (folder exists, not a folder), then all
  its writes are staged (``fileio.transaction``): a command that fails leaves
  none of its outputs, a command that succeeds renames them all into place;
- an :class:`~hairsketch.limits.InputWarning` prints as one line
  ``hairsketch CMD: warning: ...``;
- every exception prints as one line ``hairsketch CMD: error: ...`` (exit 2;
  3 for an internal error, 130 for Ctrl-C) unless ``--debug`` or
  ``HAIRSKETCH_DEBUG`` asks for the traceback.
"""

from __future__ import annotations

import os
import sys
import warnings

__all__ = ["guarded", "check_count", "warn_frame", "warn_field_frame", "OUTPUTS"]

#: command -> the argument names that are output files (the rest are inputs).
OUTPUTS = {
    "render": ("out",),
    "maps": ("out", "npz", "sketch"),
    "convert": ("dst",),
    "voxelize": ("out",),
    "grow": ("out",),
    "build": ("out", "field", "maps"),
    "replay": ("export",),
    "export": ("out",),
}


def _one_line(text: str) -> str:
    return " ".join(str(text).split()) or "(no message)"


def _warn(command: str, message: str) -> None:
    print(f"hairsketch {command}: warning: {_one_line(message)}", file=sys.stderr)


def check_count(option: str, value: int, key: str) -> None:
    """Refuse an option value below 1 or over limit ``key`` (``hairsketch.limits``)."""
    from hairsketch.limits import LIMITS, limit

    if value < 1:
        raise ValueError(f"{option} must be at least 1, got {value}")
    if value > limit(key):
        raise ValueError(
            f"{option} {value:,} is over the limit of {limit(key):,} "
            f"(raise it with the environment variable {LIMITS[key].env})"
        )


def warn_frame(path, strands, *, fitted: bool = False) -> None:
    """Warn (one line each) when strands lie mostly outside the box or off the scalp."""
    from hairsketch.strands.frame_check import strand_frame_problems

    for problem in strand_frame_problems(strands):
        if fitted and problem.startswith("another project"):
            continue
        warnings.warn(_FrameWarning(f"{os.fsdecode(path)}: {problem}"), stacklevel=2)


def warn_field_frame(path, field, bust=None) -> None:
    from hairsketch.strands.frame_check import field_frame_problems

    for problem in field_frame_problems(field.occupancy, field.box, bust):
        warnings.warn(_FrameWarning(f"{os.fsdecode(path)}: {problem}"), stacklevel=2)


class _FrameWarning(UserWarning):
    """A frame-check warning (printed by :func:`guarded` like an InputWarning)."""


def guarded(args, parser) -> int:
    """Run ``args.func(args)`` as the module doc says; returns the exit status."""
    from hairsketch.fileio import check_output, transaction
    from hairsketch.limits import InputWarning

    command = args.command
    debug = args.debug or bool(os.environ.get("HAIRSKETCH_DEBUG"))
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", InputWarning)
            warnings.simplefilter("always", _FrameWarning)
            try:
                outputs = [getattr(args, name, None) for name in OUTPUTS.get(command, ())]
                for out in outputs:
                    if out:
                        check_output(out)
                if command in OUTPUTS:
                    with transaction():
                        args.func(args)
                else:
                    args.func(args)
            finally:
                for w in caught:
                    if issubclass(w.category, (InputWarning, _FrameWarning)):
                        _warn(command, str(w.message))
                    else:
                        warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    except KeyboardInterrupt:
        print("hairsketch: interrupted", file=sys.stderr)
        return 130
    except SystemExit:
        raise
    except (ValueError, OSError) as e:
        if debug:
            raise
        where = f" ({e.filename})" if isinstance(e, OSError) and getattr(e, "filename", None) else ""
        msg = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
        print(f"hairsketch {command}: error: {_one_line(msg)}{where}", file=sys.stderr)
        return 2
    except MemoryError:
        if debug:
            raise
        print(
            f"hairsketch {command}: error: out of memory (the input limits are in docs/SECURITY.md; "
            "lower one with its HAIRSKETCH_MAX_* variable)",
            file=sys.stderr,
        )
        return 2
    except Exception as e:
        if debug:
            raise
        print(
            f"hairsketch {command}: internal error: {type(e).__name__}: {_one_line(e)} "
            "(run with --debug for the traceback, and please report it)",
            file=sys.stderr,
        )
        return 3
    return 0
