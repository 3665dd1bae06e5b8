"""Shared by the firmware tests: ``firmware/tools`` (trt_fw) on sys.path, the host-built cores.

The host libraries are built once per session (``make -C firmware host``) and loaded once.
"""
import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', '..', 'firmware', 'tools'))
import trt_fw


@pytest.fixture(scope='session')
def cores():
    """(float build, fixed-point build) of the firmware core, through ctypes."""
    trt_fw.build(['host'])
    return trt_fw.Core(), trt_fw.Core(fixed=True)


@pytest.fixture(scope='session')
def core(cores):
    """The float build of the firmware core."""
    return cores[0]


@pytest.fixture(scope='session')
def core_fixed(cores):
    """The fixed-point build of the firmware core."""
    return cores[1]
