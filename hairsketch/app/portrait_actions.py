"""The window's side of portrait import: find the face, correct the alignment by hand, accept.

:class:`PortraitActions` is mixed into :class:`~hairsketch.app.main_window.App`
(as :class:`~hairsketch.app.edit_actions.EditActions` is); it uses the app's
``session``, ``worker``, ``sketch_panel``, ``status``, ``error``, ``_start``
and ``_refresh``.

1. File > Import portrait... reads the photo and, on the worker (progress in
   the status bar), finds the face and fits the alignment in the current view
   (:func:`hairsketch.tools.portrait.build.locate`; with no face, a first
   placement to correct by hand).
2. Until the user accepts, an :class:`~hairsketch.app.portrait_tool.AlignTool`
   holds the alignment: the panel shows the photo moved by it with the face
   box, the landmarks and the bust's landmarks (crosses) where they should
   land; drag moves, Shift+drag turns, the wheel scales, Ctrl+wheel turns.
   Accept (the toolbar button or Enter) records the ``portrait`` operation
   with the alignment (its mask and map on the worker); Cancel (Esc) drops it.
3. After that the automatic mask is the view's sketch mask (Mask + / Mask -
   edit it) and the photo's root-to-tip map is drawn over it as short lines
   (the toolbar's "Photo orientation"); Build then takes the photo's map on the
   edited mask, Update in a view with a photo feeds it to V2VNet.
"""

from __future__ import annotations

import dearpygui.dearpygui as dpg
import numpy as np

from hairsketch.app.portrait_tool import AlignTool

__all__ = ["ALIGN_HINT", "PortraitActions"]

ALIGN_HINT = "drag moves, wheel scales, Shift+drag or Ctrl+wheel turns; Enter accepts, Esc cancels"


class PortraitActions:
    """Portrait actions of the app (see the module doc)."""

    aligning: AlignTool | None = None
    show_photo_orientation: bool = True

    def import_portrait(self, path) -> None:
        """File > Import portrait...: find the face and fit the alignment on the worker; the user
        then corrects and accepts it (:meth:`accept_alignment`)."""
        if self.worker.busy:
            self.error("wait for the running build to finish before importing a photo")
            return
        try:
            from hairsketch.tools.portrait.image import photo_bytes

            image = photo_bytes(path)
        except ValueError as e:
            self.error(str(e))
            return
        from hairsketch.tools.portrait.build import locate

        view = self.session.state.view

        def work(progress):
            progress("face")
            return image, view, locate(image, view)

        self.end_alignment()
        self._build_from = self.session.state
        self.worker.call("locate", work)
        self._started = True  # one frame shows the progress bar (the loop does not linger into the work)
        dpg.set_value(self._progress, 0.05)
        dpg.configure_item(self._progress, overlay="finding the face")
        self.status("finding the face...")

    def _located(self, ev) -> None:
        """The worker found the face: show the photo and its overlay for correction."""
        image, view, found = ev.result
        if self.session.state.view != view:
            self.status("the view turned while the face was being found; import the photo again")
            return
        face = found.face
        self.aligning = AlignTool(
            found.alignment,
            None if face is None else np.asarray(face.box),
            None if face is None else np.asarray(face.landmarks),
            view,
            tuple(found.photo.shape[:2]),
            self.sketch_panel.size,
            found.note,
        )
        self._align_image, self._align_in = image, self.session
        self.sketch_panel.align, self.sketch_panel.align_rgb = self.aligning, found.photo
        dpg.show_item(self._align_group)
        note = f"{found.note}; " if found.note else "face found; "
        self.status(f"{note}{ALIGN_HINT}")
        self._refresh()

    def accept_alignment(self) -> None:
        """Accept (Enter): record the ``portrait`` operation with the alignment as corrected; the
        worker segments the hair and extracts its orientation."""
        tool = self.aligning
        if tool is None or self.worker.busy:
            return
        params = tool.params(self._align_image)
        self.end_alignment()
        self._start("portrait", params, "segmenting the hair and its orientation...")

    def reset_alignment(self) -> None:
        if self.aligning is not None:
            self.aligning.reset()
            self.sketch_panel.refresh()

    def end_alignment(self) -> None:
        """Drop the alignment in progress (Cancel, Esc), if any."""
        if self.aligning is None:
            return
        self.aligning = None
        self.sketch_panel.align, self.sketch_panel.align_rgb = None, None
        dpg.hide_item(self._align_group)
        self._refresh()

    def set_photo_opacity(self, value: float) -> None:
        self.photo_opacity = float(np.clip(value, 0.0, 1.0))
        self.sketch_panel.align_opacity = self.photo_opacity
        self._refresh()

    def set_show_photo_orientation(self, on: bool) -> None:
        """The toolbar's "Photo orientation": the photo's map as short lines over the sketch."""
        self.show_photo_orientation = bool(on)
        dpg.set_value(self._photo_orient_box, self.show_photo_orientation)
        self._refresh()

    def _photo(self, st):
        """The current view's photo in the sketch frame and its opacity, or None (cached)."""
        p = st.portrait
        if p is None:
            return None
        key = (id(p["image"]), p["alignment"].tobytes())
        if getattr(self, "_photo_key", None) != key:
            from hairsketch.tools.portrait.align import Alignment, warp
            from hairsketch.tools.portrait.image import read_photo

            self._photo_key = key
            self._photo_rgb = warp(read_photo(p["image"]), Alignment(p["alignment"]), 512)[0]
        return self._photo_rgb, getattr(self, "photo_opacity", 0.6)

    def _photo_glyphs(self, st) -> np.ndarray | None:
        """The photo's root-to-tip map on the current mask (what Build would use there, as far as
        it was computed: cells the user added to the mask show once built), or None."""
        p = st.portrait
        if p is None or not self.show_photo_orientation or st.sketch is None:
            return None
        key = (st.sketch, id(p["orientation"]))  # states are immutable: the same sketch, the same glyphs
        if getattr(self, "_glyph_key", None) != key:
            mask = st.sketch.rasterize()[1]
            self._glyph_key, self._glyph_map = key, np.where(mask, np.asarray(p["orientation"]), 0.0)
        return self._glyph_map
