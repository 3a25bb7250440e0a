"""The document side of the window: new, open, save, export, recent files and the autosave journal.

:class:`DocumentActions` is mixed into :class:`~hairsketch.app.main_window.App`;
it uses the app's ``session``, ``config``, ``recent``, ``status``, ``error``,
``_ask`` and ``_refresh``. Files are the session's (``Session.save``,
``load_session``); strands export through ``save_strands``.

Each instance journals to a file of its own (``app.slot``, a
:class:`~hairsketch.session.instance.JournalSlot` in ``config.journal_dir``).
A start offers every journal that a crashed instance left (or one that
exited on unsaved work), whatever file it opens; a dealt-with journal is
kept as ``*.bak``. A recovered session keeps the file it came from. A clean
exit with nothing unsaved removes the instance's journal; closing on unsaved
work keeps it, so the next start offers it back.

Saving also stores the window's view state (the strand camera) in the
file's meta under ``VIEW_STATE``: it is not an operation, so undo never
moves the camera.
"""

from __future__ import annotations

import os
from pathlib import Path

import dearpygui.dearpygui as dpg

from hairsketch.session.session import Session

__all__ = ["DocumentActions", "VIEW_STATE", "export_target"]

VIEW_STATE = "app.view"
"""The meta key of the window's view state in a saved session (docs/SESSION_FORMAT.md)."""
_CAMERA_FIELDS = ("target", "distance", "yaw", "pitch", "fov", "ortho_height", "near", "far")


