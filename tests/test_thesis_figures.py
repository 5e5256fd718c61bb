"""examples/thesis_figures.py writes Figures 2.4, 2.7 and 2.9 as PNG files."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

SCRIPT = Path(__file__).resolve().parents[1] / "examples" / "thesis_figures.py"
NAMES = ["figure_2_4.png", "figure_2_7.png", "figure_2_9.png"]


def test_script_writes_the_three_figures(tmp_path):
    out = tmp_path / "figs"
    run = subprocess.run([sys.executable, str(SCRIPT), "--out", str(out)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    import matplotlib.image as mpimg

    for name in NAMES:
        path = out / name
        assert path.is_file(), name
        assert str(path) in run.stdout            # the script reports what it wrote
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        img = mpimg.imread(path)
        assert img.shape[0] > 300 and img.shape[1] > 600      # two panels side by side
        rgb = img[..., :3]
        # not blank: plenty of non-white pixels, and both coloured curves are drawn
        assert (rgb.min(axis=2) < 0.9).mean() > 0.01
        blue = (rgb[..., 2] > 0.6) & (rgb[..., 0] < 0.3)      # matplotlib C0 (ideal)
        orange = (rgb[..., 0] > 0.9) & (rgb[..., 1] > 0.4) & (rgb[..., 1] < 0.6) & (rgb[..., 2] < 0.2)  # C1
        assert blue.sum() > 200 and orange.sum() > 200, name
        # curves in both panels: coloured pixels on the left and on the right half
        half = rgb.shape[1] // 2
        for part in (np.s_[:, :half], np.s_[:, half:]):
            assert blue[part].sum() > 50 and orange[part].sum() > 50, name
