"""The documentation site builds with warnings as errors, and shows the figures and frames the build made."""

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest


@pytest.mark.slow
def test_docs_build_without_warnings(tmp_path):
    started = time.time() - 1.0
    out = tmp_path / "html"
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", "docs", str(out)],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    page = (out / "getting-started.html").read_text()
    for image in ("swept.png", "frame_start.png", "frame_end.png", "frame_side_by_side.png", "explorer.png"):
        assert image in page
    made = Path(__file__).parents[1] / "docs" / "_generated" / "explorer.png"
    assert made.stat().st_mtime >= started  # the screenshot was made by this build, not copied
    from PIL import Image

    shot = np.asarray(Image.open(out / "_images" / "explorer.png").convert("L"), dtype=float)
    assert shot.shape == (900, 1400) and shot.std() > 10  # made by this build, in a real browser: not blank
    cli_page = out / "_generated" / "cli.html"
    assert cli_page.exists() and "flatarm design" in cli_page.read_text()
    assert "flatarm.analysis.design.design_search" in (out / "_generated" / "api.html").read_text()
