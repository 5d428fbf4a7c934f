"""The numbers the system-independent C kernels are rendered with, from their one home.

``templates/c/kernel_constants.c.jinja`` prints them ahead of the kernels of
``templates/c/kernels/`` in every generated ``c_<name>.c``: the return
statuses, :class:`sasaki.status.Status` (``STATUS_<NAME>``).

:func:`render` gives the block on its own, for compiling the kernels without a
system (``tests/c/kernel_harness.c``).
"""
from __future__ import annotations

from sasaki.status import c_defines

__all__ = ["kernel_context", "render", "TEMPLATE"]

#: the template of the block (included by ``templates/c/system.c.jinja``)
TEMPLATE = "c/kernel_constants.c.jinja"


def kernel_context() -> dict:
    """The template context of :data:`TEMPLATE`: ``statuses``."""
    return {"statuses": c_defines()}


def render() -> str:
    """The block :data:`TEMPLATE` renders, as every generated ``c_<name>.c`` holds it."""
    from . import environment

    return environment().get_template(TEMPLATE).render(**kernel_context())
