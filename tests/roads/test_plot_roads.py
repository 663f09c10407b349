"""road_data/plot_roads.py: a clean module (no backend or sys.path set at import) whose
main() writes the figure."""

from __future__ import annotations

import subprocess
import sys

import pytest

_IMPORT = """
import sys
path = list(sys.path)
import road_data.plot_roads
assert sys.path == path, "sys.path changed"
assert "matplotlib.pyplot" not in sys.modules, "pyplot imported"
print("clean")
"""


def test_importing_plot_roads_sets_neither_sys_path_nor_a_backend():
    proc = subprocess.run([sys.executable, "-c", _IMPORT], capture_output=True, text=True,
                          check=False, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "clean"


@pytest.mark.integration
def test_main_writes_the_three_panel_png(tmp_path):
    from road_data.plot_roads import main

    out = main(tmp_path / "roads.png")
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    # The IHDR chunk: 10 x 12 inches at 110 dpi.
    assert int.from_bytes(data[16:20], "big") == 1100
    assert int.from_bytes(data[20:24], "big") == 1320
