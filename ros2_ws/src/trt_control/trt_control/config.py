"""Loader for ``config/controller.yaml``: the constants of controller, estimators, hold, RC.

Sections: controller, estimator, ekf, velocity_hold, receiver, altitude. The controller's
vehicle constants (mass, g, thrust curve, limits) are not here: they come from trt_sim's
``VehicleParams`` (one model, one set of vehicle numbers). The exception is the ``ekf``
section: the vehicle model the EKF *assumes* (mass, thrust scale, drag, actuator lag and
limits) is its own, as a real vehicle differs from any model of it.
"""

from __future__ import annotations

import copy
import pathlib
from typing import TYPE_CHECKING

from trt_control.lqr import read_yaml_mapping

if TYPE_CHECKING:
    import os

DEFAULT_CONTROLLER_CONFIG = pathlib.Path(__file__).resolve().parent / 'config' / 'controller.yaml'
SECTIONS = ('controller', 'estimator', 'ekf', 'velocity_hold', 'receiver', 'altitude')


def load_controller_config(path: str | os.PathLike | dict | None = None,
                           overrides: dict | None = None) -> dict:
    """Read controller.yaml (or ``path``; a dict is taken as already loaded) as a dict of sections.

    ``overrides``: ``{'section': {'key': value}}`` merged on top; unknown keys raise ValueError.
    """
    if isinstance(path, dict):
        data = copy.deepcopy(path)
    else:
        data = read_yaml_mapping(path if path is not None else DEFAULT_CONTROLLER_CONFIG,
                                 'controller config')
    if not isinstance(data, dict):
        raise ValueError('controller config: top level must be a mapping')
    for s in SECTIONS:
        if not isinstance(data.get(s), dict):
            raise ValueError(f'controller config: missing section {s!r}')
    for section, values in (overrides or {}).items():
        if section not in data:
            raise ValueError(f'controller config: unknown section {section!r}')
        for key, value in values.items():
            if key not in data[section]:
                raise ValueError(f'controller config: unknown key {section}.{key}')
            data[section][key] = value
    return data

