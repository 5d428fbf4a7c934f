"""sasaki: derive, check and run the dynamics of the generalized Sasaki metric on SO(3)."""
__version__ = "0.1.0"
