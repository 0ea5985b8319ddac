"""The documentation site builds with warnings as errors, and shows the figures and frames the build made."""

import subprocess
import sys

import pytest


@pytest.mark.slow
def test_docs_build_without_warnings(tmp_path):
    out = tmp_path / "html"
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", "docs", str(out)],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    page = (out / "getting-started.html").read_text()
    for image in ("swept.png", "frame_start.png", "frame_end.png", "explorer.png"):
        assert image in page
    assert (out / "_generated" / "cli.html").exists() and "flatarm design" in (out / "_generated" / "cli.html").read_text()
    assert "flatarm.design.design_search" in (out / "_generated" / "api.html").read_text()
