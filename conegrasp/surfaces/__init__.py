"""Contact surfaces and regions R_i (eq. (11)): planes, parametric patches, meshes."""

from .base import FixedRegion, Region, Surface
from .plane import DiscRegion, Plane, max_margin_affine

__all__ = ["Surface", "Region", "FixedRegion", "Plane", "DiscRegion", "max_margin_affine"]
