"""Bryson's rule: a hand-computed case, Model 1 recovered, detectability and bad input."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from kdmr_core.bryson import BrysonLimits, bryson_weights, check_detectable, design_bryson
from kdmr_core.errors import ParameterError
from kdmr_core.lqr import design_axis, design_lqr
from kdmr_core.plant import Plant, linear_model
from kdmr_core.presets import MODEL1_Q, MODEL1_R


def test_hand_computed_weights() -> None:
    """v 0.5 m/s -> 1/0.25 = 4; phi 0.1 rad -> 100; phi_dot unlimited -> 0;
    f 200 N -> 1/40000 = 2.5e-5; tau 50 N m -> 1/2500 = 4e-4."""
    Q, R = bryson_weights(BrysonLimits(0.5, 0.1, None, 200.0, 50.0))
    np.testing.assert_allclose(Q, np.diag([4.0, 100.0, 0.0]), rtol=1e-15)
    np.testing.assert_allclose(R, np.diag([2.5e-5, 4e-4]), rtol=1e-15)
    assert not Q.flags.writeable and not R.flags.writeable


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_model1_is_brysons_rule_of_its_limits(plant: Plant, axis: str) -> None:
    """Eq. (22) read as Bryson's rule: |v error| 1 m/s, |f| 1/sqrt(3e-5) = 182.6 N, |tau| 0.1 N m,
    the pendulum unlimited; the design is Model 1's."""
    limits = BrysonLimits(1.0, None, None, 1.0 / np.sqrt(3e-5), 0.1)
    got = design_bryson(plant, axis, limits)
    ref = design_axis(plant, axis, MODEL1_Q, MODEL1_R)
    np.testing.assert_allclose(got.K, ref.K, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_unlimited_velocity_is_refused_naming_the_field(plant: Plant, axis: str) -> None:
    """The cart velocity's mode lambda = 0 shows only in v: without its limit (Q, A) is not
    detectable, whatever the pendulum's limits."""
    for phi, phi_dot in ((None, None), (0.1, None), (None, 1.0), (0.1, 1.0)):
        with pytest.raises(ParameterError) as err:
            design_bryson(plant, axis, BrysonLimits(None, phi, phi_dot, 100.0, 10.0))
        assert err.value.field == "v_error_max_mps"
        assert "not detectable" in err.value.rule and "0" in err.value.rule


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_detectability_check_agrees_with_the_lqr_modules_own(plant: Plant,
                                                             axis: str) -> None:
    """Every pattern of limited states, with limits from 1e-4 to 1e4: our check raises exactly
    when design_lqr's balanced PBH test refuses the same Q."""
    A, B = linear_model(plant, axis)
    for pattern in itertools.product([False, True], repeat=3):
        for size in (1e-4, 1.0, 1e4):
            limits = BrysonLimits(*[size if on else None for on in pattern], 100.0, 10.0)
            Q, R = bryson_weights(limits)
            try:
                design_lqr(A, B, Q, R)
                lqr_ok = True
            except ParameterError as exc:
                assert exc.field == "Q"
                lqr_ok = False
            try:
                check_detectable(limits, A)
                ours_ok = True
            except ParameterError:
                ours_ok = False
            assert ours_ok == lqr_ok == pattern[0], (pattern, size)


def test_undetectable_mode_that_needs_one_of_two_states_lists_both() -> None:
    """A 3-state A whose unstable mode +1 has eigenvector (0, 2, 1), seen by phi and phi_dot only:
    with v limited (its mode 0 is e1) the error names phi_max_rad and lists both fixes."""
    A = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
    A[2, 1] = 1.0  # mode +1 with eigenvector (0, 2, 1): seen by phi and phi_dot
    with pytest.raises(ParameterError) as err:
        check_detectable(BrysonLimits(1.0, None, None, 1.0, 1.0), A)
    assert err.value.field == "phi_max_rad"
    assert "phi_max_rad, phi_dot_max_radps" in err.value.rule


@pytest.mark.parametrize(("field", "value"), [
    ("v_error_max_mps", 0.0), ("phi_max_rad", -0.1), ("phi_dot_max_radps", float("nan")),
    ("f_max_n", float("inf")), ("tau_max_nm", 0.0), ("f_max_n", None), ("tau_max_nm", None),
    ("phi_max_rad", True), ("f_max_n", "100"),
])
def test_bad_limits_name_the_field(field: str, value: object) -> None:
    kwargs: dict[str, object] = {"v_error_max_mps": 1.0, "phi_max_rad": None,
                                 "phi_dot_max_radps": None, "f_max_n": 100.0,
                                 "tau_max_nm": 10.0}
    kwargs[field] = value
    with pytest.raises(ParameterError) as err:
        BrysonLimits(**kwargs)  # type: ignore[arg-type]
    assert err.value.field == field
