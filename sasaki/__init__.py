"""sasaki: derive, check and run the dynamics of the generalized Sasaki metric on SO(3)."""
__version__ = "0.1.0"


def __getattr__(name):  # lazy exports (PEP 562): keep `import sasaki` light
    if name == "load_system":
        from .dynamics import load_system

        return load_system
    if name == "solve_bvp":
        from .bvp import solve_bvp

        return solve_bvp
    if name == "solve_spline":
        from .spline import solve_spline

        return solve_spline
    if name == "Quaternion":
        from .so3 import Quaternion

        return Quaternion
    if name == "integrate":
        from .integration import integrate

        return integrate
    raise AttributeError(f"module 'sasaki' has no attribute {name!r}")
