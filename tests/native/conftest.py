"""The native FMUs, built once per session from source (cosim.build.native)."""

from __future__ import annotations

import pytest

from cosim.build.native import build_native_all, native_supported


@pytest.fixture(scope="session")
def native_fmus(tmp_path_factory):
    """``{model_identifier: path}`` of freshly built native FMUs."""
    why = native_supported()
    if why:
        pytest.skip(f"native FMUs cannot be built here: {why}")
    return build_native_all(tmp_path_factory.mktemp("native_fmus"))
