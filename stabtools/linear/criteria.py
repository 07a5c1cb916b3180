"""String-stability criteria from the linearisation coefficients ``β1, β2, β3``.

All functions broadcast over numpy arrays.

References
----------
R. E. Wilson, J. A. Ward, "Car-following models: fifty years of linear stability analysis – a mathematical
perspective", Transportation Planning and Technology 34(1), 3–18 (2011). doi:10.1080/03081060.2011.530826
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from stabtools.core.lazy import sympy as sp

__all__ = [
    "lambda2",
    "lambda2_expr",
    "string_stable",
    "instability_index",
    "RDCResult",
    "rational_driving",
    "long_wave_index",
    "long_wave_stable",
]


def lambda2(beta1: ArrayLike, beta2: ArrayLike, beta3: ArrayLike) -> np.ndarray:
    """Wilson–Ward long-wave coefficient (eq. 3.2).

    ``λ2 = β1/β3³ (β3²/2 − β2 β3 − β1)``; the uniform flow is string stable iff ``λ2 < 0``. [1/s]·s² units
    aside, only the sign matters.

    Near the RDC boundary ``β3 → 0⁻`` (eq. 3.1), ``λ2 ≈ β1²/|β3|³ → +∞``: the value stays finite and accurate
    to a few ulps for ``|β3|`` down to about ``1e-100`` (``|β3| = 1e-12`` gives ``≈ β1² · 1e36``) and becomes
    ``+inf`` once ``β1²/|β3|³`` exceeds the float range.  At ``β3 = 0`` (either signed zero) eq. 3.2 has a
    pole whose one-sided limits are ``+∞`` (``β3 < 0``) and ``−∞`` (``β3 > 0``): λ2 is NaN there (undefined,
    neither stable nor unstable; :func:`string_stable` is False).  The rounding error is at most about
    ``4 ε |β1/β3³| (β3²/2 + |β2 β3| + |β1|)`` (``ε`` = machine epsilon), so only close to ``λ2 = 0`` with
    large cancelling terms (stiff parameters) is the relative error large; use :func:`instability_index`
    (``sign λ2 = sign K`` under the RDC) for the sign there.

    Parameters
    ----------
    beta1 : array_like
        ``β1 = ∂f/∂s`` [1/s²] (eq. 3.1).
    beta2 : array_like
        ``β2 = ∂f/∂Δv`` [1/s].
    beta3 : array_like
        ``β3 = ∂f/∂v`` [1/s].

    Returns
    -------
    ndarray
        λ2, broadcast over the inputs (positive: string unstable).

    References
    ----------
    Wilson, R. E. & Ward, J. A. (2011), doi:10.1080/03081060.2011.530826.

    Examples
    --------
    >>> from stabtools import lambda2
    >>> round(float(lambda2(0.05, 0.1, -0.125)), 4)   # the paper's OVRV ACC at 15 m/s: 19/25
    0.76
    >>> lambda2([0.05, 0.05], [0.1, 0.5], [-0.125, -0.125]) < 0
    array([False,  True])
    """
    b1, b2, b3 = (np.asarray(b, dtype=float) for b in (beta1, beta2, beta3))
    with np.errstate(all="ignore"):
        out = b1 / b3**3 * (0.5 * b3**2 - b2 * b3 - b1)
        return np.where(b3 == 0, np.nan, out)[()]  # the pole of eq. 3.2: ±∞ depending on the side (see above)


def lambda2_expr(beta1, beta2, beta3) -> sp.Expr:
    """Symbolic λ2 (eq. 3.2) of sympy expressions ``β1, β2, β3``.

    Parameters
    ----------
    beta1, beta2, beta3 : sympy.Expr
        Symbolic ``β1`` [1/s²], ``β2`` [1/s], ``β3`` [1/s].

    Returns
    -------
    sympy.Expr
    """
    return beta1 / beta3**3 * (beta3**2 / 2 - beta2 * beta3 - beta1)


def string_stable(beta1: ArrayLike, beta2: ArrayLike, beta3: ArrayLike) -> np.ndarray:
    """``λ2 < 0`` (eq. 3.2).

    Parameters
    ----------
    beta1 : array_like
        ``β1 = ∂f/∂s`` [1/s²] (eq. 3.1).
    beta2 : array_like
        ``β2 = ∂f/∂Δv`` [1/s].
    beta3 : array_like
        ``β3 = ∂f/∂v`` [1/s].

    Returns
    -------
    ndarray of bool
    """
    return lambda2(beta1, beta2, beta3) < 0


def instability_index(beta1: ArrayLike, beta2: ArrayLike, beta3: ArrayLike) -> np.ndarray:
    """``K = β2² + 2β1 − (β2 − β3)² = 2β1 + 2β2β3 − β3²`` [1/s²].

    ``|G(iω)|² − 1 = ω² (K − ω²) / |den(iω)|²``, so the string amplifies exactly the band ``0 < ω² < K``;
    with the RDC, ``sign(λ2) = sign(K)`` since ``λ2 = −β1 K / (2 β3³)``.

    Parameters
    ----------
    beta1 : array_like
        ``β1 = ∂f/∂s`` [1/s²] (eq. 3.1).
    beta2 : array_like
        ``β2 = ∂f/∂Δv`` [1/s].
    beta3 : array_like
        ``β3 = ∂f/∂v`` [1/s].

    Returns
    -------
    ndarray
        ``K`` [1/s²]; positive: the band ``0 < ω < sqrt(K)`` is amplified.
    """
    b1, b2, b3 = (np.asarray(b, dtype=float) for b in (beta1, beta2, beta3))
    return 2 * b1 + 2 * b2 * b3 - b3**2


@dataclass(frozen=True)
class RDCResult:
    """Rational driving constraints ``β1 > 0, β2 > 0, β3 < 0`` (eq. 3.1).

    Parameters
    ----------
    beta1_positive, beta2_positive : bool
        Whether ``β1 > 0`` and ``β2 > 0`` hold.
    beta3_negative : bool
        Whether ``β3 < 0`` holds.
    """

    beta1_positive: bool
    beta2_positive: bool
    beta3_negative: bool

    @property
    def ok(self) -> bool:
        return self.beta1_positive and self.beta2_positive and self.beta3_negative

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the violated constraints, e.g. ``("beta3 < 0",)``."""
        names = ("beta1 > 0", "beta2 > 0", "beta3 < 0")
        flags = (self.beta1_positive, self.beta2_positive, self.beta3_negative)
        return tuple(n for n, f in zip(names, flags, strict=True) if not f)

    def __str__(self) -> str:
        return "RDC satisfied" if self.ok else "RDC violated: " + ", ".join(self.failed)


