"""The README's example runs as written."""
from __future__ import annotations

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")


def test_readme_example_runs(tmp_path, monkeypatch):
    text = (Path(__file__).parents[1] / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "README has no python example"
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(blocks[0], "README example", "exec"), namespace)
    res = namespace["res"]
    # the example's volume fills towards the pressure where the leak takes the pump flow
    assert res["vol.port.p"][-1] > res["vol.port.p"][0]
    assert abs(res["leak.a.q"][-1] - 2e-11 * (res["vol.port.p"][-1] - 1e5)) < 1e-12
