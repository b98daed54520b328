"""Everything the slaves take from the library, in one place.

In the repository this imports ``omnimav_fmu``; the build copies this file into each FMU with
``from omnimav_fmu`` replaced by ``from ..lib`` (the FMU's private, uniquely named copy of the
library), so the slave modules themselves never name the library package.
"""
from omnimav_fmu import ModelConfig, Vehicle, VehicleParams
from omnimav_fmu.config import SCALAR_PARAMETERS
from omnimav_fmu.controller import DEFAULT_POLES, FeedbackLinearizingController
from omnimav_fmu.integrate import advance
from omnimav_fmu.params import DESCRIPTIONS, UNITS
from omnimav_fmu.reference import Reference

__all__ = [
    "DEFAULT_POLES", "DESCRIPTIONS", "FeedbackLinearizingController", "ModelConfig", "Reference",
    "SCALAR_PARAMETERS", "UNITS", "Vehicle", "VehicleParams", "advance",
]
