"""A private Xvfb display for headless windows (tests, screenshots): ``apt-get install xvfb``."""

from __future__ import annotations

import shutil
import subprocess
import time
from pathlib import Path

__all__ = ["start_xvfb"]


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
