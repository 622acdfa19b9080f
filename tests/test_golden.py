"""Golden metrics of every built-in scenario: tight bounds around the measured figures.

Each run is deterministic (seeded noise, seeded operator), so a regression of the method
(a tangent estimator that lags, a rule that leaves force across the path, a wrong sign, a
slower or stalled run) moves these figures by far more than the bounds allow. Figures
measured with the default scenario files (dt 1 ms, stop on completion), target 10 N:

======================  ===========  ==========  ===========  ========  ======  =========
scenario                mode         normal      tangent err  duration  peak    completed
                                     ratio       ratio        [s]       [N]
======================  ===========  ==========  ===========  ========  ======  =========
hinge-panel             auto         0.00123     0.000412     7.618     10.00   yes
hinge-panel-vertical    auto         0.00302     0.00209      4.613     10.04   yes
hinge-panel-tilted      model-based  1.662       0.0551       8.141     25.27   yes
sliding-mast            auto         0.000372    0.000233     6.612     10.00   yes
coilable-mast           auto         0.00403     0.000641     8.936     10.01   yes
spline-track            auto         0.0240      0.000872     12.024    10.00   yes
hinge-then-slide        auto         0.0932      0.0181       7.762     10.00   yes
hinge-then-slide        hybrid       0.1056      0.0426       8.274     11.51   yes
hinge-panel             manual       0.1204      0.0535       13.078    12.44   yes
hinge-panel-tilted      auto         0.00124     0.000416     7.618     10.00   yes
======================  ===========  ==========  ===========  ========  ======  =========

(normal ratio = RMS force across the true path / |Fd|; tangent error ratio = RMS of
(F.T* - |Fd|) / |Fd|, both over the working window; manual is the assisted operator model.)
On the tilted hinge the model-based baseline leaves about 1300 times the cross-path force
of the predictive-force method: the method's point.

Bounds: the ratios at most twice the figure, with a floor of 0.001 (0.01 N at 10 N: the
noise-free runs are not required to reproduce figures that small to within 2x); the
completion time within +-15 %; the peak force at most 2 N above the figure and at least
90 % of |Fd| (the force is applied at all). About 15 s of wall time for the whole file.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import pytest

from predforce.scenario import builtin_scenario_names, load_scenario
from predforce.simulation import RunResult, simulate

RATIO_FACTOR = 2.0
RATIO_FLOOR = 1e-3
DURATION_TOLERANCE = 0.15
PEAK_MARGIN_N = 2.0
MIN_PEAK_RATIO = 0.9
BASELINE_FACTOR = 100.0


class Golden(NamedTuple):
    normal_force_ratio: float
    tangent_force_error_ratio: float
    duration_s: float
    peak_force_n: float


GOLDEN: dict[tuple[str, str | None], Golden] = {
    # (scenario, mode override or None for the scenario's own mode)
    ("hinge-panel", None): Golden(0.001228, 0.000412, 7.618, 9.999),
    ("hinge-panel-vertical", None): Golden(0.003021, 0.002089, 4.613, 10.035),
    ("hinge-panel-tilted", None): Golden(1.6625, 0.05511, 8.141, 25.273),
    ("sliding-mast", None): Golden(0.000372, 0.000233, 6.612, 10.004),
    ("coilable-mast", None): Golden(0.004032, 0.000641, 8.936, 10.009),
    ("spline-track", None): Golden(0.02404, 0.000872, 12.024, 10.005),
    ("hinge-then-slide", None): Golden(0.09320, 0.01809, 7.762, 10.003),
    ("hinge-then-slide", "hybrid"): Golden(0.10563, 0.04257, 8.274, 11.506),
    ("hinge-panel", "manual"): Golden(0.12043, 0.05351, 13.078, 12.440),
    ("hinge-panel-tilted", "auto"): Golden(0.001238, 0.000416, 7.618, 9.999),
}
OWN_MODES = {
    "hinge-panel": "auto",
    "hinge-panel-vertical": "auto",
    "hinge-panel-tilted": "model-based",
    "sliding-mast": "auto",
    "coilable-mast": "auto",
    "spline-track": "auto",
    "hinge-then-slide": "auto",
}


@functools.cache
def _run(name: str, mode: str | None) -> RunResult:
    return simulate(load_scenario(name).with_overrides(mode=mode))


def _ratio_bound(figure: float) -> float:
    return max(RATIO_FACTOR * figure, RATIO_FLOOR)


def test_every_builtin_scenario_has_a_golden_run_in_its_own_mode() -> None:
    assert set(builtin_scenario_names()) == set(OWN_MODES)
    for name, mode in OWN_MODES.items():
        assert load_scenario(name).mode == mode
        assert (name, None) in GOLDEN


@pytest.mark.parametrize(
    ("name", "mode"), list(GOLDEN), ids=[f"{n}-{m or OWN_MODES[n]}" for n, m in GOLDEN]
)
def test_golden_metrics(name: str, mode: str | None) -> None:
    golden = GOLDEN[(name, mode)]
    result = _run(name, mode)
    m = result.metrics
    assert result.scenario.mode == (mode or OWN_MODES[name])
    assert not m["interrupted"], m["interrupt_reason"]
    assert m["completed"], m
    assert m["qp_failures"] == 0
    assert m["joint_limit_violations"] == 0
    assert m["normal_force_ratio"] <= _ratio_bound(golden.normal_force_ratio), m
    assert m["tangent_force_error_ratio"] <= _ratio_bound(golden.tangent_force_error_ratio), m
    assert m["duration_s"] == pytest.approx(golden.duration_s, rel=DURATION_TOLERANCE), m
    target_n = result.scenario.target_force_n
    assert MIN_PEAK_RATIO * target_n <= m["peak_force_n"] <= golden.peak_force_n + PEAK_MARGIN_N


def test_baseline_is_far_worse_than_auto_on_the_tilted_hinge() -> None:
    """The 3 deg model error pushes the model-based command across the true path; the
    predictive-force method measures the path instead."""
    baseline = _run("hinge-panel-tilted", None).metrics
    auto = _run("hinge-panel-tilted", "auto").metrics
    assert baseline["normal_force_ratio"] > BASELINE_FACTOR * auto["normal_force_ratio"]
    # and the baseline's figure is itself as measured (not only auto's being small)
    assert baseline["normal_force_ratio"] >= 0.5 * GOLDEN[("hinge-panel-tilted", None)][0]
