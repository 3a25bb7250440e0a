"""The document side of the window: new, open, save, export, recent files and the autosave journal.

:class:`DocumentActions` is mixed into :class:`~hairsketch.app.main_window.App`;
it uses the app's ``session``, ``config``, ``recent``, ``status``, ``error``,
``_ask`` and ``_refresh``. Files are the session's (``Session.save``,
``load_session``); strands export through ``save_strands``.

The journal lives at ``config.journal``. A start finding one left by a crash
offers to recover it (the old file is kept as ``*.bak``); a clean exit with
nothing unsaved removes it, and closing on unsaved work keeps it, so the next
start offers it back.
"""

from __future__ import annotations

import os
from pathlib import Path

import dearpygui.dearpygui as dpg

from hairsketch.session.session import Session

__all__ = ["DocumentActions"]


class DocumentActions:
    """File and journal actions of the app (see the module doc)."""

    def _start_journal(self, make, *args) -> None:
        """Replace the session by ``make(*args, journal=..., overwrite=True)``; falls back to no journal."""
        journal = Path(self.config.journal)
        try:
            journal.parent.mkdir(parents=True, exist_ok=True)
            session = make(*args, journal=journal, overwrite=True)
        except (OSError, ValueError) as e:
            self.status(f"autosave is off: {e}")
            session = make(*args)
        self.session.close()
        self.session = session

    def check_autosave(self) -> None:
        """Offer to recover the journal a crash left (``config.journal``), else start journaling there."""
        if Path(self.config.journal).exists():
            self.recovery_pending = True
            self._ask(
                "An autosaved session from a crash was found. Recover it?",
                [("Recover", self.recover_autosave), ("Discard", self.discard_autosave)],
            )
        else:
            self._start_journal(Session)

    def recover_autosave(self) -> None:
        from hairsketch.session.fileformat import SessionFileError
        from hairsketch.session.journal import recover_journal

        journal = Path(self.config.journal)
        self.recovery_pending = False
        try:
            doc = recover_journal(journal)
        except (SessionFileError, ValueError) as e:
            doc = None
            self.error(f"The autosave could not be recovered: {e}")
        try:
            os.replace(journal, journal.with_suffix(journal.suffix + ".bak"))  # kept, never overwritten
        except OSError:
            pass
        if doc is None:
            self._start_journal(Session)
            return
        self._start_journal(Session.from_doc, doc)
        self._saved_at = None
        self.status(f"recovered {len(self.session)} steps from the autosave")
        self._refresh()

    def discard_autosave(self) -> None:
        self.recovery_pending = False
        self._start_journal(Session)
        self.status("started a new session (the old autosave was discarded)")
        self._refresh()

    def new(self) -> None:
        self.cancel()
        self._start_journal(Session)
        self.path, self._saved_at = None, None
        self.status("new session")
        self._refresh()

    def open_path(self, path) -> bool:
        from hairsketch.session.fileformat import load_session

        path = Path(path)
        try:
            doc = load_session(path)
            Session.from_doc(doc)  # every operation checked before the current session goes
        except ValueError as e:
            self.error(f"Cannot open {path.name}: {e}")
            return False
        self.cancel()
        self._start_journal(Session.from_doc, doc)
        self.path, self._saved_at = path, self._mark()
        self.recent.add(path)
        self._fill_recent()
        self.status(f"opened {path} ({len(self.session)} steps)")
        self._refresh()
        return True

    def save(self) -> bool:
        if self.path is None:
            dpg.show_item(self._dialogs["save"])
            return False
        return self.save_path(self.path)

    def save_path(self, path) -> bool:
        path = Path(path)
        if path.suffix.lower() != ".hairsession":
            path = path.with_suffix(".hairsession")
        try:
            self.session.save(path)
        except (OSError, ValueError) as e:
            self.error(f"Cannot save {path.name}: {e}")
            return False
        self.path, self._saved_at = path, self._mark()
        self.recent.add(path)
        self._fill_recent()
        self.status(f"saved {path}")
        self._refresh()
        return True

    def export_path(self, path) -> bool:
        from hairsketch.strands.io import save_strands

        strands = self.session.state.strands
        if strands is None:
            self.error("Nothing to export yet: draw a mask and build the hair first.")
            return False
        try:
            save_strands(path, strands)
        except (OSError, ValueError) as e:
            self.error(f"Cannot export {Path(path).name}: {e}")
            return False
        self.status(f"exported {len(strands)} strands to {path}")
        return True

    def _mark(self) -> tuple:
        return (len(self.session), self.session.cursor, id(self.session.state))

    def close_session(self) -> None:
        """Close the session's journal; remove it unless work is unsaved (see :meth:`shutdown`)."""
        journaled = self.session._journal is not None
        self.session.close()
        if journaled and not self.recovery_pending and not self.dirty:
            Path(self.config.journal).unlink(missing_ok=True)

    @property
    def dirty(self) -> bool:
        """Whether the session has steps not saved to a file."""
        return len(self.session) > 0 and self._mark() != self._saved_at

    def guarded(self, action) -> None:
        """Run ``action`` (New, Open, Quit), after asking when unsaved work would be lost."""
        if not self.dirty:
            action()
            return
        self._ask("This session has unsaved changes. Discard them?", [("Discard", action), ("Keep", None)])
