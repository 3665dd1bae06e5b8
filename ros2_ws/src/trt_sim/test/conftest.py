"""Shared fixtures for the trt_sim tests."""
import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from trt_sim.params import load_params


@pytest.fixture(scope='session')
def params():
    """Default vehicle parameters (package YAML, all effects off)."""
    return load_params()
