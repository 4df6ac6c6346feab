"""missionsim: cooperative AUV search simulator (after Savage, 2003)."""

__version__ = "0.1.0"
