"""Shared fixtures: the repository's problem library."""

import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture
def problems_dir():
    """The shipped problem library."""
    return ROOT / "problems"


@pytest.fixture
def cfd_dir():
    """The shipped CFD data of a two-ray fin (for calibrate)."""
    return ROOT / "data" / "cfd"
