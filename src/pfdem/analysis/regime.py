"""Kinetic regime of an indentation (or any pressure-solution) run from its film saturation.

sat_film = (c - c_eq)/((a_s - 1) c_eq), the mean solute saturation of the fluid film between
the equilibrium (0) and the solid's own solubility (1): a film near saturation means the
solute cannot leave fast enough (diffusion-limited), a film near equilibrium that the
surface reaction is the bottleneck (dissolution-limited).
"""

from __future__ import annotations

DIFFUSION_LIMITED = 0.8
"""sat_film at or above which a run is diffusion-limited."""
DISSOLUTION_LIMITED = 0.2
"""sat_film at or below which a run is dissolution-limited."""


def regime(sat_film: float) -> str:
    """``diffusion`` when sat_film >= 80 %, ``dissolution`` when <= 20 %, else ``mixed``."""
    if sat_film >= DIFFUSION_LIMITED:
        return "diffusion"
    if sat_film <= DISSOLUTION_LIMITED:
        return "dissolution"
    return "mixed"
