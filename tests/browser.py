"""Helpers shared by the headless-Chromium tests (viewer, report)."""

from __future__ import annotations

import os
import shutil


def chromium() -> str | None:
    """The system Chromium's executable (Debian's package), or None."""
    for cand in (shutil.which("chromium"), "/usr/bin/chromium", shutil.which("chromium-browser")):
        if cand and os.path.exists(cand):
            return cand
    return None
