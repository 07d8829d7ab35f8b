"""Gaussian fuzzy partitions, rule bases and fuzzy basis functions.

The fuzzy systems of seeds 000 and 001 use a singleton fuzzifier, product inference
and a centre-average (weighted-average) defuzzifier.  For rule ``l`` with firing
strength ``mu_l(z) = prod_j mu_{X_lj}(z_j)`` the normalised firing strengths (fuzzy
basis functions) are

.. math:: \\xi_l(z) = \\mu_l(z) / \\sum_k \\mu_k(z),

and a fuzzy system with singleton consequents is ``y = Y_d(z) theta`` with the block
regressor ``Y_d = blkdiag(xi^T, ..., xi^T)`` (seed 000 (5)-(7); seed 001 (11)).

Basis functions are computed in log space (sum of log-memberships, subtract the
maximum, exponentiate, normalise), so ``xi`` is finite, non-negative and sums to one
even far outside the universe of discourse, where every membership underflows to 0.
The computation is the compiled kernel :func:`fuzzy_basis` (see :mod:`controllers.jit`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from .errors import ControllerError, ParameterError
from .jit import kernel
from .linalg import pairwise_sum

__all__ = [
    "DiagonalRuleBase",
    "GaussianPartition",
    "ProductRuleBase",
    "RuleBase",
    "block_regressor",
    "fuzzy_basis",
    "gaussian_membership",
    "rule_table",
]


def gaussian_membership(
    z: float | np.ndarray, centers: Sequence[float] | np.ndarray, sigma: float | np.ndarray
) -> np.ndarray:
    """Gaussian membership grades ``exp(-0.5 * ((z - c) / sigma)**2)``.

    Parameters
    ----------
    z : float or ndarray
        Premise value(s); broadcast against ``centers``.
    centers : array_like, shape (n,)
        Centres ``c`` of the fuzzy sets.
    sigma : float or array_like, shape (n,)
        Widths (standard deviations), all > 0.

    Returns
    -------
    ndarray, shape (n,) (or the broadcast shape of ``z`` and ``centers``)
        Membership grades in [0, 1].
    """
    c = np.asarray(centers, dtype=float)
    sg = np.asarray(sigma, dtype=float)
    if np.any(~(sg > 0)):
        raise ParameterError("sigma must be > 0")
    d = (np.asarray(z, dtype=float) - c) / sg
    return np.exp(-0.5 * d * d)


@kernel
def fuzzy_basis(
    z: np.ndarray, centers: np.ndarray, sigmas: np.ndarray, starts: np.ndarray,
    idx: np.ndarray, xi: np.ndarray,
) -> int:
    """Fuzzy basis functions ``xi_l = mu_l / sum_k mu_k`` of an indexed rule base.

    Product inference, singleton fuzzifier, Gaussian sets (seed 000 (5)-(6); seed 001
    (11)-(12)), in log space: for premise ``j`` the log-memberships
    ``-0.5 ((z_j - c) / sigma)^2`` are shifted by their maximum (if a square overflows,
    the set(s) nearest in units of ``sigma`` get 0 and the others ``-inf``, the limit of
    the normalised grades); rule ``l`` sums the shifted values of its sets; the sums are
    shifted by their maximum, exponentiated and divided by their (pairwise) sum.

    Parameters
    ----------
    z : ndarray, shape (h,)
        Premise values.
    centers, sigmas : ndarray, shape (n_1 + ... + n_h,)
        Centres and widths of every premise's sets, premise after premise.
    starts : ndarray of int, shape (h + 1,)
        Premise ``j``'s sets are ``centers[starts[j]:starts[j + 1]]``.
    idx : ndarray of int, shape (r, h)
        ``idx[l, j]``: the set of premise ``j`` in rule ``l``.
    xi : ndarray, shape (r,)
        Output: the basis functions (finite, >= 0, summing to one up to rounding).

    Returns
    -------
    int
        -1, or the index of the first non-finite premise (``xi`` is then undefined).
    """
    h = z.shape[0]
    r = idx.shape[0]
    lm = np.empty(centers.shape[0])
    for l in range(r):
        xi[l] = 0.0
    for j in range(h):
        zj = float(z[j])  # a float, so that the interpreted kernel overflows to inf silently too
        if not math.isfinite(zj):
            return j
        a, b = starts[j], starts[j + 1]
        finite = True
        for k in range(a, b):
            d = (zj - float(centers[k])) / float(sigmas[k])
            v = -0.5 * d * d
            lm[k] = v
            if not math.isfinite(v):
                finite = False
        if not finite:
            amin = math.inf
            for k in range(a, b):
                ad = abs((zj - centers[k]) / sigmas[k])
                if ad < amin:
                    amin = ad
            for k in range(a, b):
                lm[k] = 0.0 if abs((zj - centers[k]) / sigmas[k]) == amin else -math.inf
        top = lm[a]
        for k in range(a + 1, b):
            if lm[k] > top:
                top = lm[k]
        for k in range(a, b):
            lm[k] = lm[k] - top
        for l in range(r):
            xi[l] = xi[l] + lm[a + idx[l, j]]
    top = xi[0]
    for l in range(1, r):
        if xi[l] > top:
            top = xi[l]
    for l in range(r):
        xi[l] = math.exp(xi[l] - top)
    total = pairwise_sum(xi)
    for l in range(r):
        xi[l] = xi[l] / total
    return -1


@dataclass(frozen=True)
class GaussianPartition:
    """Gaussian fuzzy sets on one premise variable.

    Parameters
    ----------
    centers : tuple of float, length n
        Centres of the ``n`` sets (finite).  Lists are accepted and stored as tuples.
    sigma : float or tuple of float (length n)
        Common width or one width per set, all > 0 and finite.
    name : str, optional
        Name of the premise variable (for rule tables).
    """

    centers: tuple[float, ...]
    sigma: float | tuple[float, ...]
    name: str = ""

    def __post_init__(self) -> None:
        centers = tuple(float(c) for c in np.ravel(np.asarray(self.centers, dtype=float)))
        if len(centers) == 0:
            raise ParameterError(f"GaussianPartition {self.name!r}: centers must not be empty")
        if not all(math.isfinite(c) for c in centers):
            raise ParameterError(
                f"GaussianPartition {self.name!r}: centers must be finite, got {centers}"
            )
        object.__setattr__(self, "centers", centers)
        if np.ndim(self.sigma) == 0:
            sig: float | tuple[float, ...] = float(self.sigma)  # type: ignore[arg-type]
            sig_list = [sig]
        else:
            sig = tuple(float(s) for s in np.ravel(np.asarray(self.sigma, dtype=float)))
            if len(sig) != len(centers):
                raise ParameterError(
                    f"GaussianPartition {self.name!r}: sigma has {len(sig)} entries, "
                    f"expected 1 or {len(centers)} (one per centre)"
                )
            sig_list = list(sig)
        if not all(math.isfinite(s) and s > 0 for s in sig_list):
            raise ParameterError(
                f"GaussianPartition {self.name!r}: sigma must be finite and > 0, got {sig}"
            )
        object.__setattr__(self, "sigma", sig)

    @property
    def size(self) -> int:
        """Number of fuzzy sets ``n``."""
        return len(self.centers)

    def _sigma_array(self) -> np.ndarray:
        return np.broadcast_to(np.asarray(self.sigma, dtype=float), (self.size,))

    def membership(self, z: float) -> np.ndarray:
        """Membership grades of ``z`` in every set, shape (n,)."""
        return gaussian_membership(float(z), self.centers, self._sigma_array())

    def log_membership(self, z: float) -> np.ndarray:
        """Natural log of the membership grades, ``-0.5 ((z - c)/sigma)^2``.

        Parameters
        ----------
        z : float
            Premise value (finite).

        Returns
        -------
        ndarray, shape (n,)
            Log-membership grades (<= 0).  For ``|z|`` so large that the squares
            overflow, the set(s) nearest in units of ``sigma`` get 0 and the others
            ``-inf``, which is the limit of the normalised grades.
        """
        d = (float(z) - np.asarray(self.centers)) / self._sigma_array()
        with np.errstate(over="ignore"):
            lm = -0.5 * d * d
        if not np.all(np.isfinite(lm)):
            ad = np.abs(d)
            lm = np.where(ad == ad.min(), 0.0, -np.inf)
        return lm


@runtime_checkable
class RuleBase(Protocol):
    """Interface shared by :class:`ProductRuleBase` and :class:`DiagonalRuleBase`."""

    @property
    def n_rules(self) -> int: ...

    @property
    def n_premises(self) -> int: ...

    @property
    def rules(self) -> tuple[tuple[int, ...], ...]: ...

    def basis(self, z: np.ndarray) -> np.ndarray: ...


class _IndexedRuleBase:
    """Rule base defined by an integer table ``idx[l, j]`` = set of premise j in rule l."""

    def __init__(self, partitions: Sequence[GaussianPartition], idx: np.ndarray) -> None:
        self._partitions = tuple(partitions)
        self._idx = np.ascontiguousarray(idx, dtype=np.int64)
        self._idx.setflags(write=False)
        self._centers = np.array([c for p in self._partitions for c in p.centers], dtype=float)
        self._sigmas = np.concatenate([p._sigma_array() for p in self._partitions]).astype(float)
        self._starts = np.cumsum([0] + [p.size for p in self._partitions]).astype(np.int64)

    @property
    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(centers, sigmas, starts, idx)`` as :func:`fuzzy_basis` takes them."""
        return self._centers, self._sigmas, self._starts, self._idx

    @property
    def partitions(self) -> tuple[GaussianPartition, ...]:
        """The premise partitions, in premise order."""
        return self._partitions

    @property
    def n_rules(self) -> int:
        """Number of rules ``r``."""
        return int(self._idx.shape[0])

    @property
    def n_premises(self) -> int:
        """Number of premise variables ``h``."""
        return len(self._partitions)

    @property
    def rules(self) -> tuple[tuple[int, ...], ...]:
        """Set indices per rule: ``rules[l][j]`` is the set of premise ``j`` in rule ``l``."""
        return tuple(tuple(int(i) for i in row) for row in self._idx)

    def log_firing(self, z: np.ndarray) -> np.ndarray:
        """Log firing strengths ``log mu_l(z)`` up to a common additive constant, shape (r,).

        Each premise's log-memberships are shifted by their maximum first; since every
        rule uses exactly one set of every premise, the shift is common to all rules and
        cancels in the normalisation.
        """
        zz = np.asarray(z, dtype=float).reshape(-1)
        if zz.shape[0] != self.n_premises:
            raise ControllerError(
                f"premise vector z has {zz.shape[0]} entries, expected {self.n_premises}"
            )
        total = np.zeros(self.n_rules)
        for j, part in enumerate(self._partitions):
            if not math.isfinite(zz[j]):
                raise ControllerError(f"premise z[{j}] is not finite ({zz[j]})")
            lm = part.log_membership(zz[j])
            lm = lm - lm.max()
            total = total + lm[self._idx[:, j]]
        return total

    def basis(self, z: np.ndarray) -> np.ndarray:
        """Normalised firing strengths (fuzzy basis functions) ``xi``.

        Product inference, singleton fuzzifier, centre-average defuzzifier:
        ``xi_l = mu_l / sum_k mu_k`` (seed 000 (6); seed 001 (11)-(12)).

        Parameters
        ----------
        z : ndarray, shape (h,)
            Premise values (finite).

        Returns
        -------
        ndarray, shape (r,)
            ``xi >= 0``, finite, ``sum(xi) == 1`` up to rounding.

        Raises
        ------
        ControllerError
            If ``z`` has the wrong length or a non-finite entry.
        """
        zz = np.ascontiguousarray(z, dtype=float).reshape(-1)
        if zz.shape[0] != self.n_premises:
            raise ControllerError(
                f"premise vector z has {zz.shape[0]} entries, expected {self.n_premises}"
            )
        xi = np.empty(self.n_rules)
        bad = fuzzy_basis(zz, self._centers, self._sigmas, self._starts, self._idx, xi)
        if bad >= 0:
            raise ControllerError(f"premise z[{bad}] is not finite ({zz[bad]})")
        return xi

    def __repr__(self) -> str:
        names = ", ".join(p.name or f"z{j}" for j, p in enumerate(self._partitions))
        return f"{type(self).__name__}(premises=[{names}], n_rules={self.n_rules})"


