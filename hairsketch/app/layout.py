"""The widgets of the main window: menus, toolbar, the two panels, the status bar, dialogs.

``make_ui(app)`` builds them and wires each one to an :class:`App` action;
``relayout(app)`` (called by the app when the viewport's size changed) fits
the panels to the viewport (the sketch panel square
on the left, the strand view taking the rest).
"""

from __future__ import annotations

import os

import dearpygui.dearpygui as dpg

from hairsketch.app.sketch_panel import SketchPanel
from hairsketch.app.strand_panel import StrandPanel
from hairsketch.core.frame import View

__all__ = ["fill_recent", "make_ui", "relayout"]

FONT = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"
CHROME_H = 156  # menu, two toolbar rows, the hint line, status bar and padding, pixels
HINT_H = 24
PAD = 8


def _panel_sizes(width: int, height: int) -> tuple[int, tuple[int, int]]:
    """The sketch panel side and the strand view (w, h) for a viewport of ``width`` x ``height``."""
    h = max(height - CHROME_H, 128)
    side = int(min(h, (width - 3 * PAD) * 0.5))
    return side, (max(width - side - 4 * PAD, 64), side)


def _theme():
    with dpg.theme() as theme:
        with dpg.theme_component(dpg.mvAll):
            dpg.add_theme_color(dpg.mvThemeCol_WindowBg, (30, 31, 34))
            dpg.add_theme_color(dpg.mvThemeCol_ChildBg, (30, 31, 34))
            dpg.add_theme_color(dpg.mvThemeCol_Button, (58, 62, 72))
            dpg.add_theme_color(dpg.mvThemeCol_ButtonHovered, (78, 90, 112))
            dpg.add_theme_color(dpg.mvThemeCol_FrameBg, (46, 48, 54))
            dpg.add_theme_color(dpg.mvThemeCol_SliderGrab, (110, 150, 220))
            dpg.add_theme_color(dpg.mvThemeCol_CheckMark, (120, 180, 255))
            dpg.add_theme_color(dpg.mvThemeCol_PlotHistogram, (90, 150, 230))
            dpg.add_theme_style(dpg.mvStyleVar_FrameRounding, 4)
            dpg.add_theme_style(dpg.mvStyleVar_FramePadding, 7, 4)
            dpg.add_theme_style(dpg.mvStyleVar_ItemSpacing, 8, 6)
            dpg.add_theme_style(dpg.mvStyleVar_WindowPadding, PAD, 6)
    return theme


def _accent():
    with dpg.theme() as theme:
        with dpg.theme_component(dpg.mvButton):
            dpg.add_theme_color(dpg.mvThemeCol_Button, (40, 110, 200))
            dpg.add_theme_color(dpg.mvThemeCol_ButtonHovered, (60, 135, 230))
    return theme


def _on_key(app, key: int) -> None:
    ctrl = dpg.is_key_down(dpg.mvKey_LControl) or dpg.is_key_down(dpg.mvKey_RControl)
    shift = dpg.is_key_down(dpg.mvKey_LShift) or dpg.is_key_down(dpg.mvKey_RShift)
    if ctrl and key == dpg.mvKey_Z:
        app.redo() if shift else app.undo()
    elif ctrl and key == dpg.mvKey_Y:
        app.redo()
    elif ctrl and key == dpg.mvKey_S:
        app.save()
    elif ctrl and key == dpg.mvKey_O:
        app.guarded(lambda: dpg.show_item(app._dialogs["open"]))
    elif ctrl and key == dpg.mvKey_Q:
        app.guarded(dpg.stop_dearpygui)
    elif ctrl and key == dpg.mvKey_B:
        app.build()
    elif not ctrl and dpg.is_item_hovered(app.strand_panel.image) and key in (dpg.mvKey_F, dpg.mvKey_R):
        app.strand_panel.key("f" if key == dpg.mvKey_F else "r")


def _dialog(app, name: str, label: str, exts, action):
    def done(sender, data):
        path = data.get("file_path_name") if isinstance(data, dict) else None
        if path:
            action(path)

    with dpg.file_dialog(
        label=label, show=False, callback=done, width=700, height=420, modal=True, default_path=os.getcwd()
    ) as tag:
        for e in exts:
            dpg.add_file_extension(e)
    app._dialogs[name] = tag


