"""Property-based tests: random valid models (2 to 6 mounts, 0 to 2 struts, random
orientations and curves; the strategies are in conftest.py) and loads, written as TOML and
read back.  Whatever the solver calls converged must pass the independent checks of
``equilibrium`` (balance, curves, compatibility); a case that does not converge must say so
clearly; newton and range-iteration agree where both converge.

Each property runs its examples inside one test and then checks the run as a whole: enough
cases were actually solved (a generator or an analysis that refuses every model cannot pass)
and the share that converged is above a floor.  The counts are in FUZZ_COUNTS, printed in the
terminal summary."""

from __future__ import annotations

import math
import os
from collections import Counter

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import analyse
from pms_analytic.model.model import ModelError
from pms_analytic.model.reader import parse_model
from pms_analytic.model.units import deg, mm

from .conftest import FUZZ_COUNTS, models
from .equilibrium import CHECK_TOL, assert_verified, static_imbalance

#: examples per property; PMS_FUZZ_EXAMPLES raises it for a long run
EXAMPLES = int(os.environ.get("PMS_FUZZ_EXAMPLES", "60"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
CASES_PER_MODEL = 3  #: load cases of every generated model (conftest.models)

#: Floor of the convergence rate, converged / cases run, per property.  Measured (newton,
#: the default method): 1067 of 1074 (99.3 %) and 1080 of 1098 (98.4 %) in a 400-example
#: run of the two properties; 94.7 % to 100 % in sixteen 60-example runs (142 of 150 the
#: lowest, 97.2 % the next).  The examples of a run change with the modules loaded and
#: their source (hypothesis draws constants from the project's code), and failures come in
#: families: hypothesis draws neighbours of a model, and one model with a limit point on
#: its load path (paper kinematics: the tangent stiffness turns singular at 0.3-0.9 of the
#: load, where the exact kinematics solve it) can take 5 % of a 60-example run.  Those are
#: reported as not converged, clearly.  90 % leaves room for such a family and fails an
#: analysis that gives up on more than one case in ten.
MIN_CONVERGED = 0.90
#: Floor of the cases actually solved, as a share of the cases drawn (models x 3): the rest
#: are models refused clearly (a mechanism; before the static step carried the weight on
#: the curves, also a static deflection beyond the linear range).  Measured: 89.5 % and
#: 91.5 % in a 400-example run with both refusals, 87 % to 100 % in 60-example runs since.
MIN_SOLVED = 2 / 3


def _run(text: str, counts: Counter, **options):
    model = parse_model(text, "fuzz.toml")
    try:
        return model, analyse(model, **options)
    except ModelError as exc:  # a mechanism (no mount resists a direction)
        msg = str(exc)
        assert msg.startswith("fuzz.toml: ") and "\n" not in msg
        assert "mechanism" in msg, msg
        counts["model refused clearly: mechanism"] += 1
        return model, None


def _tally(model, res, counts: Counter):
    if res.static.converged:  # the weight on the curves: an equilibrium too
        err = static_imbalance(model, res)
        assert err < CHECK_TOL, f"the static step converged but is unbalanced by {err:.3g} N or N m"
    else:
        counts["static step not converged"] += 1
        assert any(w.startswith("NOT CONVERGED: the static step") for w in res.static.warnings)
    for c in res.cases:
        counts["cases run"] += 1
        if c.converged:
            counts["converged"] += 1
            assert_verified(model, res, c)
        else:
            counts["failed clearly"] += 1
            assert c.message and (math.isfinite(c.max_residual) or "NaN" in c.message)
            assert any(w.startswith("NOT CONVERGED") for w in c.warnings)


def _check_the_run(counts: Counter, key: str):
    drawn = CASES_PER_MODEL * counts["models drawn"]
    assert counts["models drawn"] >= EXAMPLES, counts
    assert counts[key] >= MIN_SOLVED * drawn, f"only {counts[key]} of {drawn} cases were solved: {counts}"
    assert counts["converged"] >= MIN_CONVERGED * counts[key], (
        f"{counts['converged']} of {counts[key]} cases converged, below the floor of {MIN_CONVERGED:.0%}: {counts}")


def test_converged_answers_balance():
    counts: Counter = Counter()

    @FUZZ
    @given(models(), st.sampled_from(["paper", "exact"]), st.sampled_from(["generic", "simplified"]))
    def check(text, kinematics, strut):
        counts["models drawn"] += 1
        model, res = _run(text, counts, kinematics=kinematics, strut=strut)
        if res is not None:
            _tally(model, res, counts)

    try:
        check()
    finally:
        FUZZ_COUNTS.update({f"balance: {k}": v for k, v in counts.items()})
    _check_the_run(counts, "cases run")


def _agreement_bound(a, b, name: str) -> tuple[float, float]:
    """How far two answers of case ``name`` (systems ``a`` and ``b``) that each balance to
    RESIDUAL_TOL can lie apart, to first order: |dx| <= |K^-1| |dr| <= 2 sqrt(n) RESIDUAL_TOL /
    s_min(K) (2-norm, m and rad), K the tangent stiffness at either answer; and the
    deflections (e = e0 + B x in the paper kinematics), |de| <= |B| |dx|.  A soft system
    (s_min of some 10 N m/rad) allows more than METHODS_AGREE_* (measured in a 400-example
    run: 1.5e-6 deg apart, with residuals 4e-7 and 1e-9 and s_min = 11.4 N m/rad)."""
    s_min = min(np.linalg.svd(s.tangent_stiffness(name), compute_uv=False)[-1] for s in (a, b))
    dx = 2.0 * np.sqrt(a.assembly.n) * tol.RESIDUAL_TOL / s_min
    return dx, np.linalg.norm(a.assembly.B, 2) * dx


def _apart(u, v) -> float:
    return float(np.abs(np.subtract(u, v)).max())


def _compare(a, b, ca, cb, counts: Counter):
    """Newton's answer ``ca`` (system ``a``) against range iteration's ``cb`` (``b``)."""
    counts["cases run"] += 1
    counts["converged"] += ca.converged
    if not ca.converged:
        return
    if not cb.converged:
        counts["range-iteration failed where newton converged"] += 1
        return
    counts["both converged"] += 1
    # to the methods' requirement, or as far apart as the residual tolerance lets two
    # answers be in a soft system
    dx, de = _agreement_bound(a, b, ca.name)
    apart = [(_apart(ca.cg_translation_mm, cb.cg_translation_mm), max(tol.METHODS_AGREE_MM, mm(dx)), "CG mm"),
             (_apart(ca.cg_rotation_deg, cb.cg_rotation_deg), max(tol.METHODS_AGREE_DEG, deg(dx)), "CG deg")]
    for ma, mb in zip(ca.mounts, cb.mounts):
        apart += [(_apart(ma.deflection_mm, mb.deflection_mm), max(tol.METHODS_AGREE_MM, mm(de)), ma.name + " mm"),
                  (_apart(ma.rotation_deg, mb.rotation_deg), max(tol.METHODS_AGREE_DEG, deg(de)), ma.name + " deg")]
    off = [(what, d, limit) for d, limit, what in apart if not d <= limit]
    if not off:
        counts["agreed"] += 1
        return
    # two different roots: eq 29 need not have one root where a body turns beyond the small
    # angles or the equilibrium is unstable (e.g. two unstable roots 60 mm apart, turning the
    # powertrain 17 and 23 deg), and the result must say so; two clean answers must agree
    flagged = [c.unstable or c.small_angle_exceeded for c in (ca, cb)]
    assert any(flagged), f"{ca.name}: newton and range-iteration differ, unflagged: {off[:3]}"
    counts["different roots, flagged"] += 1


def test_newton_and_range_iteration_agree_where_both_converge():
    counts: Counter = Counter()

    @FUZZ
    @given(models())
    def check(text):
        counts["models drawn"] += 1
        model, a = _run(text, counts)
        if a is None:
            return
        _, b = _run(text, counts, method="range-iteration")
        for ca, cb in zip(a.cases, b.cases):
            _compare(a, b, ca, cb, counts)

    try:
        check()
    finally:
        FUZZ_COUNTS.update({f"methods: {k}": v for k, v in counts.items()})
    _check_the_run(counts, "cases run")
    # range iteration is the paper's procedure, without globalisation: it may fail where
    # newton converges (it reports it), but it must not fail everywhere.  Measured: on
    # 1080 of the 1080 cases where newton converged in 400 examples, 141 of 142 in 60.
    assert counts["both converged"] >= MIN_CONVERGED * counts["converged"], counts
    # and where both converge they find the same equilibrium, but for a few flagged ones
    # (measured: 1080 of 1080 in 400 examples; 1353 of 1354 in eight 60-example runs)
    assert counts["agreed"] >= MIN_CONVERGED * counts["both converged"], counts
