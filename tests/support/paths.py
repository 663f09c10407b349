"""Where things are, for the tests."""

from pathlib import Path

#: The support folder (helpers, the C host, test-only FMU sources).
SUPPORT = Path(__file__).resolve().parent
#: The repository (its docs, examples and road data).
REPO = SUPPORT.parents[1]
