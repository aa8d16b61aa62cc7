"""The entry-indexed reward filter in information form (thesis §4.2.2, C_t's 1 at the robot's own
Q entry (s, a¹..aⁱ), b cut at a change of world state) against the dense filterpy filter of the
same model (eq 4.5-4.6 over every entry plus b), and against the covariance form it stands in
for: the same r̂, b̂ and posterior, in memory that grows with the pairs of pushes observed."""

from __future__ import annotations

import numpy as np
import pytest

from dense_filter import dense_entry_reference, entry_stream
from learning.learners.entry_filter import EntryFilter
from learning.learners.entry_info import EntryInfoFilter
from learning.learners.entry_info_arrays import new_entry_info


def _fed(f, steps):  # type: ignore[no-untyped-def]
    return np.array([f.update(s, c, g) for s, c, g in steps])


@pytest.mark.parametrize("n_states, width, steps, window", [(4, 6, 1500, 201), (6, 5, 2000, 50), (3, 24, 1500, 201)])
def test_matches_dense_filter_of_the_same_model(rng, n_states, width, steps, window):
    """§4.2.2.2-4.2.2.3 over entries with b cut at a change of state: every filtered reward, the
    final r̂ and b̂ equal the dense filter's to 1e-7. The solver stops when ‖η − Λx‖ ≤ 10⁻¹⁰‖η‖,
    and since Λ = I + a Laplacian has no eigenvalue below 1, x is then within 10⁻¹⁰‖η‖ of
    Λ⁻¹η (‖η‖ stays below 10³ here)."""
    steps_ = entry_stream(rng, n_states, width, steps)
    ref_filtered, ref_r, _, ref_b = dense_entry_reference(steps_, n_states, width, window=window, cut=True)
    f = EntryInfoFilter(n_states, width, window=window)
    np.testing.assert_allclose(_fed(f, steps_), ref_filtered, rtol=0, atol=1e-7)
    estimates = np.array([[f.estimate(s, c) for c in range(width)] for s in range(n_states)])
    np.testing.assert_allclose(estimates, ref_r, rtol=0, atol=1e-7)
    assert f.bias == pytest.approx(ref_b[-1], abs=1e-7)
    assert f.solver["unconverged"] == 0


def test_weights_held_in_float32_match_the_dense_filter_to_float32s_precision(rng):
    """With ``kalman_dtype`` float32 the edges' weights are rounded to float32 (relative 6e-8) as
    they are stored, and Λ's diagonal takes the rounded values: over 1,500 steps the filtered
    rewards stay within 3e-5 of the dense float64 filter's, the bound the float32 covariance
    blocks are held to."""
    steps_ = entry_stream(rng, 4, 6, 1500)
    ref_filtered, ref_r, _, _ = dense_entry_reference(steps_, 4, 6, cut=True)
    f = EntryInfoFilter(4, 6, dtype="float32")
    fast = _fed(f, steps_)
    assert f.f.weight.dtype == np.float32
    np.testing.assert_allclose(fast, ref_filtered, rtol=0, atol=3e-5)


def test_posterior_covariance_is_the_dense_filters_block_of_each_state(rng):
    """Λ⁻¹ of each state is the block of the dense filter's covariance over the entries tried there."""
    n_states, width = 4, 6
    steps_ = entry_stream(rng, n_states, width, 800)
    _, _, P, _ = dense_entry_reference(steps_, n_states, width, cut=True)
    f = EntryInfoFilter(n_states, width)
    _fed(f, steps_)
    for s in range(n_states):
        codes, cov = f.covariance(s)
        idx = s * width + codes
        np.testing.assert_allclose(cov, P[np.ix_(idx, idx)], rtol=0, atol=1e-8)


def test_gives_the_covariance_forms_rewards_on_a_long_stream(rng):
    """5,000 pushes over 30 entries per state: the two forms of the same posterior agree to 1e-7."""
    steps_ = entry_stream(rng, 5, 30, 5000)
    info = _fed(EntryInfoFilter(5, 30, window=50), steps_)
    cov = _fed(EntryFilter(5, 30, window=50, cut=True), steps_)
    np.testing.assert_allclose(info, cov, rtol=0, atol=1e-7)


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_plain_and_compiled_kernels_give_the_same_bits(rng, dtype):
    """A robot process runs the plain kernels, the trainer the compiled ones: the same numbers
    come out of both, so a filter moves between them unchanged."""
    steps_ = entry_stream(rng, 4, 20, 800)
    plain = EntryInfoFilter(4, 20, kernels="plain", dtype=dtype)
    compiled = EntryInfoFilter(4, 20, kernels="compiled", dtype=dtype)
    np.testing.assert_array_equal(_fed(plain, steps_), _fed(compiled, steps_))
    for name, arr in plain.saved().items():
        np.testing.assert_array_equal(arr, compiled.saved()[name], err_msg=name)


