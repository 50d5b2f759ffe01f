"""Layer 4: batch closed-loop simulation (fixed-step RK4 plant, zero-order-hold controller)."""
from .plant import PlantBatch, linear_plant_rhs, plant_batch, rk4_step
from .simulate import RunStatus, SimResult, simulate

__all__ = ["PlantBatch", "linear_plant_rhs", "plant_batch", "rk4_step", "RunStatus", "SimResult",
           "simulate"]
