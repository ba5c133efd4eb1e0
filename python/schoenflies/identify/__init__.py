"""Identification of the robot's dynamic parameters from measured data
(``docs/identification.md``).

- :mod:`.parameters`: ``tau = Y pi`` (the core's regressor), parameterisations, base parameters;
- :mod:`.excitation`: :func:`excitation_trajectory`, an optimal periodic exciting trajectory;
- :mod:`.estimation`: :func:`identify` -> :class:`IdentificationResult`;
- :mod:`.logs`: CSV and MCAP logs (:class:`Log`, :func:`load_log`, :func:`write_mcap`).
"""

from __future__ import annotations

from .estimation import DEFAULT_CUTOFF, IdentificationResult, TorquePrediction, identify
from .excitation import excitation_trajectory, fourier_series
from .logs import JOINT_NAMES, Log, load_log, read_csv, read_mcap, write_mcap
from .parameters import (
    PHYSICAL_NAMES,
    PHYSICAL_UNITS,
    BaseParameters,
    Parameterisation,
    base_parameters,
    parameterisation,
    physical_parameters,
    regressor,
)

__all__ = [
    "DEFAULT_CUTOFF",
    "JOINT_NAMES",
    "PHYSICAL_NAMES",
    "PHYSICAL_UNITS",
    "BaseParameters",
    "IdentificationResult",
    "Log",
    "Parameterisation",
    "TorquePrediction",
    "base_parameters",
    "excitation_trajectory",
    "fourier_series",
    "identify",
    "load_log",
    "parameterisation",
    "physical_parameters",
    "read_csv",
    "read_mcap",
    "regressor",
    "write_mcap",
]
