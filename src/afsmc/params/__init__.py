"""Layer 1: vehicle parameter sets, shipped as versioned TOML files inside the package."""
from .vehicle import VehicleParams, available_parameter_sets, load_vehicle_params

__all__ = ["VehicleParams", "available_parameter_sets", "load_vehicle_params"]
