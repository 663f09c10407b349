"""Every snippet of docs/using-the-controller-fmu.md runs, in order, in a fresh folder.

``sh`` blocks run in bash, ``python`` blocks in this Python, each in its own process; a
block whose first line is ``# needs: TOOL, ...`` is skipped (and said so) where a tool is
missing. A snippet that fails, or prints what the page does not promise, fails the test.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from support.paths import REPO
from support.snippets import snippets

pytestmark = pytest.mark.integration

DOC = REPO / "docs" / "using-the-controller-fmu.md"


def test_the_page_has_runnable_snippets():
    languages = [language for language, _ in snippets(DOC)]
    assert languages.count("python") >= 5 and languages.count("sh") >= 3


def test_every_snippet_runs_in_order(tmp_path, capsys):
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}"
                                 f"{os.environ.get('PATH', '')}", "TMPDIR": str(tmp_path)}
    outputs, skipped = [], []
    for language, code in snippets(DOC):
        needs = re.match(r"# needs: (.*)\n", code)
        missing = [t.strip() for t in needs.group(1).split(",")
                   if shutil.which(t.strip()) is None] if needs else []
        if missing:
            skipped.append(f"{code.splitlines()[1]!r} (no {', '.join(missing)})")
            continue
        cmd = ["bash", "-euo", "pipefail", "-c", code] if language == "sh" else [
            sys.executable, "-c", code]
        proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=600)
        assert proc.returncode == 0, f"snippet failed:\n{code}\n{proc.stderr[-3000:]}"
        outputs.append(proc.stdout)
    text = "".join(outputs)
    assert re.search(r"U\(1 s\) = -?\d+\.\d N", text)
    x1 = float(re.search(r"x1\(3 s\) = (-?\d+\.\d+) mm from 60 mm", text).group(1))
    assert abs(x1) < 6.0, "the closed loop of the page regulates x1 to a tenth of x1(0)"
    assert "start the FMI tool from this shell" in text
    assert "refused: fmi2ExitInitializationMode failed with status 4 (fatal)" in text
    assert re.search(r"x1\(1 s\) = -?\d\.\d{4} m", text)
    with capsys.disabled():
        for reason in skipped:
            print(f"\n  skipped snippet {reason}")
