"""The steps of :func:`sasaki.solve_bvp`'s rescue ladder, and the record of one that ran."""
from __future__ import annotations

import enum
import math
from dataclasses import asdict, dataclass
from typing import Protocol

__all__ = ["Stage", "StageName", "StageRecord"]


class Stage(enum.Enum):
    """A step of the rescue ladder (:func:`sasaki.bvp.ladder.ladder` gives their order)."""

    NEWTON = "newton"  # coarse Newton from the flat guess, then the final level
    MORE_STEPS = "more-steps"  # the same with 4x the coarse steps
    LIFT = "lift"  # the flat guess through another preimage of R0^T R1
    LEVENBERG_MARQUARDT = "levenberg-marquardt"  # on twice the segments
    CONTINUATION_DATA = "continuation:data"
    CONTINUATION_DATA_INERTIA = "continuation:data+inertia"
    CONTINUATION_ROTATION_VELOCITY = "continuation:rotation,velocity"
    CONTINUATION_VELOCITY_ROTATION = "continuation:velocity,rotation"
    # from the free motion (an exact solution) to the data
    CONTINUATION_FREE_MOTION = "continuation:free-motion"
    # the data as given, the inertia from isotropic to J
    CONTINUATION_INERTIA = "continuation:inertia"
    # SE(3): the metric from its product part, from the product solution
    CONTINUATION_PRODUCT = "continuation:product-metric"
    # pseudo-arclength continuation: follows a path through its folds
    ARCLENGTH_FREE_MOTION = "continuation:arclength,free-motion"
    ARCLENGTH_INERTIA = "continuation:arclength,inertia"
    ARCLENGTH_DATA_INERTIA = "continuation:arclength,data+inertia"
    MORE_SEGMENTS = "more-segments"  # the ladder again from a guess on more segments
    # Newton from the optimum of the functional itself (IPOPT, sasaki.bvp.direct)
    DIRECT = "direct"

    @property
    def is_continuation(self) -> bool:
        return self.value.startswith("continuation:")


class StageName(Protocol):
    """What a record needs of its step: :class:`Stage`, or a spline's route
    (:class:`sasaki.spline.rescue.SplineStage`)."""

    @property
    def value(self) -> str: ...

    @property
    def is_continuation(self) -> bool: ...


@dataclass(frozen=True, slots=True)
class StageRecord:
    """One ladder step that ran.

    Attributes
    ----------
    stage : the step (a :class:`Stage`, or a spline's route: :class:`StageName`).
    seconds : its wall time (``time.perf_counter``).
    residual : ``|F|_inf`` of the last residual it evaluated (nan: none).
    ok : it returned the solution.
    segments, coarse_steps : the shooting segments and coarse steps per
        segment it started from (``MORE_SEGMENTS``: those of the new guess).
    iterations : the Newton, chord and Levenberg-Marquardt iterations it ran.
    c_status : the statuses of the generated C level solves it called, in
        order (0 converged; see ``PYTHON_HELPS`` in :mod:`sasaki.bvp.level`
        for those after which the Python path ran).
    winding : ``LIFT`` only: the extra turns ``k`` of the guess.
    s_reached : continuation only: the largest data parameter ``s`` solved.
    cost : the minimum-command problems: the cost ``1/2 int |M|_J^2`` of the
        solution the step found (nan: none, or another problem).
    chosen : the solve returned this step's solution (the minimum-command
        problems compare several: :mod:`sasaki.bvp.select`).
    note : why a step did nothing when it could not apply (``""``: nothing to
        say), e.g. the direct rung on a group other than SO(3).
    """

    stage: StageName
    seconds: float
    residual: float
    ok: bool
    segments: int
    coarse_steps: int
    iterations: int = 0
    c_status: tuple[int, ...] = ()
    winding: int = 0
    s_reached: float = 0.0
    cost: float = math.nan
    chosen: bool = False
    note: str = ""

    def __str__(self) -> str:
        extra = f", k={self.winding}" if self.stage is Stage.LIFT else ""
        if self.stage.is_continuation:
            extra = f", s={self.s_reached:.4g}"
        cost = f", cost {self.cost:.10g}" if math.isfinite(self.cost) else ""
        note = f" ({self.note})" if self.note else ""
        return (f"{self.stage.value}(M={self.segments}, n_coarse={self.coarse_steps}{extra}): "
                f"{'ok' if self.ok else 'fail'}{cost}, |F| {self.residual:.2e}, "
                f"{self.seconds:.3g} s{note}")

    def to_json(self) -> dict:
        """A JSON-able dict (nan residual as ``None``); inverse :meth:`from_json`."""
        d = asdict(self)
        d["stage"] = self.stage.value
        d["c_status"] = list(self.c_status)
        d["residual"] = self.residual if math.isfinite(self.residual) else None
        d["cost"] = self.cost if math.isfinite(self.cost) else None
        if not self.note:  # only a step that says why it did nothing has one
            del d["note"]
        return d

    @classmethod
    def from_json(cls, d: dict) -> StageRecord:
        d = dict(d)
        d["stage"] = Stage(d["stage"])
        d["c_status"] = tuple(d.get("c_status", ()))
        d["residual"] = math.nan if d.get("residual") is None else float(d["residual"])
        d["cost"] = math.nan if d.get("cost") is None else float(d["cost"])
        return cls(**d)
