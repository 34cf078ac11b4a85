"""Shared fixtures: generated folders per (hardware, precision), built once per session."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import support


@pytest.fixture(scope="session")
def generation_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("generated")


@pytest.fixture(scope="session")
def generated(generation_root: Path):
    """``generated(hardware_name, precision)`` -> folder written by the real pipeline."""

    def make(hardware_name: str, precision: str = "double") -> Path:
        return support.generated_folder(hardware_name, precision, generation_root)

    return make


def require_tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        pytest.skip(f"{name} is not installed (see README: apt packages)")
    return path