class DocumentActions:
    """File and journal actions of the app (see the module doc)."""

    def _start_journal(self, make, *args) -> None:
        """Replace the session by ``make(*args, journal=...)`` journaling to this instance's slot.

        The new journal is written beside the slot's and renamed over it once
        complete, so a failure keeps the current session's journal intact.
        Without a slot (or when the folder cannot be written) autosave is off.
        """
        session = None
        if self.slot is not None:
            fresh = self.slot.journal.with_name(self.slot.journal.name + ".new")
            try:
                session = make(*args, journal=fresh, overwrite=True)
                os.replace(fresh, self.slot.journal)  # the open journal follows its file
                j = session._journal
                j.path, j.name = self.slot.journal, os.fsdecode(self.slot.journal)
                j.write_behind()  # a build's record (megabytes) is written off the UI thread
            except (OSError, ValueError) as e:
                if session is not None:
                    session.close()
                    session = None
                fresh.unlink(missing_ok=True)
                self.status(f"autosave is off: {e}")
        if session is None:
            session = make(*args)
        self.session.close()
        self.session = session

    def _set_path(self, path) -> None:
        self.path = None if path is None else Path(path)
        if self.slot is not None:
            self.slot.set_file(self.path)

    def check_autosave(self) -> None:
        """Offer every journal a crashed (or unsaved-exited) instance left, one prompt each."""
        from hairsketch.session.instance import find_orphans

        if self.slot is None:
            return
        try:
            self._orphans = find_orphans(self.slot.folder, exclude=[self.slot.journal])
        except OSError as e:
            self._orphans = []
            self.status(f"cannot look for autosaves: {e}")
        self._offer_next()

    def _offer_next(self) -> None:
        self.recovery_pending = bool(self._orphans)
        if not self._orphans:
            return
        o = self._orphans[0]
        import time

        when = time.strftime("%Y-%m-%d %H:%M", time.localtime(o.mtime))
        what = f"work on {o.file.name}" if o.file is not None else "an untitled session"
        more = f" ({len(self._orphans) - 1} more after this one)" if len(self._orphans) > 1 else ""
        self._ask(
            f"An autosave left by a crash or an exit without saving was found: {what}, last changed "
            f"{when}{more}. Recover it? (Later keeps it for the next start.)",
            [
                ("Recover", lambda: self.guarded(self.recover_autosave)),
                ("Discard", self.discard_autosave),
                ("Later", self.later_autosave),
            ],
        )

    def recover_autosave(self) -> None:
        """Replace the session by the first offered orphan's work; it keeps its file name.

        The orphan is moved to a ``*.bak`` name that is never overwritten.
        """
        from hairsketch.session.fileformat import SessionFileError
        from hairsketch.session.instance import retire
        from hairsketch.session.journal import recover_journal

        if not self._orphans:
            return
        o = self._orphans.pop(0)
        try:
            doc = recover_journal(o.journal)
            Session.from_doc(doc)  # every operation checked before the current session goes
        except (SessionFileError, ValueError) as e:
            doc = None
            self.error(f"The autosave could not be recovered (it is kept as a .bak file): {e}")
        try:
            retire(o)
        except OSError:
            pass
        if doc is not None:
            self.cancel()
            self._start_journal(Session.from_doc, doc)
            self._set_path(o.file)
            self._saved_at = None
            self._restore_view_state(doc.get("meta"))
            where = f" (of {o.file.name})" if o.file is not None else ""
            self.status(f"recovered {len(self.session)} steps from the autosave{where}")
            self._refresh()
        self._offer_next()

    def discard_autosave(self) -> None:
        """Drop the first offered orphan (moved to a ``*.bak`` name, never deleted)."""
        from hairsketch.session.instance import retire

        if self._orphans:
            try:
                retire(self._orphans.pop(0))
            except OSError:
                pass
            self.status("the old autosave was discarded (kept as a .bak file)")
        self._offer_next()

    def later_autosave(self) -> None:
        """Keep every offered orphan as it is: the next start offers them again."""
        self._orphans = []
        self._offer_next()

    def new(self) -> None:
        self.cancel()
        self._start_journal(Session)
        self._set_path(None)
        self._saved_at = None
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
        self._set_path(path)
        self._saved_at = self._mark()
        self._restore_view_state(doc.get("meta"))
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
        self.session.meta[VIEW_STATE] = self._view_state()
        try:
            self.session.save(path)
        except (OSError, ValueError) as e:
            self.error(f"Cannot save {path.name}: {e}")
            return False
        self._set_path(path)
        self._saved_at = self._mark()
        self.recent.add(path)
        self._fill_recent()
        self.status(f"saved {path}")
        self._refresh()
        return True

    def export_path(self, path) -> bool:
        """Export the current hair to ``path``; its extension picks the format (unknown: refused)."""
        from hairsketch.strands.io import FORMATS, save_strands

        strands = self.session.state.strands
        if strands is None:
            self.error("Nothing to export yet: draw a mask and build the hair first.")
            return False
        ext = Path(path).suffix.lower()
        if ext not in FORMATS:
            what = f"the extension {ext!r}" if ext else "no extension"
            self.error(
                f"Cannot export {Path(path).name}: {what} is not a strand format; "
                f"use one of {', '.join(FORMATS)}"
            )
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
        """Close the session's journal and give up this instance's slot: the journal is
        removed unless work is unsaved (then the next start offers it back)."""
        self.session.close()
        if self.slot is not None:
            self.slot.release(keep_journal=self.dirty)
            self.slot = None

    # -- view state (saved in the file's meta, not an operation) --------------------------
    def _view_state(self) -> dict:
        """The strand camera and the follow option, as plain values (docs/SESSION_FORMAT.md)."""
        from dataclasses import asdict

        cam = asdict(self.strand_panel.control.camera)
        cam["target"] = [float(v) for v in cam["target"]]
        return {"camera": cam, "follow": bool(self.follow_view)}

    def _restore_view_state(self, meta) -> None:
        """Put back the camera a file saved; a missing or malformed one keeps the current camera."""
        from hairsketch.app.camera import OrbitCamera

        state = meta.get(VIEW_STATE) if isinstance(meta, dict) else None
        if not isinstance(state, dict):
            return
        cam = state.get("camera")
        try:
            camera = OrbitCamera(**{k: cam[k] for k in _CAMERA_FIELDS if k in cam})
        except (TypeError, ValueError, KeyError):
            return
        self.strand_panel.set_camera(camera)
        if isinstance(state.get("follow"), bool):
            self.set_follow_view(state["follow"])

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


def export_target(data: dict) -> str | None:
    """The path the user typed in the export dialog (``data``: dearpygui's dialog result).

    The dialog appends its current filter's extension to whatever was typed
    (``hair.abc`` with the ``.obj`` filter comes back as ``hair.abc.obj``):
    a typed extension wins, and a name typed without one gets ``.obj``.
    """
    path = data.get("file_path_name") if isinstance(data, dict) else None
    if not path:
        return None
    filt = str(data.get("current_filter") or "")
    p = Path(path)
    if filt not in ("", ".*") and p.name.lower().endswith(filt.lower()):
        typed = p.with_name(p.name[: -len(filt)])
        if typed.suffix:
            return str(typed)
    if filt == ".*" and not p.suffix:
        return str(p.with_suffix(".obj"))
    return str(p)
