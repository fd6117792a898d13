"""The packing scenario (issue 9): PF-DEM coupling of a box of grains under a piston."""

from pfdem.scenarios.packing.scenario import Packing

SCENARIO = Packing

__all__ = ["SCENARIO", "Packing"]