class ProductRuleBase(_IndexedRuleBase):
    """Complete rule base: every combination of one set per premise.

    Rule ordering: the Cartesian product in C (row-major) order, the first partition
    varying slowest and the last fastest.  With partitions of sizes ``(n1, ..., nh)``
    rule ``l`` uses sets ``(i1, ..., ih)`` with ``l = ((i1 * n2 + i2) * n3 + i3) ...``.
    ``n_rules = n1 * n2 * ... * nh`` (e.g. 5 x 3 = 15 for the pendulum of seed 001,
    3^4 = 81 for the FB robot baseline of seed 001).

    Parameters
    ----------
    partitions : sequence of GaussianPartition, length h
        One partition per premise variable.
    """

    def __init__(self, partitions: Sequence[GaussianPartition]) -> None:
        parts = tuple(partitions)
        if len(parts) == 0:
            raise ParameterError("partitions must contain at least one GaussianPartition")
        for p in parts:
            if not isinstance(p, GaussianPartition):
                raise ParameterError(f"partitions must be GaussianPartition, got {type(p)}")
        idx = np.array(list(itertools.product(*[range(p.size) for p in parts])), dtype=int)
        super().__init__(parts, idx.reshape(-1, len(parts)))


class DiagonalRuleBase(_IndexedRuleBase):
    """Diagonal rule base: rule ``i`` is "z1 is X_i and z2 is X_i and ... zh is X_i".

    All partitions must have the same number of sets ``n``; there are ``n`` rules, rule
    ``i`` using set ``i`` of every premise (seed 001 Example 2: "Rule i: qd1 is Xi and
    qd2 is Xi", 3 rules).

    Parameters
    ----------
    partitions : sequence of GaussianPartition, length h
        One partition per premise variable, all of equal size.
    """

    def __init__(self, partitions: Sequence[GaussianPartition]) -> None:
        parts = tuple(partitions)
        if len(parts) == 0:
            raise ParameterError("partitions must contain at least one GaussianPartition")
        for p in parts:
            if not isinstance(p, GaussianPartition):
                raise ParameterError(f"partitions must be GaussianPartition, got {type(p)}")
        sizes = {p.size for p in parts}
        if len(sizes) != 1:
            raise ParameterError(
                "partitions of a DiagonalRuleBase must all have the same number of sets, "
                f"got sizes {[p.size for p in parts]}"
            )
        n = sizes.pop()
        idx = np.repeat(np.arange(n)[:, None], len(parts), axis=1)
        super().__init__(parts, idx)