def rational_driving(beta1: float, beta2: float, beta3: float) -> RDCResult:
    """Check the RDC (eq. 3.1) for one vehicle; the result names any constraint that fails.

    Parameters
    ----------
    beta1 : float
        ``β1 = ∂f/∂s`` [1/s²] (eq. 3.1).
    beta2 : float
        ``β2 = ∂f/∂Δv`` [1/s].
    beta3 : float
        ``β3 = ∂f/∂v`` [1/s].

    Returns
    -------
    RDCResult
        Truthy when all three constraints hold.
    """
    return RDCResult(bool(beta1 > 0), bool(beta2 > 0), bool(beta3 < 0))


def rdc_mask(beta1: ArrayLike, beta2: ArrayLike, beta3: ArrayLike, margin: float = 0.0) -> np.ndarray:
    """Vectorised RDC: ``β1 > margin, β2 > margin, β3 < −margin``."""
    b1, b2, b3 = (np.asarray(b, dtype=float) for b in (beta1, beta2, beta3))
    return (b1 > margin) & (b2 > margin) & (b3 < -margin)


def long_wave_index(beta1: ArrayLike, beta2: ArrayLike, beta3: ArrayLike, axis: int = -1) -> np.ndarray:
    r"""Long-wave criterion of a heterogeneous platoon (mean over ``axis`` of the vehicles).

    Derivation. For vehicle *i* write ``x = ω²`` and ``K_i`` as in :func:`instability_index`. Then exactly

    .. math:: |G_i(i\omega)|^2 = 1 + \frac{x (K_i - x)}{(\beta_{1,i} - x)^2 + (\beta_{2,i}-\beta_{3,i})^2 x},

    so ``ln |G_i|² = K_i x / β1,i² + O(x²)``.  The platoon's gain is the product, hence

    .. math:: \ln \prod_i |G_i(i\omega)|^2 = \omega^2 \sum_i K_i / \beta_{1,i}^2 + O(\omega^4).

    Long waves are amplified along the platoon iff ``Σ K_i/β1,i² > 0``.  This function returns the
    **mean** ``(1/m) Σ K_i/β1,i²`` [s²] (positive: long-wave unstable).  In terms of each vehicle's own λ2
    (eq. 3.2), ``K_i/β1,i² = −2 β3,i³ λ2,i / β1,i³``, a positive multiple of ``λ2,i`` under the RDC; so for
    identical vehicles the criterion reduces to the sign of λ2, and for a mix it weighs each vehicle's λ2 by
    ``−2β3³/β1³``.

    Parameters
    ----------
    beta1 : array_like
        ``β1 = ∂f/∂s`` [1/s²] (eq. 3.1).
    beta2 : array_like
        ``β2 = ∂f/∂Δv`` [1/s].
    beta3 : array_like
        ``β3 = ∂f/∂v`` [1/s].
    axis : int, default -1
        Axis running over the platoon's vehicles.

    Returns
    -------
    ndarray
        Mean of ``K_i / β1,i²`` [s²] over ``axis``.
    """
    b1 = np.asarray(beta1, dtype=float)
    k = instability_index(beta1, beta2, beta3)
    return np.mean(k / b1**2, axis=axis)


def long_wave_stable(beta1: ArrayLike, beta2: ArrayLike, beta3: ArrayLike, axis: int = -1) -> np.ndarray:
    """``long_wave_index < 0``: the heterogeneous platoon damps long waves.

    Parameters
    ----------
    beta1 : array_like
        ``β1 = ∂f/∂s`` [1/s²] (eq. 3.1).
    beta2 : array_like
        ``β2 = ∂f/∂Δv`` [1/s].
    beta3 : array_like
        ``β3 = ∂f/∂v`` [1/s].
    axis : int, default -1
        Axis running over the platoon's vehicles.

    Returns
    -------
    ndarray of bool
    """
    return long_wave_index(beta1, beta2, beta3, axis=axis) < 0
