"""A report seen by a real browser: headless Chromium screenshots, and a horizontal-overflow check.

Chromium's command line takes screenshots (``--screenshot --window-size=W,H``) but runs no script
for us, so the overflow check is a picture too: a copy of the page gets a banner that a script paints
red when the page is wider than the window (``scrollWidth > innerWidth``: something is cut off or
makes the whole page scroll sideways) and green otherwise, and the check reads that banner's colour.
``benchmarks/report_screenshots.py`` is the command line; a test runs it where Chromium is installed.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
DESKTOP_PX, PHONE_PX = 1400, 390
BANNER_PX = 24
_PROBE = (
    "<div id='probe' style='position:fixed;left:0;top:0;width:100%;height:{h}px;z-index:99;background:#888'>"
    "</div><script>addEventListener('load',()=>{{const d=document.documentElement;"
    "document.getElementById('probe').style.background=d.scrollWidth>innerWidth+1?'#f00':'#0f0';}});</script>"
)


class BrowserMissing(RuntimeError):
    """No Chromium on this machine (``apt-get install chromium`` on Debian)."""


def browser() -> str:
    """The first Chromium-like browser on ``PATH``."""
    for name in BROWSERS:
        if (found := shutil.which(name)) is not None:
            return found
    raise BrowserMissing(f"no headless browser found (tried {', '.join(BROWSERS)}); apt-get install chromium")


def screenshot(page: Path, out: Path, *, width_px: int, height_px: int, timeout_s: float = 120) -> Path:
    """``out``: the page as Chromium draws it in a ``width_px`` x ``height_px`` window (PNG)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="drive_il_chromium_") as profile:
        command = [
            browser(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--no-first-run",
            f"--user-data-dir={profile}", f"--window-size={width_px},{height_px}",
            f"--screenshot={out.resolve()}", page.resolve().as_uri(),
        ]  # fmt: skip
        subprocess.run(command, check=True, capture_output=True, timeout=timeout_s)
    if not out.exists():
        raise RuntimeError(f"{browser()} wrote no screenshot for {page}")
    return out


def probed_copy(page: Path, folder: Path) -> Path:
    """A copy of ``page`` with the overflow banner (see the module docstring)."""
    text = page.read_text()
    copy = folder / f"probed_{page.name}"
    copy.write_text(text.replace("<body>", "<body>" + _PROBE.format(h=BANNER_PX), 1))
    return copy


def banner_colour(png: Path) -> str:
    """``ok`` (green), ``overflow`` (red) or ``unknown`` (the script did not run) from a probed screenshot."""
    from PIL import Image

    pixel = np.asarray(Image.open(png).convert("RGB"))[BANNER_PX // 2, 5].astype(int)
    if pixel[1] > 200 and pixel[0] < 60:
        return "ok"
    if pixel[0] > 200 and pixel[1] < 60:
        return "overflow"
    return "unknown"


def overflows(page: Path, *, width_px: int, height_px: int = 900) -> bool:
    """Whether the page is wider than a ``width_px`` window in Chromium (a ``RuntimeError`` if unreadable)."""
    with tempfile.TemporaryDirectory(prefix="drive_il_probe_") as folder:
        png = screenshot(probed_copy(page, Path(folder)), Path(folder) / "probe.png", width_px=width_px,
                         height_px=height_px)  # fmt: skip
        verdict = banner_colour(png)
    if verdict == "unknown":
        raise RuntimeError(f"the overflow probe did not run in {page} at {width_px} px")
    return verdict == "overflow"
