"""Tables of the papers computed from the implemented rule bases (``fuzzycosim table``)."""

from __future__ import annotations

from fuzzycosim.controllers import AdaptiveFuzzyController, TSFFAController
from fuzzycosim.fmus.arm_fb_controller.model import ArmFBControllerSlave
from fuzzycosim.fmus.arm_ffb_controller.model import ArmFFBControllerSlave
from fuzzycosim.fmus.common.adaptive_fuzzy_slave import AdaptiveFuzzySlave
from fuzzycosim.fmus.fb_controller.model import FBControllerSlave
from fuzzycosim.fmus.ffb_controller.model import FFBControllerSlave
from fuzzycosim.fmus.tsffa_controller.model import TSFFAControllerSlave

__all__ = ["TABLES", "seed001_rows", "format_table"]


def _row(label: str, cls: type[AdaptiveFuzzySlave]) -> dict[str, object]:
    slave = cls(instance_name="table", resources=None)
    rb = slave._rule_base()
    ctrl = AdaptiveFuzzyController(slave._config(), rb)
    base = [("xd", ""), ("xd", "'")] if cls.MODE == "ffb" else [("x", ""), ("x", "'")]
    kinds = base[:1] if cls.PREMISES == "position" else base
    premises = [f"{k}{j + 1 if cls.M > 1 else ''}{d}" for k, d in kinds for j in range(cls.M)]
    m, r = cls.M, rb.n_rules
    return {
        "controller": label,
        "premise variables": ", ".join(premises) + f" ({len(premises)})",
        "sets per premise": " x ".join(str(p.size) for p in rb.partitions),
        "rule structure": "diagonal" if cls.RULES == "diagonal" else "product",
        "rules": r,
        "tuning parameters": ctrl.n_parameters,
        "breakdown": f"theta_f {m}x{r} = {m * r}, Theta_g {r}x{m}x{m} = {r * m * m}",
    }


def seed001_rows() -> list[dict[str, object]]:
    """Seed 001 Table I (FFB against FB) for both examples, from the FMUs' rule bases."""
    return [
        _row("Example 1 (pendulum), FFB", FFBControllerSlave),
        _row("Example 1 (pendulum), FB", FBControllerSlave),
        _row("Example 2 (two-link arm), FFB", ArmFFBControllerSlave),
        _row("Example 2 (two-link arm), FB", ArmFBControllerSlave),
        _tsffa_row(),
    ]


def _tsffa_row() -> dict[str, object]:
    slave = TSFFAControllerSlave(instance_name="table", resources=None)
    ctrl: TSFFAController = slave._make()
    m, g1 = slave.M, 3 * slave.M + 1
    r = ctrl.n_parameters // (m * g1)
    return {
        "controller": "Two-link arm, TS FFA (seed 000)",
        "premise variables": "xd1, xd2 (2)",
        "sets per premise": "3 x 3",
        "rule structure": "diagonal",
        "rules": r,
        "tuning parameters": ctrl.n_parameters,
        "breakdown": f"Theta {m * r}x{g1} (chi_bar = [1; qd; qd'; qd''])",
    }


def format_table(rows: list[dict[str, object]]) -> str:
    """Plain-text table with one row per controller."""
    keys = list(rows[0])
    widths = {k: max(len(k), *(len(str(r[k])) for r in rows)) for k in keys}
    line = " | ".join(k.ljust(widths[k]) for k in keys)
    sep = "-+-".join("-" * widths[k] for k in keys)
    body = [" | ".join(str(r[k]).ljust(widths[k]) for k in keys) for r in rows]
    return "\n".join([line, sep, *body])


def seed000_rows() -> list[dict[str, object]]:
    """Seed 000 Table 1: Mamdani SFA, Mamdani FFA and TS FFA for the cooperative robots.

    Computed from rule-base definitions: two fuzzy sets per premise variable, product
    rules, m = 9 outputs (the generalised forces of q); Mamdani consequents are one
    singleton per output and rule, TS consequents ``Theta_l chi`` with ``chi`` of 10
    entries. The TS FFA row is the implemented controller (``MotionForceController``).
    """
    from fuzzycosim.controllers import GaussianPartition, MotionForceConfig, MotionForceController, ProductRuleBase

    two = GaussianPartition((0.0, 1.0), 1.0)
    m = 9
    rows = []
    for label, term, premises in (
        ("Mamdani SFA", "f", ["q1 (3)", "q1' (3)", "q1d (3)", "q1d' (3)", "q1d'' (3)"]),
        ("Mamdani FFA", "fd", ["q1d (3)", "q1d' (3)", "q1d'' (3)"]),
    ):
        n_prem = 3 * len(premises)
        rb = ProductRuleBase([two] * n_prem)
        rows.append({"approximator": label, "term": term, "premise variables": f"{', '.join(premises)} = {n_prem}",
                     "rules": rb.n_rules, "tuning parameters": rb.n_rules * m,
                     "approximation error": "assumed bounded" if label.endswith("SFA") else "always bounded"})
    import numpy as np

    ctrl = MotionForceController(MotionForceConfig(Lam=np.eye(3), K=np.eye(3), Pm=np.eye(3), Psi_se=np.eye(3)))
    rows.append({"approximator": "TS FFA", "term": "fd", "premise variables": "q1d (3) = 3",
                 "rules": ctrl.n_rules, "tuning parameters": ctrl.n_parameters,
                 "approximation error": "always bounded"})
    return rows


TABLES = {
    "seed001": ("Seed 001 Table I: structures of the FFB and FB controllers", seed001_rows),
    "seed000": ("Seed 000 Table 1: fuzzy approximators for the cooperative robots (9 outputs)", seed000_rows),
}
