"""The recent-files list, kept in a small JSON file (``~/.config/hairsketch/recent.json``).

``{"recent": ["/abs/path.hairsession", ...]}``, newest first, at most
``limit`` entries. A missing or damaged file reads as an empty list (it is
a convenience, never worth an error); writes are atomic.
"""

from __future__ import annotations

import json
from pathlib import Path

from hairsketch.fileio import atomic_write

__all__ = ["RecentFiles"]


class RecentFiles:
    """Recent session files stored at ``path``."""

    def __init__(self, path, limit: int = 10):
        self.path, self.limit = Path(path), int(limit)

    def load(self) -> list[Path]:
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
            items = data["recent"]
        except (OSError, ValueError, KeyError, TypeError):
            return []
        if not isinstance(items, list):
            return []
        return [Path(p) for p in items if isinstance(p, str)][: self.limit]

    def add(self, path) -> list[Path]:
        """Put ``path`` first (once); returns the new list. Failing to write is ignored."""
        p = Path(path).resolve()
        items = [p] + [q for q in self.load() if q != p]
        items = items[: self.limit]
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            text = json.dumps({"recent": [str(q) for q in items]}, indent=1)
            atomic_write(self.path, text.encode("utf-8"))
        except OSError:
            pass
        return items
