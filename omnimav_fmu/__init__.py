"""omnimav_fmu: model, analysis and control library of the omnidirectional planar MAV.

Paper: A. Ali, C. Gabellieri, A. Franchi, "A Control Theoretic Study on Omnidirectional MAVs
with Minimum Number of Actuators and No Internal Forces at Any Orientation". Conventions:
DESIGN.md. This package has no FMI code in it and imports neither sympy nor python-control on
its evaluation path.
"""
from .config import ModelConfig
from .params import VehicleParams
from .vehicle import Vehicle

__all__ = ["ModelConfig", "Vehicle", "VehicleParams"]
