"""Helpers shared by the headless-Chromium tests (viewer, report)."""

from __future__ import annotations

import os
import shutil

import pytest


def chromium() -> str | None:
    """The system Chromium's executable (Debian's package), or None."""
    for cand in (shutil.which("chromium"), "/usr/bin/chromium", shutil.which("chromium-browser")):
        if cand and os.path.exists(cand):
            return cand
    return None


def playwright_and_chromium():
    """(sync_playwright, Chromium executable), or skip the test naming what is missing."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("no playwright: pip install 'playwright>=1.40' (the isocull[browser] extra)")
    exe = chromium()
    if exe is None:
        pytest.skip("no Chromium: install Debian's chromium package")
    return sync_playwright, exe
