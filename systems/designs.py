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

from controllers import design_hinf_gain, estimate_mismatch_bound, sample_mismatch_jacobians
from fmus.inverted_pendulum.dynamics import PendulumParams, f_and_g

__all__ = ["RECIPES", "design_system", "design_path", "load_design", "pendulum_hinf"]

logger = logging.getLogger(__name__)

ROOT = Path(__file__).resolve().parent.parent


def pendulum_hinf(spec: dict[str, Any], plant_params: dict[str, float]) -> dict[str, Any]:
    """H-infinity gain of the seed 001 pendulum controllers (LMI of ``controllers.lmi``).

    The mismatch bound ``Psi_e`` is estimated by sampling the nominal plant along the
    desired trajectory: for each of ``n_samples`` points ``(xd, xd', xd'')`` of
    ``xd = A sin t`` over one period, the Jacobian of
    ``Delta = M(x)(xd'' + Lam e') - F(x) - [M(xd) xd'' - F(xd)]`` (M form,
    ``M = 1/g(x)``, ``F = -f(x)/g(x)``) with respect to ``eo = [e; s]`` is taken by
    finite differences, and ``Psi_e`` is the smallest-trace bound over the samples.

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
        return 1.0 / g, -f / g  # M, F with M x'' = F + u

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


RECIPES: dict[str, Callable[[dict[str, Any], dict[str, float]], dict[str, Any]]] = {
    "pendulum_hinf": pendulum_hinf,
}


def design_path(system_name: str, build_dir: Path | None = None) -> Path:
    """Where the design of a system is stored."""
    return (build_dir or ROOT / "build") / "design" / f"{system_name}.json"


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