def block_regressor(xi: np.ndarray, m: int) -> np.ndarray:
    """Block fuzzy regressor ``Y_d = blkdiag(xi^T, ..., xi^T)`` (seed 000 (7)).

    Parameters
    ----------
    xi : ndarray, shape (r,)
        Fuzzy basis functions.
    m : int
        Number of outputs (blocks).

    Returns
    -------
    ndarray, shape (m, m*r)
        Row ``i`` holds ``xi`` in columns ``i*r : (i+1)*r``; so ``Y_d @ theta`` with
        ``theta`` of shape (m*r,) evaluates output ``i`` with parameters
        ``theta[i*r:(i+1)*r]`` (equivalently ``theta.reshape(m, r)[i]``).
    """
    if int(m) != m or m < 1:
        raise ParameterError(f"m must be a positive integer, got {m}")
    x = np.asarray(xi, dtype=float).reshape(1, -1)
    return np.kron(np.eye(int(m)), x)


def rule_table(rule_base: RuleBase) -> list[tuple[int, ...]]:
    """Set indices per rule, for printing rule tables.

    Parameters
    ----------
    rule_base : ProductRuleBase or DiagonalRuleBase

    Returns
    -------
    list of tuple of int, length r
        Entry ``l`` is ``(i1, ..., ih)``: rule ``l`` reads "z1 is X_{i1} and ... and
        zh is X_{ih}".
    """
    return list(rule_base.rules)
