"""Shared helpers of the Python tests: paths inside the repository only."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Dict, List, Tuple


import json
import pathlib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"


@pytest.fixture(scope="session")
def crkr_vectors() -> Any:
    with open(DATA / "crkr_vectors.json") as f:
        return json.load(f)
