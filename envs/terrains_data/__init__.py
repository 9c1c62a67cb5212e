"""Terrain data shipped with the package: the seed's 21 x 21 km heightmap (the textbook's chapter 24)."""
