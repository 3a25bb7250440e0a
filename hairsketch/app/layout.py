"""The widgets of the main window: menus, toolbar, the two panels, the status bar, dialogs.

``make_ui(app)`` builds them and wires each one to an :class:`App` action;
``relayout(app)`` (called by the app when the viewport's size changed) fits
the panels to the viewport (the sketch panel square
on the left, the strand view taking the rest).
"""

from __future__ import annotations

import os

import dearpygui.dearpygui as dpg

from hairsketch.app.documents import export_target
from hairsketch.app.edit_tools import BRUSH_RANGE, RADIUS_RANGE, SELECT_MODES, EditTools
from hairsketch.app.sketch_panel import SketchPanel
from hairsketch.app.strand_panel import StrandPanel
from hairsketch.core.frame import View

__all__ = ["fill_recent", "make_ui", "relayout"]

FONT = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"
CHROME_H = 190  # menu, three toolbar rows, the hint line, status bar and padding, pixels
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
    elif app.aligning is not None and key in (dpg.mvKey_Return, dpg.mvKey_Escape) and not _typing(app):
        app.accept_alignment() if key == dpg.mvKey_Return else app.end_alignment()
    elif not ctrl and dpg.is_item_hovered(app.strand_panel.image) and key in (dpg.mvKey_F, dpg.mvKey_R):
        app.strand_panel.key("f" if key == dpg.mvKey_F else "r")
    elif not ctrl and not _typing(app):
        tool = next((t for t, (_, k, _) in EDIT_TOOLS.items() if key == getattr(dpg, f"mvKey_{k}")), None)
        if tool is not None:
            app.set_tool(tool)
        elif key in (dpg.mvKey_Open_Brace, dpg.mvKey_Close_Brace):
            app.grow_size(1 / 1.25 if key == dpg.mvKey_Open_Brace else 1.25)


def _on_wheel(app, steps: float) -> None:
    app.strand_panel.scroll(steps)
    app.sketch_panel.scroll(steps)


def _typing(app) -> bool:
    """Whether a field, a file dialog or a message has the keyboard (tool keys are then text)."""
    if app.message_shown or any(dpg.is_item_shown(d) for d in app._dialogs.values()):
        return True
    return any(dpg.is_item_active(w) for w in app._edit_widgets.values())


def _tip(app, item, text: str):
    """A hover tooltip on ``item`` (kept in ``app._tooltips``, item -> text)."""
    with dpg.tooltip(item):
        dpg.add_text(text)
    app._tooltips[item] = text
    return item


