"""A run's report in a real headless browser: screenshots at desktop and phone widths, and an overflow check.

Rewrites ``RUN_DIR/report.html`` (``--keep`` uses it as it is), then has headless Chromium
(``apt-get install chromium`` on Debian) draw it 1400 px and 390 px wide: the top of the page (one
screen) and the whole page, as PNGs under ``--out`` (default ``logs/screenshots/<run folder name>``).
At each width a probe (``drive_il.evaluation.browser_check``) says whether the page is wider than
the window, i.e. whether anything is cut off or scrolls the whole page sideways; exit 1 if so.

    python benchmarks/report_screenshots.py logs/demo [--out logs/screenshots/demo] [--keep]
"""

from __future__ import annotations

import os
import sys

# benchmarks/logging.py shares its name with the standard library module; when a script here
# runs, its folder comes first on the path, so take it off before anything imports logging.
sys.path[:] = [
    p for p in sys.path if os.path.abspath(p or os.curdir) != os.path.dirname(os.path.abspath(__file__))
]

import argparse
from pathlib import Path

import numpy as np

from drive_il.evaluation.browser_check import DESKTOP_PX, PHONE_PX, overflows, screenshot
from drive_il.evaluation.run_report import write_report

SCREEN_PX = {DESKTOP_PX: 900, PHONE_PX: 844}
"""Window height of the one-screen shots [px]: a laptop, an iPhone 12-15."""
FULL_PX = 16000
"""Window height of the whole-page shots [px]; the PNG is cropped to the page's end."""


def crop_to_content(png: Path) -> int:
    """Cut the blank window below the page off ``png``; returns the height kept [px]."""
    from PIL import Image

    image = Image.open(png).convert("RGB")
    rows = np.where((np.asarray(image) < 250).any(axis=(1, 2)))[0]
    height = int(rows.max()) + 20 if rows.size else image.height
    image.crop((0, 0, image.width, min(height, image.height))).save(png)
    return height


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument(
        "--out", type=Path, help="folder for the PNGs (default logs/screenshots/<run folder>)"
    )
    parser.add_argument("--keep", action="store_true", help="use the report.html there as it is")
    args = parser.parse_args()
    page = args.run_dir / "report.html" if args.keep else write_report(args.run_dir).html
    out = args.out or Path("logs") / "screenshots" / args.run_dir.resolve().name
    bad = []
    for width, screen in SCREEN_PX.items():
        name = "desktop" if width == DESKTOP_PX else "phone"
        top = screenshot(page, out / f"{name}_{width}px_top.png", width_px=width, height_px=screen)
        full = screenshot(page, out / f"{name}_{width}px_full.png", width_px=width, height_px=FULL_PX)
        height = crop_to_content(full)
        wide = overflows(page, width_px=width)
        bad += [width] if wide else []
        print(f"{width} px: {top}, {full} ({height} px tall); "
              f"{'WIDER THAN THE WINDOW' if wide else 'nothing wider than the window'}")  # fmt: skip
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
