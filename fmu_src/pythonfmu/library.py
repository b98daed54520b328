"""Everything the slaves take from the library, in one place.

In the repository this imports ``omnimav_fmu``; the build copies this file into each FMU with
``from omnimav_fmu`` replaced by ``from ..lib`` (the FMU's private, uniquely named copy of the
library), so the slave modules never name the library package. The slaves use these names as
``library.Vehicle`` etc. (looked up at call time), so that :func:`refresh` can swap them.
"""
from __future__ import annotations

import importlib
import sys
from pathlib import Path

from omnimav_fmu import ModelConfig, Vehicle, VehicleParams, names
from omnimav_fmu import config as _config
from omnimav_fmu.config import SCALAR_PARAMETERS
from omnimav_fmu.controller import DEFAULT_INTEGRAL_POLE, DEFAULT_POLES
from omnimav_fmu.params import DESCRIPTIONS, UNITS
from omnimav_fmu.reference import Reference
from omnimav_fmu.sampled import sampled_controller, sampled_plant, sampled_reference

__all__ = [
    "DEFAULT_INTEGRAL_POLE", "DEFAULT_POLES", "DESCRIPTIONS", "ModelConfig", "Reference",
    "SCALAR_PARAMETERS", "UNITS", "Vehicle", "VehicleParams", "names", "refresh", "sampled_controller", "sampled_plant",
    "sampled_reference",
]


def refresh(resources: str | None) -> None:
    """Re-import the library from ``resources`` if the directory it was imported from is gone.

    A host may extract an FMU, run it, delete the extraction and extract it again elsewhere
    (libcosim and the project's master do) while Python keeps the first import in
    ``sys.modules``; the library reads its kernel files from its own directory, so it must then
    be imported again from the live copy.
    """
    global ModelConfig, Vehicle, VehicleParams, SCALAR_PARAMETERS, DEFAULT_POLES
    global DEFAULT_INTEGRAL_POLE
    global DESCRIPTIONS, UNITS, Reference, _config, names, sampled_controller, sampled_plant, sampled_reference
    name = _config.__package__
    if Path(_config.__file__).parent.is_dir() or not resources or "." not in name:
        return
    top = name.split(".")[0]
    sys.modules[top].__path__ = [str(Path(resources) / top)]
    for module in [m for m in sys.modules if m == name or m.startswith(f"{name}.")]:
        del sys.modules[module]
    lib = importlib.import_module(name)
    _config = importlib.import_module(f"{name}.config")
    controller = importlib.import_module(f"{name}.controller")
    params = importlib.import_module(f"{name}.params")
    ModelConfig, Vehicle, VehicleParams = lib.ModelConfig, lib.Vehicle, lib.VehicleParams
    SCALAR_PARAMETERS = _config.SCALAR_PARAMETERS
    DEFAULT_POLES = controller.DEFAULT_POLES
    DEFAULT_INTEGRAL_POLE = controller.DEFAULT_INTEGRAL_POLE
    sampled = importlib.import_module(f"{name}.sampled")
    sampled_controller, sampled_plant, sampled_reference = (sampled.sampled_controller, sampled.sampled_plant,
                                                            sampled.sampled_reference)
    DESCRIPTIONS, UNITS = params.DESCRIPTIONS, params.UNITS
    Reference = importlib.import_module(f"{name}.reference").Reference
    names = importlib.import_module(f"{name}.names")
