"""The one error the editing tools raise for user mistakes."""

from __future__ import annotations

__all__ = ["ToolError"]


class ToolError(ValueError):
    """A user-facing one-line message naming the tool and the problem,
    e.g. ``"cut: the stroke crosses no strand"``. Nothing was changed."""
