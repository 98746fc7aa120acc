"""The report in real headless Chromium: nothing wider than a phone's or a desktop's window (skipped without Chromium)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from test_clips import _with_clips

from drive_il.evaluation.browser_check import (
    DESKTOP_PX,
    PHONE_PX,
    BrowserMissing,
    browser,
    overflows,
    screenshot,
)
from drive_il.evaluation.run_report import write_report


def _have_browser() -> bool:
    try:
        browser()
    except BrowserMissing:
        return False
    return True


pytestmark = pytest.mark.skipif(not _have_browser(), reason="no Chromium here (apt-get install chromium)")


def test_a_report_fits_a_phone_and_a_desktop(tmp_path):
    run_dir = _with_clips(tmp_path / "run", crashes=3)
    meta = json.loads((run_dir / "run.json").read_text())
    # a real scenario hash: 64 hex digits, no break opportunity (it once cut the phone page)
    (run_dir / "run.json").write_text(json.dumps(meta | {"scenario_hash": "981ed51a7b7e" * 5 + "a2b4"}))
    page = write_report(run_dir).html
    assert not overflows(page, width_px=PHONE_PX)
    assert not overflows(page, width_px=DESKTOP_PX)
    png = screenshot(page, tmp_path / "phone.png", width_px=PHONE_PX, height_px=844)
    from PIL import Image

    assert Image.open(png).size == (PHONE_PX, 844)


def test_the_probe_sees_a_page_that_is_too_wide(tmp_path):
    page = tmp_path / "wide.html"
    page.write_text("<!DOCTYPE html><html><head><meta name='viewport' content='width=device-width'></head>"
                    "<body><div style='width:2000px'>wide</div></body></html>")  # fmt: skip
    assert overflows(Path(page), width_px=PHONE_PX)
