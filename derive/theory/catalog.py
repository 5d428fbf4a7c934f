"""The claims of the theory check: what each states, where the paper states it, its correction.

One :class:`Claim` per row group of ``generated/theory_check.md``, in the
report's order.  ``so3`` names the label of the SO(3) paper check
(``generated/paper_check.json``) that judges the same statement, where one
does; ``tests/test_theory_check.py`` requires the two routes to agree.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import claims as C
from . import transcriptions as tr

__all__ = ["Claim", "CLAIMS", "LABELS", "corrected_text"]


@dataclass(frozen=True)
class Claim:
    """One claim of the paper's general theory.

    Attributes
    ----------
    label : str
        Identifier (the unit ``theory_check <label>`` of ``make derive``).
    title : str
        The claim in words, with the paper's reference.
    fn : callable
        :mod:`.claims` function: ``(Local, rng) -> residuals``.
    corrected : str
        Key of :data:`.transcriptions.CORRECTED`, or literal text (``"text:..."``).
    so3 : str
        The SO(3) paper-check label of the same statement ("" if none).
    """

    label: str
    title: str
    fn: C.ClaimFn
    corrected: str = ""
    so3: str = ""


_ISOMETRY = (
    r"text:$\psi = F_{1,1}^{-1}\circ F_{\varepsilon_1,\varepsilon_2}$ is an isometry only if "
    r"$\varepsilon_2 = \varepsilon_1^2$; in general $G_{\varepsilon_1,\varepsilon_2} = "
    r"\sigma^*G_{1,\varepsilon_2/\varepsilon_1^2}$ for "
    r"$\sigma(x,\dot x,\ddot x) = (x,\dot x/\varepsilon_1,\ddot x/\varepsilon_1^2)$, which maps "
    r"geodesics to geodesics: up to isometry the weights are one parameter "
    r"$\varepsilon_2/\varepsilon_1^2$ (whether those metrics are isometric by another map "
    r"is not decided here)"
)

CLAIMS: tuple[Claim, ...] = (
    Claim(
        "connection_map",
        "Theorem: K~ = (K1, K2) is a connection map (K1 o J = tau^1_*, K2 o J = K1)",
        C.connection_map,
    ),
    Claim(
        "K_formula",
        "K1(Gamma') = eps1 nabla v, K2(Gamma') = eps2 nabla y + eps1/2 R(v,q')v at eps1 = eps2 = 1;"
        " Phi(Gamma') = (q', nabla v) on TM",
        C.k_formula,
        so3="geodesic_T2M",
    ),
    Claim(
        "K_formula_weighted",
        "the same formulas under F_{eps1,eps2} with (eps1, eps2) = (2/3, 5/4)",
        C.k_formula_weighted,
        "K_T2",
    ),
    Claim(
        "geodesic_T2M",
        "Theorem: geodesic equations of the generalized Sasaki metric on T^(2)M (F_{1,1})",
        C.geodesic_t2m,
        "GEODESIC_T2M",
        "geodesic_T2M",
    ),
    Claim(
        "remark_2horizontal",
        "Remark 1: a 2-horizontal geodesic (Y = 0) projects to a geodesic of TM",
        C.remark_2horizontal,
    ),
    Claim(
        "remark_1horizontal",
        "Remark 2: a 1-horizontal geodesic (V = Y = 0) projects to a geodesic of M",
        C.remark_1horizontal,
    ),
    Claim(
        "corollary_2jet",
        "Corollary: j^2 q is a geodesic of T^(2)M iff q is a geodesic (and the proof's steps)",
        C.corollary_claim,
        so3="corollary_2jet",
    ),
    Claim(
        "corollary_proof",
        "the geodesic equations of j^2 q printed in the corollary's proof",
        C.corollary_proof,
        "COROLLARY_2JET",
        "corollary_2jet",
    ),
    Claim(
        "jet_energy_T2",
        "E^(2)_{eps1,eps2}[j^2 q] = int |q'|^2 + |nabla q'|^2/eps1^2 + |nabla^2 q'|^2/(4 eps2^2)",
        C.jet_energy_t2,
    ),
    Claim(
        "weighted_isometry",
        "all weighted metrics G_{eps1,eps2} are isometric, with the same geodesics up to isometry",
        C.weighted_isometry,
        _ISOMETRY,
    ),
    Claim(
        "sasaki_geodesic_TM",
        "eq. sasaki_geodesic_TM: geodesics of the Sasaki metric on TM",
        C.sasaki_tm,
        so3="eq: sasaki_geodesic_TM",
    ),
    Claim(
        "weighted_sasaki_TM",
        "eq. weighted_Sasaki_metric: the pull-back of the Sasaki metric through F_eps",
        C.weighted_sasaki_tm,
    ),
    Claim(
        "cubic_tension",
        "eq. cubic_tension: Euler-Lagrange equation of the weighted Sasaki energy on j^1 q",
        C.cubic_tension,
        so3="eq: cubic_tension",
    ),
)

LABELS: tuple[str, ...] = tuple(c.label for c in CLAIMS)
BY_LABEL = {c.label: c for c in CLAIMS}


def corrected_text(claim: Claim) -> str:
    """The corrected form of ``claim`` as LaTeX/markdown ("" if it has none)."""
    if not claim.corrected:
        return ""
    if claim.corrected.startswith("text:"):
        return claim.corrected[5:]
    tm = claim.corrected in ("CUBIC_TENSION", "SASAKI_TM")
    return "; ".join(f"{e.name}: ${tr.latex(e, tm)}$" for e in tr.CORRECTED[claim.corrected])
