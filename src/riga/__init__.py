"""riga: point cloud registration with rotation-invariant, globally-aware descriptors."""

__version__ = "0.1.0"