def _dialog(app, name: str, label: str, exts, action, target=None):
    def done(sender, data):
        path = (target or (lambda d: d.get("file_path_name") if isinstance(d, dict) else None))(data)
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
    app._dialogs, app._tooltips = {}, {}
    _dialog(app, "open", "Open a session", (".hairsession",), app.open_path)
    _dialog(app, "save", "Save the session as", (".hairsession",), app.save_path)
    _dialog(
        app,
        "texture",
        "Colour the hair from a texture image",
        (".png", ".jpg", ".jpeg"),
        lambda p: app.apply_texture_path(p),
    )
    app._accent_theme = _accent()
    app._no_pick_theme = _no_pick()
    _dialog(
        app,
        "export",
        "Export the strands (the extension you type picks the format)",
        (".*", ".obj", ".abc", ".usd", ".usda", ".usdc", ".data", ".hair"),
        app.export_path,
        export_target,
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
            with dpg.menu(label="Help"):
                dpg.add_menu_item(label="Keyboard shortcuts", callback=lambda: app.show_shortcuts())
        with dpg.group(horizontal=True) as app._toolbar:
            app._tool_radio = dpg.add_radio_button(
                list(TOOLS),
                horizontal=True,
                default_value="Mask +",
                callback=lambda s, v: app.set_tool(TOOLS[v]),
            )
            _tip(app, app._tool_radio, "\n".join(HINTS[v] for v in TOOLS.values()))
            dpg.add_spacer(width=6)
            _tip(app, dpg.add_button(label="Clear", callback=lambda: app.clear()), "Clear this view's sketch")
            _tip(
                app, dpg.add_button(label="Undo", callback=lambda: app.undo()), "Undo the last step (Ctrl+Z)"
            )
            _tip(
                app, dpg.add_button(label="Redo", callback=lambda: app.redo()), "Redo (Ctrl+Shift+Z, Ctrl+Y)"
            )
            app._orient_box = dpg.add_checkbox(
                label="Orientation map", callback=lambda s, v: app.set_show_orientation(v)
            )
            _tip(app, app._orient_box, "Show the last build's 2D orientation map under the sketch")
            app._photo_orient_box = dpg.add_checkbox(
                label="Photo orientation",
                default_value=True,
                callback=lambda s, v: app.set_show_photo_orientation(v),
            )
            _tip(app, app._photo_orient_box, "Show an imported photo's root-to-tip map as short lines")
            dpg.add_spacer(width=10)
            app._build_button = dpg.add_button(label="Build", width=90, callback=lambda: app.build())
            _tip(
                app,
                app._build_button,
                "Build the hair from this view's sketch (Ctrl+B); once there is hair and the view\n"
                "turned, Update refines it from this view with V2VNet",
            )
            dpg.bind_item_theme(app._build_button, _accent())
            _tip(app, dpg.add_button(label="Cancel", callback=lambda: app.cancel()), "Stop the running build")
            with dpg.group(horizontal=True, show=False) as app._align_group:
                dpg.add_spacer(width=10)
                b = dpg.add_button(label="Accept alignment", callback=lambda: app.accept_alignment())
                dpg.bind_item_theme(b, _accent())
                _tip(app, b, "Place the photo here (Enter); then its hair mask and orientation are found")
                b = dpg.add_button(label="Reset", callback=lambda: app.reset_alignment())
                _tip(app, b, "Back to the alignment as detected")
                _tip(
                    app,
                    dpg.add_button(label="Drop photo", callback=lambda: app.end_alignment()),
                    "Do not import this photo (Esc)",
                )
        with dpg.group(horizontal=True) as app._viewbar:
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
                _tip(app, app._sliders[-1], f"Sketch view {name} (degrees); the view changes on release")
            for label, view in (("Front", View()), ("Side", View(90.0)), ("Back", View(180.0))):
                b = dpg.add_button(label=label, callback=lambda s, a, v: app.set_view(v), user_data=view)
                _tip(app, b, f"Sketch the {label.lower()} of the head")
            b = dpg.add_button(label="Sketch from viewer angle", callback=lambda: app.sketch_from_viewer())
            _tip(app, b, "Turn the sketch view to the 3D view's angle")
            app._follow_box = dpg.add_checkbox(
                label="3D follows", callback=lambda s, v: app.set_follow_view(v)
            )
            _tip(app, app._follow_box, "Turn the 3D view with the sketch view")
        _edit_row(app)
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
        dpg.add_mouse_wheel_handler(callback=lambda s, steps: _on_wheel(app, steps))
    dpg.set_primary_window("main", True)
    dpg.setup_dearpygui()
    dpg.show_viewport()
    fill_recent(app)


def _edit_row(app) -> None:
    """The third toolbar row: one button per edit tool (key and tooltip), then the active tool's settings."""
    app._edit_buttons, app._edit_groups, app._edit_widgets = {}, {}, {}
    e = EditTools()  # the defaults (the sketch panel's tools are made after this row)
    with dpg.group(horizontal=True):
        dpg.add_text("Edit hair:")
        for tool, (label, key, tip) in EDIT_TOOLS.items():
            b = dpg.add_button(
                label=f"{label} ({key})", callback=lambda s, a, u: app.set_tool(u), user_data=tool
            )
            _tip(app, b, f"{tip}  Key: {key}")
            app._edit_buttons[tool] = b
        dpg.add_spacer(width=6)
        w = app._edit_widgets
        with dpg.group(horizontal=True, show=False) as app._edit_groups["cut"]:
            w["front_only"] = dpg.add_checkbox(
                label="front layer only", callback=lambda s, v: app.set_edit_option("front_only", bool(v))
            )
            _tip(app, w["front_only"], "Cut only the outer layer; strands hidden behind it are kept")
        with dpg.group(horizontal=True, show=False) as g:
            w["mode"] = dpg.add_combo(
                list(SELECT_MODES),
                default_value="replace",
                width=90,
                callback=lambda s, v: app.set_edit_option("mode", v),
            )
            _tip(app, w["mode"], "How a new selection joins the current one (Shift adds, Ctrl removes)")
            invert = dpg.add_button(label="Invert", callback=lambda: app.select_all("invert"))
            _tip(app, invert, "Invert the selection")
            _tip(
                app,
                dpg.add_button(label="Clear selection", callback=lambda: app.select_all("clear")),
                "Select nothing",
            )
        app._edit_groups["select_stroke"] = g
        sizes = (
            ("select", "brush", "brush px", BRUSH_RANGE, app.set_brush),
            ("deform", "radius", "handle radius px", RADIUS_RANGE, app.set_radius),
        )
        for tool, name, label, (lo, hi), action in sizes:
            with dpg.group(horizontal=True, show=False) as app._edit_groups[tool]:
                w[name] = dpg.add_slider_float(
                    label=label,
                    min_value=lo,
                    max_value=hi,
                    default_value=getattr(e, name),
                    width=110,
                    format="%.0f",
                    callback=lambda s, v, u: u(v),
                    user_data=action,
                )
        with dpg.group(horizontal=True, show=False) as app._edit_groups["lengthen"]:
            w["factor"] = dpg.add_input_float(
                label="factor",
                default_value=e.factor,
                width=110,
                step=0.05,
                format="%.2f",
                callback=lambda s, v: app.set_edit_option("factor", float(v)),
            )
            dpg.add_button(label="Apply", callback=lambda: app.apply_edit())
        with dpg.group(horizontal=True, show=False) as app._edit_groups["curl"]:
            curl = (("curl_radius", "radius mm", 0.5, 50.0), ("curl_period", "turn mm", 4.0, 300.0))
            for name, label, lo, hi in (*curl, ("roundness", "round", 0.0, 1.0)):
                w[name] = dpg.add_input_float(
                    label=label,
                    default_value=getattr(e, name),
                    min_value=lo,
                    max_value=hi,
                    min_clamped=True,
                    max_clamped=True,
                    width=90,
                    step=0.1 if name == "roundness" else 1.0,
                    format="%.1f",
                    callback=lambda s, v, u: app.set_edit_option(u, float(v)),
                    user_data=name,
                )
            _tip(app, w["roundness"], "1: helical curls (ringlets); 0: flat waves")
            dpg.add_button(label="Apply", callback=lambda: app.apply_edit())
        with dpg.group(horizontal=True, show=False) as app._edit_groups["color"]:
            for name, label in (("root_rgb", "root"), ("tip_rgb", "tip")):
                w[name] = dpg.add_color_edit(
                    [int(round(255 * c ** (1 / 2.2))) for c in getattr(e, name)],
                    label=label,
                    no_inputs=True,
                    no_alpha=True,
                    callback=lambda s, v, u: app.set_edit_option(u, _linear(v)),
                    user_data=name,
                )
            dpg.add_button(label="Apply", callback=lambda: app.apply_edit())
            dpg.add_button(label="Texture...", callback=lambda: dpg.show_item(app._dialogs["texture"]))


def _linear(rgba) -> tuple:
    """dearpygui's colour (0..255 sRGB, or 0..1) -> linear rgb in [0, 1]."""
    c = [float(v) for v in rgba[:3]]
    if max(c) > 1.0:
        c = [v / 255.0 for v in c]
    return tuple(min(max(v, 0.0), 1.0) ** 2.2 for v in c)


def _no_pick():
    """The sketch tools' radio while an edit tool is active: no dot (a radio cannot be unset)."""
    with dpg.theme() as theme:
        with dpg.theme_component(dpg.mvRadioButton):
            dpg.add_theme_color(dpg.mvThemeCol_CheckMark, (46, 48, 54))
    return theme


def show_edit_tool(app, tool: str | None) -> None:
    """Show the settings of edit ``tool`` (None: a sketch tool is active) and mark its button."""
    dpg.bind_item_theme(app._tool_radio, 0 if tool is None else app._no_pick_theme)
    for name, g in app._edit_groups.items():
        dpg.configure_item(g, show=name == tool or (tool == "select" and name == "select_stroke"))
    for name, b in app._edit_buttons.items():
        dpg.bind_item_theme(b, app._accent_theme if name == tool else 0)


TOOLS = {"Mask +": "mask_add", "Mask -": "mask_sub", "Stroke": "stroke", "Eraser": "eraser"}
EDIT_TOOLS = {
    "cut": ("Cut", "X", "Scissors: draw a stroke across the hair; every strand it crosses is cut there."),
    "trim": ("Trim", "T", "Mask - on the hair's own outline: loop around a part; the hair in it is trimmed."),
    "select": ("Select", "P", "Paint over the scalp: strands rooted under the brush are selected."),
    "select_stroke": ("Wisp", "W", "Draw along a wisp: strands shaped like the stroke are selected."),
    "deform": ("Deform", "D", "Drag the selected wisp: strands near the handle follow; roots stay."),
    "lengthen": ("Lengthen", "L", "Scale the length of the selected strands (or all) by a factor."),
    "color": ("Colour", "K", "Dye the selected strands (or all): root and tip colours, or a texture."),
    "curl": ("Curl", "U", "Curl the selected strands (or all): ringlets or waves, of a radius and a turn."),
}
EDIT_HINTS = {
    "cut": "Cut: draw a stroke across the strands to cut (front layer only: hidden strands stay)",
    "trim": "Trim: loop around a part of the hair's outline to trim it away",
    "select": "Select: paint over the scalp ([ ] brush size; Shift adds, Ctrl subtracts)",
    "select_stroke": "Wisp: draw one stroke along a wisp to select the strands shaped like it",
    "deform": "Deform: drag the selected wisp from a handle point ([ ] handle radius); roots stay",
    "lengthen": "Lengthen: set the factor (below 1 shortens) and Apply, to the selection or all",
    "color": "Colour: pick root and tip colours and Apply, or colour from a texture by the root UV",
    "curl": "Curl: set the radius and one turn's length (mm), round 1 for ringlets or 0 for waves, and Apply",
}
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