def make_ui(app) -> None:
    """Build every widget of ``app``'s window (see the module doc)."""
    w, h = app.config.size
    dpg.configure_app(manual_callback_management=True)  # callbacks run in App.frame, on the UI thread
    dpg.create_viewport(title="hairsketch", width=int(w), height=int(h), vsync=app.config.vsync)
    if os.path.exists(FONT):
        with dpg.font_registry():
            dpg.bind_font(dpg.add_font(FONT, 15))
    dpg.bind_theme(_theme())
    app._dialogs = {}
    _dialog(app, "open", "Open a session", (".hairsession",), app.open_path)
    _dialog(app, "save", "Save the session as", (".hairsession",), app.save_path)
    _dialog(
        app,
        "export",
        "Export the strands",
        (".obj", ".abc", ".usd", ".usda", ".usdc", ".data", ".hair"),
        app.export_path,
    )
    _dialog(app, "portrait", "Import a portrait", (".jpg", ".jpeg", ".png", ".*"), app.import_portrait)
    side, strand_size = _panel_sizes(int(w), int(h))
    with dpg.window(tag="main", menubar=True, no_scrollbar=True) as app._window:
        with dpg.menu_bar():
            with dpg.menu(label="File"):
                dpg.add_menu_item(label="New", callback=lambda: app.guarded(app.new))
                dpg.add_menu_item(
                    label="Open...",
                    shortcut="Ctrl+O",
                    callback=lambda: app.guarded(lambda: dpg.show_item(app._dialogs["open"])),
                )
                dpg.add_menu_item(label="Save", shortcut="Ctrl+S", callback=lambda: app.save())
                dpg.add_menu_item(label="Save As...", callback=lambda: dpg.show_item(app._dialogs["save"]))
                dpg.add_menu_item(
                    label="Export strands...", callback=lambda: dpg.show_item(app._dialogs["export"])
                )
                dpg.add_menu_item(
                    label="Import portrait...", callback=lambda: dpg.show_item(app._dialogs["portrait"])
                )
                dpg.add_slider_float(
                    label="photo opacity",
                    default_value=0.6,
                    min_value=0.0,
                    max_value=1.0,
                    width=120,
                    callback=lambda s, v: app.set_photo_opacity(v),
                )
                app._recent_menu = dpg.add_menu(label="Recent files")
                dpg.add_separator()
                dpg.add_menu_item(
                    label="Quit", shortcut="Ctrl+Q", callback=lambda: app.guarded(dpg.stop_dearpygui)
                )
            with dpg.menu(label="Edit"):
                dpg.add_menu_item(label="Undo", shortcut="Ctrl+Z", callback=lambda: app.undo())
                dpg.add_menu_item(label="Redo", shortcut="Ctrl+Shift+Z / Ctrl+Y", callback=lambda: app.redo())
                dpg.add_menu_item(label="Clear sketch", callback=lambda: app.clear())
                dpg.add_menu_item(label="Rebuild from this view alone", callback=lambda: app.build_single())
            with dpg.menu(label="View"):
                dpg.add_menu_item(label="Frame the hair (F)", callback=lambda: app.strand_panel.key("f"))
                dpg.add_menu_item(label="Reset the camera (R)", callback=lambda: app.strand_panel.key("r"))
        with dpg.group(horizontal=True):
            app._tool_radio = dpg.add_radio_button(
                list(TOOLS),
                horizontal=True,
                default_value="Mask +",
                callback=lambda s, v: app.set_tool(TOOLS[v]),
            )
            dpg.add_spacer(width=6)
            dpg.add_button(label="Clear", callback=lambda: app.clear())
            dpg.add_button(label="Undo", callback=lambda: app.undo())
            dpg.add_button(label="Redo", callback=lambda: app.redo())
            app._orient_box = dpg.add_checkbox(
                label="Orientation map", callback=lambda s, v: app.set_show_orientation(v)
            )
            dpg.add_spacer(width=10)
            app._build_button = dpg.add_button(label="Build", width=90, callback=lambda: app.build())
            dpg.bind_item_theme(app._build_button, _accent())
            dpg.add_button(label="Cancel", callback=lambda: app.cancel())
        with dpg.group(horizontal=True):
            dpg.add_text("Sketch view:")
            app._sliders = []
            for name, lo, hi in (("yaw", -180, 180), ("pitch", -60, 60), ("roll", -45, 45)):
                dpg.add_text(name, color=(160, 170, 185))
                app._sliders.append(
                    dpg.add_slider_float(
                        label=f"##{name}",
                        min_value=lo,
                        max_value=hi,
                        width=120,
                        format="%.0f deg",
                        callback=lambda s, v: _slid(app),
                    )
                )
            dpg.add_button(label="Front", callback=lambda: app.set_view(View()))
            dpg.add_button(label="Side", callback=lambda: app.set_view(View(90.0)))
            dpg.add_button(label="Sketch from viewer angle", callback=lambda: app.sketch_from_viewer())
        with dpg.group(horizontal=True):
            app._sketch_child = dpg.add_child_window(
                width=side, height=side + HINT_H, border=False, no_scrollbar=True
            )
            app.sketch_panel = SketchPanel(app._sketch_child, app.bust, side)
            app._hint = dpg.add_text(HINTS["mask_add"], parent=app._sketch_child, color=(150, 160, 175))
            app._strand_child = dpg.add_child_window(
                width=strand_size[0], height=strand_size[1] + HINT_H, border=False, no_scrollbar=True
            )
            app.strand_panel = StrandPanel(app._strand_child, app.bust, strand_size, app.config.samples)
            dpg.add_text(
                "3D view: drag orbits, right-drag pans, wheel zooms, F frames, R resets",
                parent=app._strand_child,
                color=(150, 160, 175),
            )
        with dpg.group(horizontal=True):
            app._progress = dpg.add_progress_bar(default_value=0.0, width=170, overlay="")
            app._timings = dpg.add_text("", color=(150, 160, 175))
            app._fps = dpg.add_text("", color=(150, 160, 175))
            app._status = dpg.add_text(
                "Draw the hair's outline with Mask +, then strokes root to tip; Build."
            )
    with dpg.window(
        label="hairsketch", modal=True, show=False, no_resize=True, width=460, autosize=True
    ) as app._modal:
        app._modal_text = dpg.add_text("", wrap=440)
        app._modal_buttons = dpg.add_group(horizontal=True)
    with dpg.handler_registry():
        dpg.add_key_press_handler(callback=lambda s, key: _on_key(app, key))
        dpg.add_mouse_wheel_handler(callback=lambda s, steps: app.strand_panel.scroll(steps))
    dpg.set_primary_window("main", True)
    dpg.setup_dearpygui()
    dpg.show_viewport()
    fill_recent(app)


