"""Printers of the two targets, subclassing sympy's (never replacing them).

Both print small integer powers as products (``x*x``, ``x*x*x``) so that the
targets round the same way and the C code never calls ``pow`` for them, and
print floats with 17 significant digits.
"""
from __future__ import annotations

from sympy.printing.c import C99CodePrinter
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.precedence import PRECEDENCE

__all__ = ["SasakiC99Printer", "SasakiNumPyPrinter"]

_MAX_UNROLLED_POWER = 4


def _product(printer, base, k: int) -> str:
    b = printer.parenthesize(base, PRECEDENCE["Mul"], strict=False)
    return "(" + "*".join([b] * k) + ")"


class SasakiC99Printer(C99CodePrinter):
    """C99 printer: unrolled small powers, exact rational literals, 17 digits."""

    def __init__(self, settings=None):
        s = {"precision": 17, "strict": False}
        s.update(settings or {})
        super().__init__(s)

    def _print_Pow(self, expr):
        e = expr.exp
        if e.is_Integer and 2 <= int(e) <= _MAX_UNROLLED_POWER:
            return _product(self, expr.base, int(e))
        if e.is_Integer and -_MAX_UNROLLED_POWER <= int(e) <= -1:
            return "(1.0/%s)" % _product(self, expr.base, -int(e))
        return super()._print_Pow(expr)


class SasakiNumPyPrinter(NumPyPrinter):
    """numpy printer: unrolled small powers, float literals for rationals."""

    def __init__(self, settings=None):
        s = {"fully_qualified_modules": True}
        s.update(settings or {})
        super().__init__(s)

    def _print_Pow(self, expr, rational=False):
        e = expr.exp
        if e.is_Integer and 2 <= int(e) <= _MAX_UNROLLED_POWER:
            return _product(self, expr.base, int(e))
        if e.is_Integer and -_MAX_UNROLLED_POWER <= int(e) <= -1:
            return "(1.0/%s)" % _product(self, expr.base, -int(e))
        return super()._print_Pow(expr, rational=rational)

    def _print_Rational(self, expr):
        return repr(int(expr.p) / int(expr.q))

    def _print_Integer(self, expr):
        return repr(float(int(expr)))

    def _print_Float(self, expr):
        return repr(float(expr))

