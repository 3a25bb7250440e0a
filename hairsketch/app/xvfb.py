"""A private Xvfb display for headless windows (tests, screenshots): ``apt-get install xvfb``."""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

__all__ = ["headless_app", "start_xvfb"]


def start_xvfb(screen: str = "1400x900x24", timeout: float = 5.0) -> tuple[subprocess.Popen, str] | None:
    """Start Xvfb on the first free display from :91; returns (process, ":N"), or None
    when Xvfb is not installed or its socket did not appear within ``timeout`` seconds."""
    if shutil.which("Xvfb") is None:
        return None
    n = next(i for i in range(91, 200) if not Path(f"/tmp/.X{i}-lock").exists())
    proc = subprocess.Popen(
        ["Xvfb", f":{n}", "-screen", "0", screen, "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        if Path(f"/tmp/.X11-unix/X{n}").exists():
            return proc, f":{n}"
        time.sleep(0.05)
    proc.kill()
    return None


@contextlib.contextmanager
def headless_app(**config):
    """An :class:`~hairsketch.app.main_window.App` on a private Xvfb display (benchmarks,
    figures), journaling in a temporary folder; ``config``: AppConfig fields. Raises
    SystemExit when Xvfb is missing."""
    started = start_xvfb()
    if started is None:
        raise SystemExit("no Xvfb display: apt-get install xvfb")
    proc, old = started[0], os.environ.get("DISPLAY")
    os.environ["DISPLAY"] = started[1]
    try:
        import dearpygui.dearpygui as dpg

        from hairsketch.app.main_window import App, AppConfig

        tmp = Path(tempfile.mkdtemp())
        config = {"journal_dir": tmp / "journals", "config_dir": tmp / "config", **config}
        dpg.create_context()
        app = App(AppConfig(**config))
        try:
            yield app
        finally:
            app.shutdown()
            dpg.destroy_context()
    finally:
        proc.terminate()
        if old is None:
            os.environ.pop("DISPLAY", None)
        else:
            os.environ["DISPLAY"] = old
