"""Physical quantities of a solved curve, body frame: what a solution gives beside its state.

Along a curve ``Rdot = R hat(Omega)`` with covariant jets ``W0 = Omega``,
``W1 = Omegadot + nabla_{W0} W0``, ``W2``, ... (:mod:`sasaki.layouts`) in the
metric of the inertia ``J`` (kg m^2):

=========================  ===============================================  ========
``rotation(t)``            ``R(t)`` as a scipy ``Rotation``                 --
``angular_velocity(t)``    ``Omega = W0``                                   rad/s
``angular_acceleration``   ``Omegadot = W1 - nabla_{W0} W0``                rad/s^2
``torque(t)``              ``tau = J W1`` (:func:`sasaki.command.torque`)   N m
``command(t, C=, K=)``     ``M = J (C (W2 - nabla_{W0} W1) + W1) / K``      K M: N m
=========================  ===============================================  ========

All are in the body frame and vectorised over ``t``.  The torque is the one
the rigid body ``J Omegadot = J Omega x Omega + tau`` needs to fly the curve
(``nabla_Omega Omega = -J^-1 (J Omega x Omega)``); the command is the
actuator ``C taudot + tau = K M``'s feed-forward (:mod:`sasaki.command`, the
formulas' one home).  :class:`Kinematics` is the mixin that gives them to
:class:`sasaki.integration.Trajectory`, :class:`sasaki.BVPSolution` and
:class:`sasaki.SplineSolution`.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import command as _command
from . import so3
from .errors import InputError

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

__all__ = ["Kinematics"]

Array = NDArray[np.float64]


class Kinematics:
    """The physical quantities of a curve, from its jets (a mixin).

    A class using it provides ``R(t)`` (``(..., 3, 3)``), ``_jets(t, k)`` (the
    fields ``W0 .. W_{k-1}`` at ``t``, each ``(..., 3)``, from one evaluation of
    the state), ``_inertia()`` (``J``, ``(3, 3)``) and ``_actuator()`` (the
    ``(C, K)`` the curve was solved for, or ``None``).
    """

    def R(self, t: ArrayLike) -> Array:  # provided by the class using the mixin
        raise NotImplementedError

    def _jets(self, t: ArrayLike, k: int) -> list[Array]:
        raise NotImplementedError

    def _inertia(self) -> Array:
        raise NotImplementedError

    def _actuator(self) -> tuple[float, float] | None:
        return None

    def rotation(self, t: ArrayLike) -> Rotation:
        """The attitude ``R(t)`` as a :class:`scipy.spatial.transform.Rotation`.

        Parameters
        ----------
        t : float or array_like, shape=[m]
            Times, s, in the curve's range.

        Returns
        -------
        scipy.spatial.transform.Rotation
            A single rotation for a scalar ``t``, a stack of ``m`` for an array;
            ``rotation(t).as_matrix()`` is ``R(t)`` to rounding (body to world; a
            planar ``R(t)``, ``(2, 2)``, is the rotation about ``z``).
        """
        from scipy.spatial.transform import Rotation

        if np.ndim(t) > 1:
            raise InputError(f"t must be a scalar or a 1-d array of times, got shape "
                             f"{np.shape(t)} (scipy's Rotation stacks are 1-d)")
        R = self.R(t)
        if R.shape[-1] == 2:  # SE(2)'s planar rotation: about z
            R3 = np.zeros(R.shape[:-2] + (3, 3))
            R3[..., :2, :2], R3[..., 2, 2] = R, 1.0
            R = R3
        return Rotation.from_matrix(R)

    def angular_velocity(self, t: ArrayLike) -> Array:
        """The body angular velocity ``Omega(t) = W0(t)``, rad/s.

        Parameters
        ----------
        t : float or array_like, shape=[...]
            Times, s.

        Returns
        -------
        ndarray, shape=[..., 3]
            Body frame (``Rdot = R hat(Omega)``).
        """
        return self._jets(t, 1)[0]

    def angular_acceleration(self, t: ArrayLike) -> Array:
        """The body angular acceleration ``Omegadot = W1 - nabla_{W0} W0``, rad/s^2.

        Parameters
        ----------
        t : float or array_like, shape=[...]
            Times, s.

        Returns
        -------
        ndarray, shape=[..., 3]
            The time derivative of :meth:`angular_velocity` (body frame); ``W1``
            is its covariant derivative in the metric of ``J``.
        """
        W0, W1 = self._jets(t, 2)
        return W1 - so3.nabla(self._inertia(), W0, W0)

    def torque(self, t: ArrayLike) -> Array:
        """The torque ``tau = J W1`` that flies the curve, N m (``J`` in kg m^2).

        Parameters
        ----------
        t : float or array_like, shape=[...]
            Times, s.

        Returns
        -------
        ndarray, shape=[..., 3]
            Body frame: ``J Omegadot = J Omega x Omega + tau`` along the curve.
        """
        return _command.torque(self._inertia(), self._jets(t, 2)[1])

    def command(self, t: ArrayLike, *, C: float | None = None,
                K: float | None = None) -> Array:
        """The actuator's feed-forward command ``M = J (C (W2 - nabla_{W0} W1) + W1) / K``.

        The command of ``C taudot + tau = K M`` that flies the curve exactly
        (:func:`sasaki.command.command`).

        Parameters
        ----------
        t : float or array_like, shape=[...]
            Times, s.
        C : float
            The actuator's time constant, s, ``> 0`` (default: the one a
            ``min_command`` solution was solved for; otherwise required).
        K : float
            The actuator's gain, ``> 0`` (the same default).

        Returns
        -------
        ndarray, shape=[..., 3]
            Body frame; ``K M`` is in N m.

        Raises
        ------
        sasaki.errors.InputError
            ``C`` or ``K`` missing where the curve has no actuator of its own, or
            not ``> 0``.
        """
        own = self._actuator()
        if C is None or K is None:
            if own is None:
                raise InputError("command(t, C=..., K=...) needs the actuator's C (s) and K "
                                 "(> 0): this curve was not solved for an actuator")
            C, K = own[0] if C is None else C, own[1] if K is None else K
        W0, W1, W2 = self._jets(t, 3)
        return _command.command(self._inertia(), C, K, W0, W1, W2)


def jets_of(states: Array, slices: dict[str, slice], k: int, system: str) -> list[Any]:
    """The fields ``W0 .. W_{k-1}`` of ``states`` (``(..., n)``) by the layout's ``slices``;
    an :class:`InputError` naming the system when it has fewer jets."""
    if "Rd" in slices:  # a closed loop: R is the plant's, the jets the nominal's
        raise InputError(f"system {system!r} is a closed loop: its jets W0, W1, ... are the "
                         "nominal's, not the plant's; read the plant's field('Omega') (rad/s) "
                         "and field('tau') (N m)")
    names = [f"W{i}" for i in range(k)]
    missing = [n for n in names if n not in slices]
    if missing:
        raise InputError(f"system {system!r} has no field {missing[0]} (its layout: "
                         f"{list(slices)}): this quantity needs the jets {names}")
    return [states[..., slices[n]] for n in names]
