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
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from fuzzycosim.controllers import design_hinf_gain, estimate_mismatch_bound, sample_mismatch_jacobians
from fuzzycosim.fmus.inverted_pendulum.dynamics import PendulumParams, f_and_g
from fuzzycosim.fmus.two_link_arm.dynamics import ArmParams, coriolis, gravity, mass_matrix
from fuzzycosim.orchestrator.structure import safe_name

__all__ = ["RECIPES", "design_system", "design_path", "load_design", "pendulum_hinf"]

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

    Sampling. Along one period of the reference ``q1d = [1 + 0.25 cos t, 1 + 0.25 sin t,
    0.25]`` (``n_samples`` points) the reduced-coordinate mismatch ``J^T Delta_f = Mbar(q1)
    (q1d'' + Lam em') + Cbar(q1, q1') q1' + gbar(q1) - [Mbar(q1d) q1d'' + Cbar(q1d, q1d') q1d'
    + gbar(q1d)]`` (``Mbar = J^T M J``, ``Cbar q1' = J^T(M Jdot q1' + C J q1')``,
    ``gbar = J^T g``) is linearised in ``eo = [em; s]`` by central differences:
    ``J^T Delta_f = Le em + Ls s + O(||eo||^2)``.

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

    def reduced(x, xdot, acc):  # noqa: ANN001, ANN202
        cfg = state_of(x, xdot, p)
        J = cfg.J
        return J.T @ (cfg.M @ (J @ acc + cfg.Jdot_q1d) + cfg.C @ (J @ xdot) + cfg.gv)

    def delta(x, xdot, xd, xd_dot, xd_ddot):  # noqa: ANN001, ANN202
        return reduced(x, xdot, xd_ddot + Lam @ (xd_dot - xdot)) - reduced(xd, xd_dot, xd_ddot)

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
    des = design_motion_force_gains(Lam, rho, q * np.eye(6), Psi_e, Psi_s, Psi_J)
    params = {}
    for name, mat in (("K", des.K), ("Pm", des.Pm), ("Lam", Lam)):
        params.update({f"{name}[{i + 1},{j + 1}]": float(mat[i, j]) for i in range(3) for j in range(3)})
    params.update({f"Psi_se[{i + 1},{j + 1}]": float(Psi_s[i, j]) for i in range(3) for j in range(3)})
    return {"parameters": params,
            "report": {"recipe": "coop_motion_force", **des.to_dict(), "Psi_e": Psi_e.tolist(),
                       "Psi_s": Psi_s.tolist(), "Psi_J": Psi_J.tolist(), "Q": (q * np.eye(6)).tolist(),
                       "rho": rho, "Lam": Lam.tolist()}}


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
        stored = json.loads(path.read_text())
        if stored.get("digest") == digest:
            return stored
    result = RECIPES[recipe](spec, plant_params)
    record = {
        "system": system_name,
        "component": design["component"],
        "digest": digest,
        "parameters": result["parameters"],
        "report": result["report"],
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=2) + "\n")
    logger.info("design of %s written to %s", system_name, path)
    return record


def load_design(system_name: str, build_dir: Path | None = None) -> dict[str, Any] | None:
    """The stored design record of a system, or None."""
    path = design_path(system_name, build_dir)
    return json.loads(path.read_text()) if path.exists() else None
