"""Controllers: the seed report's law and its reference trajectories, and shared pieces."""

from hbvs.control.base import Command, Controller, Status
from hbvs.control.seed import SeedController, SeedParams

__all__ = ["Command", "Controller", "SeedController", "SeedParams", "Status"]
