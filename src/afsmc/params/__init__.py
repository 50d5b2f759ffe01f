"""Layer 1: vehicle parameter sets, shipped as versioned TOML files inside the package: the
vertical-plane sets (:mod:`afsmc.params.vehicle`) and the 6-DOF sets (:mod:`afsmc.params.sixdof`)."""
from .sixdof import SixDofParams, available_sixdof_sets, load_sixdof_params
from .vehicle import VehicleParams, available_parameter_sets, load_vehicle_params

__all__ = ["VehicleParams", "available_parameter_sets", "load_vehicle_params", "SixDofParams",
           "available_sixdof_sets", "load_sixdof_params"]
