"""Gain-design recipes: LMI synthesis for the scenarios' controllers.

A scenario names its recipe under ``design:``; ``fuzzycosim design <system>`` (and
``fuzzycosim run`` when the stored design is missing or stale) calls it and writes
the resulting parameters to ``build/design/<system>.json``, from where the run
applies them to the named component.
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from fuzzycosim.controllers import (
    DesignError,
    design_hinf_gain,
    estimate_mismatch_bound,
    sample_mismatch_jacobians,
)
from fuzzycosim.fmus.inverted_pendulum.dynamics import PendulumParams, f_and_g
from fuzzycosim.fmus.two_link_arm.dynamics import ArmParams, coriolis, gravity, mass_matrix
from fuzzycosim.orchestrator.safeio import make_folder, read_limited, write_atomic
from fuzzycosim.orchestrator.structure import safe_name

__all__ = ["RECIPES", "design_system", "design_path", "load_design", "pendulum_hinf", "theorem3_wa_bound"]

logger = logging.getLogger(__name__)

ROOT = Path(__file__).resolve().parent.parent


def pendulum_hinf(spec: dict[str, Any], plant_params: dict[str, float]) -> dict[str, Any]:
    """H-infinity gain of the seed 001 pendulum controllers (LMI of ``controllers.lmi``).

    M form of the plant. The pendulum is ``x1'' = f(x) + g(x) u + d`` (seed 001 (1),
    ``g > 0`` on the operating range). Dividing by ``g``::

        (1/g(x)) x1'' = f(x)/g(x) + u + d/g(x),   i.e.   M(x) x1'' = F(x) + u + w

    with ``M = 1/g``, ``F = +f/g`` and ``w = d/g``. The ideal (feedback-linearising)
    law that makes ``x1'' = v`` is therefore ``u = M(x) v - F(x) = M(x) v - f/g``, and
    the feed-forward term evaluated on the reference is ``M(xd) xd'' - F(xd)``.

    Mismatch. With ``v = xd'' + Lam e'`` the part of the ideal law that the
    feed-forward term does not supply is
    ``Delta = M(x)(xd'' + Lam e') - F(x) - [M(xd) xd'' - F(xd)]``; it vanishes at
    ``eo = [e; s] = 0``. ``Psi_e`` is estimated by sampling along the desired
    trajectory: at each of ``n_samples`` points ``(xd, xd', xd'')`` of ``xd = A sin t``
    over one period the Jacobian ``dDelta/d eo`` is taken by finite differences, and
    ``Psi_e`` is the smallest-trace bound over the samples (times 1.1).

    (An earlier version used ``F = -f/g``, a sign error that flips the drift term of
    ``Delta``: Psi_e [[204.7, -20.6], [-20.6, 2.08]], K = 16.996, P = 81.68, against
    [[73.19, 12.34], [12.34, 2.08]], K = 17.049, P = 48.92 with ``F = +f/g``.)

    Parameters
    ----------
    spec : dict
        ``rho1`` (attenuation level), ``Q`` (scalar weight, ``Q = q I``), ``Lam``,
        ``amplitude`` (rad) and ``omega`` (rad/s) of the reference, ``n_samples``, and
        optionally ``k_max`` (actuator authority: K <= k_max, may make the LMI infeasible).
    plant_params : dict
        Nominal plant parameters (mc, m, l, g).

    Returns
    -------
    dict
        ``{"parameters": {"K[1,1]": ..., "Lam[1,1]": ...}, "report": {...}}``.
    """
    p = PendulumParams(**{k: float(v) for k, v in plant_params.items() if k in ("mc", "m", "l", "g")})
    lam = float(spec.get("Lam", 2.0))
    rho1 = float(spec.get("rho1", 0.5))
    q = float(spec.get("Q", 0.1))
    amp = float(spec.get("amplitude", np.pi / 30))
    om = float(spec.get("omega", 1.0))
    n = int(spec.get("n_samples", 64))
    k_max = spec.get("k_max")
    Lam = np.array([[lam]])

    def m_form(x: np.ndarray, xdot: np.ndarray) -> tuple[float, float]:
        f, g = f_and_g(np.array([x[0], xdot[0]]), p)
        return 1.0 / g, f / g  # M, F with M x'' = F + u (+ w): x'' = f + g u divided by g

    def delta(x, xdot, xd, xd_dot, xd_ddot):  # noqa: ANN001, ANN202
        M, F = m_form(x, xdot)
        Md, Fd = m_form(xd, xd_dot)
        edot = xd_dot - xdot
        return np.array([M * (xd_ddot[0] + lam * edot[0]) - F - (Md * xd_ddot[0] - Fd)])

    t = np.linspace(0.0, 2 * np.pi / om, n, endpoint=False)
    samples = np.stack(
        [amp * np.sin(om * t), amp * om * np.cos(om * t), -amp * om * om * np.sin(om * t)], axis=1
    )[:, :, None]
    jac = sample_mismatch_jacobians(delta, Lam, samples)
    psi_e = estimate_mismatch_bound(jac)
    d = design_hinf_gain(Lam, rho1, q * np.eye(2), psi_e,
                         k_max=None if k_max is None else float(k_max))
    return {
        "parameters": {"K[1,1]": float(d.K[0, 0]), "Lam[1,1]": lam},
        "report": {
            "recipe": "pendulum_hinf",
            "K": d.K.tolist(),
            "P": d.P.tolist(),
            "Psi_e": psi_e.tolist(),
            "rho1": rho1,
            "c_rho": d.c_rho,
            "Q": (q * np.eye(2)).tolist(),
            "max_eig_lmi": d.max_eig,
        },
    }


def arm_hinf(spec: dict[str, Any], plant_params: dict[str, float]) -> dict[str, Any]:
    """H-infinity gain of the two-link arm controllers (LMI of ``controllers.lmi``, m = 2).

    Plant in M form, ``M(q) q'' + C q' + g = tau + w`` (friction counted in ``w``). The
    mismatch ``Delta = M(q)(qd'' + Lam e') + C(q, q') q' + g(q) - [M(qd) qd'' + C(qd, qd') qd'
    + g(qd)]`` is linearised in ``eo = [e; s]`` by finite differences at ``n_samples`` points
    of the reference ``qd = A [sin(w t), cos(w t)]`` over one period; ``Psi_e`` is the
    smallest-trace bound over the samples.

    Parameters
    ----------
    spec : dict
        ``Lam`` (scalar, ``Lam I``), ``rho1``, ``Q`` (scalar), ``amplitude``, ``omega``,
        ``n_samples``, optional ``k_max``.
    plant_params : dict
        Nominal plant parameters (``p1`` .. ``p5``, ``g``).
    """
    d = ArmParams()
    p = np.array([float(plant_params.get(f"p{i + 1}", d.p[i])) for i in range(5)])
    a = ArmParams(p=p, g=float(plant_params.get("g", d.g)))
    lam = float(spec.get("Lam", 5.0))
    rho1 = float(spec.get("rho1", 0.5))
    q = float(spec.get("Q", 0.1))
    amp = float(spec.get("amplitude", 1.0))
    om = float(spec.get("omega", 1.0))
    n = int(spec.get("n_samples", 48))
    k_max = spec.get("k_max")
    Lam = lam * np.eye(2)

    def delta(x, xdot, xd, xd_dot, xd_ddot):  # noqa: ANN001, ANN202
        edot = xd_dot - xdot
        act = mass_matrix(x, a) @ (xd_ddot + Lam @ edot) + coriolis(x, xdot, a) @ xdot + gravity(x, a)
        ref = mass_matrix(xd, a) @ xd_ddot + coriolis(xd, xd_dot, a) @ xd_dot + gravity(xd, a)
        return act - ref

    t = np.linspace(0.0, 2 * np.pi / om, n, endpoint=False)
    qd = amp * np.stack([np.sin(om * t), np.cos(om * t)], axis=1)
    qd1 = amp * om * np.stack([np.cos(om * t), -np.sin(om * t)], axis=1)
    qd2 = -om * om * qd
    samples = np.stack([qd, qd1, qd2], axis=1)
    jac = sample_mismatch_jacobians(delta, Lam, samples)
    psi_e = estimate_mismatch_bound(jac)
    des = design_hinf_gain(Lam, rho1, q * np.eye(4), psi_e, k_max=None if k_max is None else float(k_max))
    K = 0.5 * (des.K + des.K.T)
    params = {f"K[{i + 1},{j + 1}]": float(K[i, j]) for i in range(2) for j in range(2)}
    params.update({"Lam[1,1]": lam, "Lam[1,2]": 0.0, "Lam[2,1]": 0.0, "Lam[2,2]": lam})
    return {
        "parameters": params,
        "report": {"recipe": "arm_hinf", "K": K.tolist(), "P": des.P.tolist(), "Psi_e": psi_e.tolist(),
                   "rho1": rho1, "c_rho": des.c_rho, "Q": (q * np.eye(4)).tolist(), "Lam": Lam.tolist(),
                   "max_eig_lmi": des.max_eig},
    }


def coop_motion_force(spec: dict[str, Any], plant_params: dict[str, float]) -> dict[str, Any]:
    """Gains K, Pm of seed 000 Theorem 4 from LMI (39) with a search over kappa.

    The mismatch of (35). With ``qa' = q1d' + Lam em`` (so that ``s = qa' - q1'``) the
    reduced plant ``J^T(M q'' + C q' + g) = J^T tau`` (``q' = J q1'``,
    ``q'' = J q1'' + Jdot q1'``) reads ``J^T M J s' = -J^T(M Jdot + C J) s + J^T f - J^T tau``
    with the ideal term evaluated on ``qa``::

        f(q, q', qa', qa'') = M(q)(J qa'' + Jdot qa') + C(q, q') J qa' + g(q)

    (the Coriolis term times ``qa'``; its ``s`` part is the ``-C s`` of (35), which the
    skew symmetry removes from ``V'``). The fuzzy term approximates
    ``fd = f(qd, qd', qd', qd'')``, so the mismatch (35) leaves is ``J(q1)^T (f - fd)``:
    both terms premultiplied by the actual ``J(q1)``. (An earlier version used
    ``J(q1)^T f - J(q1d)^T fd`` with ``f`` on ``q1'``, which adds ``(J(q1) - J(q1d))^T fd``:
    ``max ||Le||`` 268.2 against 202.6.) ``Jdot(q1, q1') qa'`` is exact, by polarisation
    of the bilinear ``Jdot(q1, u) v`` (symmetric: ``J`` is the Jacobian of ``q(q1)``):
    ``(Jdot q')(q1' + qa') - (Jdot q')(q1' - qa') = 4 Jdot(q1, q1') qa'``.

    Sampling. Along one period of the reference ``q1d = [1 + 0.25 cos t, 1 + 0.25 sin t,
    0.25]`` (``n_samples`` points) ``J^T (f - fd)`` is linearised in ``eo = [em; s]`` by
    central differences: ``J^T (f - fd) = Le em + Ls s + O(||eo||^2)``.

    The Psi bounds from inequality (37),
    ``s^T J^T Delta_f <= s^T (Psi_s + I/(2 kappa^2)) s + ||Lam em||^2 s^T Psi_se s
    + em^T (Psi_e + (kappa^2/2) Psi_J) em``, step by step:

    1. ``s^T J^T Delta_f = s^T Ls s + s^T Le em`` (to first order in ``eo``).
    2. ``s^T Ls s <= ||Ls||_2 ||s||^2``, so ``Psi_s = max_i ||Ls,i||_2 I`` over the samples.
    3. The cross term by Young's inequality with the free ``kappa > 0`` of (37):
       ``s^T Le em <= (1/(2 kappa^2)) ||s||^2 + (kappa^2/2) ||Le em||^2``
       ``<= (1/(2 kappa^2)) ||s||^2 + (kappa^2/2) max_i ||Le,i||_2^2 ||em||^2``; the first
       part is the ``I/(2 kappa^2)`` of (37), the second its ``(kappa^2/2) Psi_J`` with
       ``Psi_J = max_i ||Le,i||_2^2 I``.
    4. Nothing of the linear part is left over for ``Psi_e``: ``Psi_e = 0`` (it would
       bound an ``em``-only term of ``s^T J^T Delta_f``, and every term carries ``s``).
       ``Psi_se`` bounds the second-order (velocity-squared) part, which the linearisation
       does not see; the controller's ``Psi_se`` is set equal to ``Psi_s``.

    Each bound is multiplied by ``margin`` to cover unsampled points. (An earlier version
    used ``Psi_e = ||Le||^2 I`` and ``Psi_J = ||Le|| ||Ls|| I``, which does not follow
    from (37) and inflated ``Pm`` by the factor ``||Le|| / ||Ls||``.) ``kappa`` is chosen
    by :func:`controllers.design_motion_force_gains` (smallest ``||K Lam + Pm||_2``);
    ``Q = q I`` sets the required decay and hence the size of ``K``.

    ``pm_weight`` (default 0.5): the weight of ``Lam^T Pm + Pm Lam`` in (39). With
    ``tau_a = Pm em`` of (38) and ``V`` containing ``1/2 em^T Pm em`` the Pm terms halve
    (derivation in :func:`controllers.design_motion_force_gains`); 1 solves (39) as printed,
    whose gains then do not satisfy the derived inequality.
    """
    from fuzzycosim.controllers import design_motion_force_gains
    from fuzzycosim.fmus.cooperative_robots.dynamics import CoopParams, state_of

    p = CoopParams()
    lam = float(spec.get("Lam", 5.0))
    rho = float(spec.get("rho", 1.0))
    q = float(spec.get("Q", 10.0))
    n = int(spec.get("n_samples", 24))
    margin = float(spec.get("margin", 1.1))
    Lam = lam * np.eye(3)

    pm_weight = float(spec.get("pm_weight", 0.5))

    def ideal(x, xdot, va, aa):  # noqa: ANN001, ANN202
        cfg = state_of(x, xdot, p)
        jdot_va = 0.25 * (state_of(x, xdot + va, p).Jdot_q1d - state_of(x, xdot - va, p).Jdot_q1d)
        return cfg.J, cfg.M @ (cfg.J @ aa + jdot_va) + cfg.C @ (cfg.J @ va) + cfg.gv

    def delta(x, xdot, xd, xd_dot, xd_ddot):  # noqa: ANN001, ANN202
        J, f = ideal(x, xdot, xd_dot + Lam @ (xd - x), xd_ddot + Lam @ (xd_dot - xdot))
        _, fd = ideal(xd, xd_dot, xd_dot, xd_ddot)
        return J.T @ (f - fd)

    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    qd = np.stack([1 + 0.25 * np.cos(t), 1 + 0.25 * np.sin(t), 0.25 + 0 * t], axis=1)
    qd1 = np.stack([-0.25 * np.sin(t), 0.25 * np.cos(t), 0 * t], axis=1)
    qd2 = np.stack([-0.25 * np.cos(t), -0.25 * np.sin(t), 0 * t], axis=1)
    jac = sample_mismatch_jacobians(delta, Lam, np.stack([qd, qd1, qd2], axis=1))
    ne = max(float(np.linalg.norm(L[:, :3], 2)) for L in jac)
    ns = max(float(np.linalg.norm(L[:, 3:], 2)) for L in jac)
    Psi_e = np.zeros((3, 3))  # step 4 of the docstring
    Psi_s = (margin * ns) * np.eye(3)  # step 2
    Psi_J = (margin * ne ** 2) * np.eye(3)  # step 3
    des = design_motion_force_gains(Lam, rho, q * np.eye(6), Psi_e, Psi_s, Psi_J, pm_weight=pm_weight)
    params = {}
    for name, mat in (("K", des.K), ("Pm", des.Pm), ("Lam", Lam)):
        params.update({f"{name}[{i + 1},{j + 1}]": float(mat[i, j]) for i in range(3) for j in range(3)})
    params.update({f"Psi_se[{i + 1},{j + 1}]": float(Psi_s[i, j]) for i in range(3) for j in range(3)})
    return {"parameters": params,
            "report": {"recipe": "coop_motion_force", **des.to_dict(), "Psi_e": Psi_e.tolist(),
                       "Psi_s": Psi_s.tolist(), "Psi_J": Psi_J.tolist(), "Q": (q * np.eye(6)).tolist(),
                       "rho": rho, "Lam": Lam.tolist(), "pm_weight": pm_weight,
                       "max_norm_Le": ne, "max_norm_Ls": ns}}


def theorem3_wa_bound(
    plant_params: dict[str, float] | None = None,
    *,
    amplitude: float = 1.0,
    omega: float = 1.0,
    n_samples: int = 400,
    times: np.ndarray | None = None,
    q_dot: np.ndarray | None = None,
    centers: tuple[float, ...] = (-1.0, 0.0, 1.0),
    sigma: float = 0.5,
) -> dict[str, Any]:
    """The bound ``sup_t |wa_i(t)|`` that seed 000 Theorem 3 asks ``eta`` to cover.

    In the proof of Theorem 3 the sign term must dominate ``wa = W_uf - w``: the
    best-approximation error of the TS FFA plus the disturbance. For the arm
    ``M q'' + C q' + g + F(q') = tau`` the feed-forward term is
    ``u_f(t) = M(qd) qd'' + C(qd, qd') qd' + g(qd)`` and the friction is the disturbance,
    ``w = -F(q')``, so ``wa_i = u_f,i - [Yd Theta* chi_bar]_i + F_i(q')``. ``Theta*`` is
    the minimax fit (the ``argmin_Theta sup |u_f - Yd Theta chi_bar|`` of seed 000 (8)),
    per joint a linear programme over the sampled reference; ``Yd`` is the 3-rule diagonal
    rule base over ``qd`` (``TSFFAController``), ``chi_bar = [1; qd; qd'; qd'']``.

    The adapted ``Yd Theta~ chi_bar`` (the parameter error) is not part of ``wa``: the proof
    handles it through ``V``'s ``tr(Theta~^T Theta~)/(2 gamma)``; a residual measured along a
    run (everything left to the robust terms) includes it and is far larger.

    Parameters
    ----------
    plant_params : dict, optional
        ``p1`` .. ``p5``, ``g``, ``Fv[i]``, ``Fc[i]``, ``Fs[i]``, ``vs`` (defaults of ``ArmParams``).
    amplitude, omega : float
        Reference ``qd = A [sin(w t), cos(w t)]``.
    n_samples : int
        Points over one period (when ``times`` is not given).
    times : ndarray, shape (N,), optional
        Sample times instead (e.g. those of a run whose velocities are ``q_dot``).
    q_dot : ndarray, shape (N, 2), optional
        The actual joint velocities at the sample times (friction at the actual ``q'``);
        default ``qd'``.
    centers, sigma : tuple of float, float
        The rule base's Gaussian sets (as the FMU's defaults).

    Returns
    -------
    dict
        ``sup_wa`` (2,), ``sup_w_uf`` (2,) (the approximation error alone), ``sup_friction``
        (2,), ``theta_star`` (6, 7) and the sample times ``t`` (N,).
    """
    from scipy.optimize import linprog

    from fuzzycosim.controllers import DiagonalRuleBase, GaussianPartition
    from fuzzycosim.fmus.two_link_arm.dynamics import friction

    pp = plant_params or {}
    d = ArmParams()
    a = ArmParams(p=np.array([float(pp.get(f"p{i + 1}", d.p[i])) for i in range(5)]), g=float(pp.get("g", d.g)),
                  Fv=np.array([float(pp.get(f"Fv[{i + 1}]", d.Fv[i])) for i in range(2)]),
                  Fc=np.array([float(pp.get(f"Fc[{i + 1}]", d.Fc[i])) for i in range(2)]),
                  Fs=np.array([float(pp.get(f"Fs[{i + 1}]", d.Fs[i])) for i in range(2)]),
                  vs=float(pp.get("vs", d.vs)))
    rb = DiagonalRuleBase([GaussianPartition(tuple(centers), sigma) for _ in range(2)])
    if times is None:
        t = np.linspace(0.0, 2 * np.pi / omega, n_samples, endpoint=False)
    else:
        t = np.asarray(times, dtype=float)
    qd = amplitude * np.stack([np.sin(omega * t), np.cos(omega * t)], axis=1)
    qd1 = amplitude * omega * np.stack([np.cos(omega * t), -np.sin(omega * t)], axis=1)
    qd2 = -omega * omega * qd
    uf = np.array([mass_matrix(x, a) @ acc + coriolis(x, v, a) @ v + gravity(x, a)
                   for x, v, acc in zip(qd, qd1, qd2, strict=True)])
    phi = np.array([np.kron(rb.basis(x), np.concatenate([[1.0], x, v, acc]))
                    for x, v, acc in zip(qd, qd1, qd2, strict=True)])  # (N, r * 7)
    n_par = phi.shape[1]
    theta = np.empty((2, n_par))
    for i in range(2):  # min z s.t. |uf_i - phi theta| <= z
        c = np.zeros(n_par + 1)
        c[-1] = 1.0
        ones = np.ones((len(t), 1))
        a_ub = np.vstack([np.hstack([-phi, -ones]), np.hstack([phi, -ones])])
        b_ub = np.concatenate([-uf[:, i], uf[:, i]])
        res = linprog(c, A_ub=a_ub, b_ub=b_ub, bounds=[(None, None)] * n_par + [(0, None)], method="highs")
        if not res.success:
            raise DesignError(f"Theorem 3 bound: minimax fit of joint {i + 1} failed ({res.message})")
        theta[i] = res.x[:-1]
    w_uf = uf - phi @ theta.T
    qdot = qd1 if q_dot is None else np.asarray(q_dot, dtype=float)
    fr = np.array([friction(v, a) for v in qdot])
    wa = w_uf + fr
    r = rb.n_rules
    return {"sup_wa": np.abs(wa).max(axis=0), "sup_w_uf": np.abs(w_uf).max(axis=0),
            "sup_friction": np.abs(fr).max(axis=0), "theta_star": theta.reshape(2 * r, -1), "t": t}


RECIPES: dict[str, Callable[[dict[str, Any], dict[str, float]], dict[str, Any]]] = {
    "pendulum_hinf": pendulum_hinf,
    "arm_hinf": arm_hinf,
    "coop_motion_force": coop_motion_force,
}


def design_path(system_name: str, build_dir: Path | None = None) -> Path:
    """Where the design of a system is stored."""
    folder = Path(build_dir) if build_dir is not None else Path.cwd() / "build"
    return folder / "design" / f"{safe_name(system_name)}.json"  # the name comes from a system file


def _digest(spec: dict[str, Any], plant: dict[str, float]) -> str:
    blob = json.dumps({"spec": spec, "plant": plant}, sort_keys=True, default=str)
    src = Path(__file__).read_bytes()
    return hashlib.sha256(blob.encode() + src).hexdigest()


def design_system(
    system_name: str,
    design: dict[str, Any],
    plant_params: dict[str, float],
    build_dir: Path | None = None,
    force: bool = False,
) -> dict[str, Any]:
    """Run (or reuse) the design of a system and store it; return the stored record.

    Raises
    ------
    KeyError
        Unknown recipe (the CLI turns it into a one-line message).
    controllers.DesignError
        The LMI is infeasible.
    """
    recipe = str(design["recipe"])
    if recipe not in RECIPES:
        raise KeyError(f"unknown design recipe {recipe!r}; known: {sorted(RECIPES)}")
    spec = {k: v for k, v in design.items() if k not in ("recipe", "component", "plant")}
    digest = _digest(spec | {"recipe": recipe}, plant_params)
    path = design_path(system_name, build_dir)
    if not force and path.exists():
        try:
            stored = json.loads(read_limited(path, 64 << 20, error=ValueError))
        except ValueError:  # unreadable, not a regular file or not JSON: designed again
            stored = {}
        if isinstance(stored, dict) and stored.get("digest") == digest:
            return stored
    t0 = time.perf_counter()
    progress = logging.getLogger("fuzzycosim.progress")
    progress.info("%s: designing the gains of %s (%s, once per design)", system_name, design["component"], recipe)
    result = RECIPES[recipe](spec, plant_params)
    progress.info("%s: gains designed in %.1f s", system_name, time.perf_counter() - t0)
    record = {
        "system": system_name,
        "component": design["component"],
        "digest": digest,
        "parameters": result["parameters"],
        "report": result["report"],
    }
    path.parent.parent.mkdir(parents=True, exist_ok=True)  # the build folder (a link the user chose is fine)
    make_folder(path.parent, "design folder")
    write_atomic(path, json.dumps(record, indent=2) + "\n")  # a link planted there is replaced, not followed
    logger.info("design of %s written to %s", system_name, path)
    return record


def load_design(system_name: str, build_dir: Path | None = None) -> dict[str, Any] | None:
    """The stored design record of a system, or None."""
    path = design_path(system_name, build_dir)
    return json.loads(path.read_text()) if path.exists() else None