def test_memory_grows_with_the_pairs_observed_not_the_entries_squared():
    """A state where 200 entries are tried one after the other, twice round: the precision keeps
    200 edges, the 199 pairs of a lap and the one from the last entry back to the first (a pair
    seen again adds to its weight), where the covariance form keeps the 200·201/2 = 20,100
    values of a dense block."""
    f = EntryInfoFilter(2, 200)
    for lap in range(2):
        for code in range(200):
            f.update(0, code, float(code % 7) + 0.1 * lap)
    assert int(f.f.n_edges[f.f.row_of[0] - 1]) == 200
    codes, lam = f.precision(0)
    assert len(codes) == 200
    assert np.count_nonzero(lam - np.diag(np.diag(lam))) == 2 * 200


def test_a_repeated_entry_only_repins_the_bias(rng):
    """Same state, same entry: the exact observation carries no information on r."""
    f = EntryInfoFilter(4, 6)
    for s, c, g in [(1, 2, 0.5), (1, 4, -0.2), (2, 0, 1.0)]:
        f.update(s, c, g)
    before = f.saved()
    for g in rng.normal(size=30):
        f.update(2, 0, float(g))
    after = f.saved()
    for name in ("kf_x", "kf_eta", "kf_degree", "kf_weight"):
        np.testing.assert_array_equal(after[name], before[name], err_msg=name)


def test_growing_rows_and_chunks_keeps_the_estimates(rng):
    steps_ = entry_stream(rng, 12, 30, 2000)
    small = EntryInfoFilter(12, 30)
    big = EntryInfoFilter(12, 30)
    big.f = new_entry_info(12, 30, 0.0, 0.1, 201, 1e-9, rows=64, chunks=4096)
    small.f = new_entry_info(12, 30, 0.0, 0.1, 201, 1e-9, rows=1, chunks=2)
    for s, c, g in steps_:
        assert small.update(s, c, g) == big.update(s, c, g)


def test_saved_filter_resumes_exactly(rng):
    steps_ = entry_stream(rng, 6, 12, 1200)
    a, b = EntryInfoFilter(6, 12, window=50), EntryInfoFilter(6, 12, window=50)
    _fed(a, steps_[:600])
    b.restore_saved(a.saved())
    for s, c, g in steps_[600:]:
        assert a.update(s, c, g) == b.update(s, c, g)


@pytest.mark.parametrize("tol", [0.0, 1.0])
def test_a_solver_tolerance_outside_0_1_is_refused_naming_it(tol):
    with pytest.raises(ValueError, match="tol"):
        EntryInfoFilter(8, 6, tol=tol)


def test_restoring_a_filter_of_the_other_form_says_which_storage_loads_it():
    cov, info = EntryFilter(8, 6, cut=True), EntryInfoFilter(8, 6)
    cov.update(0, 0, 1.0)
    info.update(0, 0, 1.0)
    with pytest.raises(ValueError, match="kalman_storage='covariance'"):
        EntryInfoFilter(8, 6).restore_saved(cov.saved())
    with pytest.raises(ValueError, match="kalman_storage='information'"):
        EntryFilter(8, 6, cut=True).restore_saved(info.saved())


def test_auto_storage_takes_the_information_form_above_120_entries_per_state():
    """Five robots' widths 6, 30, 120, 360, 720: the last two would hold dense blocks of up to
    65k and 260k values a state; with b carried across states there is no information form."""
    from learning.learners import LearnerConfig

    forms = [LearnerConfig(n_robots=5).filter_storage(w) for w in (6, 30, 120, 360, 720)]
    assert forms == ["covariance"] * 3 + ["information"] * 2
    assert LearnerConfig(n_robots=5, kalman_across_states="carry").filter_storage(720) == "covariance"


def test_the_information_form_with_b_carried_across_states_is_refused_naming_the_field():
    from pydantic import ValidationError

    from learning.learners import LearnerConfig

    with pytest.raises(ValidationError, match="kalman_storage"):
        LearnerConfig(kalman_storage="information", kalman_across_states="carry")


@pytest.mark.parametrize("name, damage", [("row_of", lambda a: a.__setitem__(0, 999)),
                                          ("slot_of", lambda a: a.__setitem__((0, 0), 99)),
                                          ("next_chunk", lambda a: a.__setitem__(1, 10_000)),
                                          ("pair", lambda a: a.__setitem__((1, 0), (5 << 16) | 40))])
def test_a_saved_filter_whose_indices_point_outside_it_is_refused_naming_the_array(rng, name, damage):
    """A damaged file never reaches the solver, which indexes without bounds checks when compiled."""
    f = EntryInfoFilter(6, 12)
    _fed(f, entry_stream(rng, 6, 12, 300))
    saved = f.saved()
    damage(saved[f"kf_{name}"])
    with pytest.raises(ValueError, match=f"kf_{name}"):
        EntryInfoFilter(6, 12).restore_saved(saved)
