"""hairsketch: strand-level 3D hair from 2D sketches."""

__version__ = "0.1.0"
