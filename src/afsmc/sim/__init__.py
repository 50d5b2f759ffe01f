"""Layer 4: batch closed-loop simulation (fixed-step RK4 plant, zero-order-hold controller)."""
from .actuator import Fins
from .missions import Mission
from .navigation import Fault
from .plant import PlantBatch, PlantKind, linear_batch, linear_plant_rhs, plant_batch, rk4_step
from .options import SimOptions
from .sensors import Sensor, Sensors
from .simulate import RunStatus, SimResult, simulate
from .sixdof_plant import HeadingPlan, SixDofBatch

__all__ = ["Fins", "Mission", "PlantBatch", "PlantKind", "linear_batch", "linear_plant_rhs",
           "plant_batch", "rk4_step", "RunStatus", "SimOptions", "SimResult", "Sensor",
           "Sensors", "simulate", "HeadingPlan", "SixDofBatch", "Fault"]
