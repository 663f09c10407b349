"""The README is the front door: within 16 KB, exactly two set-up commands (the ones
``.ci/run`` runs), and every relative link of it and of the docs leads to a file."""

from __future__ import annotations

import re

import pytest
from support.paths import REPO, project_files

README = REPO / "README.md"
MAX_README_BYTES = 16 * 1024
LINK = re.compile(r"\]\(([^)\s]+)\)")


def test_the_readme_is_within_16_kb():
    assert len(README.read_bytes()) <= MAX_README_BYTES


def test_the_readme_has_two_set_up_commands_and_ci_runs_them():
    blocks = re.findall(r"(?m)^```\n(.*?)\n```", README.read_text(), flags=re.S)
    assert blocks == ['python3 -m pip install . && cosim reproduce',
                      'python3 -m pip install ".[test]" && python3 -m pytest']
    ci = (REPO / ".ci" / "run").read_text()
    assert 'python3 -m pip install --quiet ".[test]"' in ci and "\npython3 -m pytest" in ci
    assert "python3 -m venv .venv" in ci and ". .venv/bin/activate" in ci


@pytest.mark.parametrize("page", list(project_files("*.md")),
                         ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_leads_to_a_file(page):
    broken = []
    for target in LINK.findall(page.read_text()):
        if re.match(r"(https?:|mailto:|#)", target):
            continue
        path = (page.parent / target.split("#")[0]).resolve()
        if not path.exists():
            broken.append(target)
    assert broken == [], f"{page.relative_to(REPO)}: broken links {broken}"
