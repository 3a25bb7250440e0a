"""The session: an operation log with a cursor, undo and redo, saving and an autosave journal.

The state is the fold of ``operations[:cursor]`` (``KINDS[kind].apply``).
Every state along the log is kept (states share the recorded arrays, so a
state costs a few object references, not copies): undo and redo only move
the cursor. A new operation after an undo drops the redo branch. Memory is
the recorded outputs themselves; see docs/BENCHMARKS.md for a 50-step
session.

With a journal (``Session(journal=path)``), every new operation and every
cursor move is appended to it as it happens, so a crash loses at most the
step in progress; :meth:`Session.recover` rebuilds the session from it.
"""

from __future__ import annotations

import os
from collections.abc import Callable

from hairsketch.session.operations import KINDS, OperationError, State, make_op

__all__ = ["Session"]


class Session:
    """An undoable log of operations (plain dicts, see ``operations.py``)."""

    def __init__(
        self, meta: dict | None = None, journal: str | os.PathLike | None = None, overwrite: bool = False
    ):
        """``journal``: autosave every step to this file (an existing one is refused
        unless ``overwrite``: recover it first, see :meth:`recover`)."""
        self.meta = dict(meta or {})
        self.operations: list[dict] = []
        self._states: list[State] = [State()]
        self.cursor = 0
        self._journal = None
        if journal is not None:
            from hairsketch.session.fileformat import Journal

            self._journal = Journal.create(journal, self.meta, overwrite=overwrite)

    # -- the state ------------------------------------------------------------------
    @property
    def state(self) -> State:
        return self._states[self.cursor]

    @property
    def can_undo(self) -> bool:
        return self.cursor > 0

    @property
    def can_redo(self) -> bool:
        return self.cursor < len(self.operations)

    def __len__(self) -> int:
        return len(self.operations)

    def sketch_is_stale(self) -> bool:
        """Whether the current view's sketch predates the hair: the hair was last built or updated
        in another view after this view's sketch was drawn, so its mask may no longer be the hair's
        outline here (an Update takes it in full: the app shows the hair's outline instead)."""
        view = self.state.view
        for i in range(self.cursor - 1, -1, -1):
            kind, at = self.operations[i]["kind"], self._states[i + 1].view
            if kind in ("build", "edit"):
                return at != view
            if kind in ("sketch", "clear", "portrait") and at == view:
                return False
        return False

    # -- acting ---------------------------------------------------------------------
    def do(self, kind: str, params: dict | None = None, progress: Callable | None = None) -> State:
        """Compute ``kind`` on the current state and record it; returns the new state."""
        op = make_op(kind, params)
        op["outputs"] = KINDS[kind].compute(self.state, op["params"], progress)
        return self.record(op)

    def record(self, op: dict) -> State:
        """Append an operation whose outputs are known (drops any redo branch)."""
        kind = KINDS.get(op.get("kind"))
        if kind is None:
            raise OperationError(f"unknown operation {op.get('kind')!r}")
        new = kind.apply(self.state, op["params"], op["outputs"])
        del self.operations[self.cursor :]
        del self._states[self.cursor + 1 :]
        self.operations.append(op)
        self._states.append(new)
        self.cursor += 1
        if self._journal is not None:
            self._journal.append(op)  # also moves the journal's cursor past it
        return new

    def undo(self) -> State:
        if not self.can_undo:
            raise OperationError("nothing to undo")
        return self._move(self.cursor - 1)

    def redo(self) -> State:
        if not self.can_redo:
            raise OperationError("nothing to redo")
        return self._move(self.cursor + 1)

    def _move(self, cursor: int) -> State:
        self.cursor = cursor
        if self._journal is not None:
            self._journal.set_cursor(cursor)
        return self.state

    # -- documents and files ------------------------------------------------------
    def to_doc(self) -> dict:
        """The plain document that ``fileformat.save_session`` writes."""
        return {"meta": dict(self.meta), "cursor": self.cursor, "operations": list(self.operations)}

    @classmethod
    def from_doc(
        cls, doc: dict, journal: str | os.PathLike | None = None, overwrite: bool = False
    ) -> Session:
        """Fold a document's operations (no recomputation)."""
        from hairsketch.session.checks import check_op

        s = cls(doc.get("meta"))
        for i, op in enumerate(doc["operations"]):
            try:
                check_op(op, f"operation {i}")
                s._states.append(KINDS[op["kind"]].apply(s._states[-1], op["params"], op["outputs"]))
            except OperationError as e:
                raise (
                    e
                    if str(e).startswith(f"operation {i}")
                    else OperationError(f"operation {i} ({op['kind']}): {e}")
                ) from None
            except ValueError as e:
                raise OperationError(f"operation {i} ({op['kind']}): {e}") from None
            except (TypeError, KeyError, AttributeError, IndexError) as e:
                raise OperationError(f"operation {i} ({op['kind']}): {type(e).__name__}: {e}") from None
            s.operations.append(op)
        s.cursor = int(doc["cursor"])
        if journal is not None:
            from hairsketch.session.fileformat import Journal

            s._journal = Journal.from_document(journal, s.to_doc(), overwrite=overwrite)
        return s

    def save(self, path: str | os.PathLike) -> None:
        from hairsketch.session.fileformat import save_session

        save_session(path, self.to_doc())

    @classmethod
    def load(cls, path: str | os.PathLike) -> Session:
        from hairsketch.session.fileformat import SessionFileError, load_session

        doc = load_session(path)
        try:
            return cls.from_doc(doc)
        except OperationError as e:
            raise SessionFileError(path, str(e)) from None

    @classmethod
    def recover(cls, journal: str | os.PathLike) -> Session:
        """The session rebuilt from an autosave journal left by a crash."""
        from hairsketch.session.fileformat import SessionFileError, recover_journal

        doc = recover_journal(journal)
        try:
            return cls.from_doc(doc)
        except OperationError as e:
            raise SessionFileError(journal, str(e)) from None

    def flush_journal(self) -> None:
        """Wait until every step is on disk in the journal (one that writes behind, see
        :meth:`~hairsketch.session.journal.Journal.write_behind`); raises a failed write's error."""
        if self._journal is not None:
            self._journal.flush()

    def close(self) -> None:
        if self._journal is not None:
            self._journal.close()
            self._journal = None
