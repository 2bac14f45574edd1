"""plant_sim: the simulated robot (Pinocchio forward dynamics) the controller drives."""

from .plant import Plant, PlantError

__all__ = ["Plant", "PlantError"]