TOOLS = {"Mask +": "mask_add", "Mask -": "mask_sub", "Stroke": "stroke", "Eraser": "eraser"}
HINTS = {
    "mask_add": "Mask +: drag a loop around where the hair should be",
    "mask_sub": "Mask -: drag a loop around a part to cut out of the mask",
    "stroke": "Stroke: draw along the hair flow, from root to tip",
    "eraser": "Eraser: drag over strokes or mask parts to remove them",
}


def _slid(app) -> None:
    """A view slider moved: preview the bust now, commit the view when the mouse is released."""
    view = View(*(float(dpg.get_value(t)) for t in app._sliders))
    app._pending_view = view
    app.sketch_panel.preview_view(view)


def fill_recent(app) -> None:
    dpg.delete_item(app._recent_menu, children_only=True)
    items = app.recent.load()
    if not items:
        dpg.add_menu_item(label="(none)", enabled=False, parent=app._recent_menu)
    for p in items:
        dpg.add_menu_item(
            label=str(p),
            parent=app._recent_menu,
            callback=lambda s, a, u: app.guarded(lambda: app.open_path(u)),
            user_data=str(p),
        )


def relayout(app) -> None:
    w, h = dpg.get_viewport_client_width(), dpg.get_viewport_client_height()
    side, strand = _panel_sizes(w, h)
    dpg.configure_item(app._sketch_child, width=side, height=side + HINT_H)
    dpg.configure_item(app._strand_child, width=strand[0], height=strand[1] + HINT_H)
    app.sketch_panel.resize(side)
    app.strand_panel.resize(strand)
