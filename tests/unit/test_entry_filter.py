"""The entry-indexed reward filter (thesis §4.2.2 with C_t's 1 at the robot's own Q entry
(s, a¹..aⁱ), eq 4.2) against a dense filterpy filter of the same model: eq 4.5-4.6 over
every entry plus b, with b decorrelated from the old state's entries at a change of
world state, and the §4.2.2.3 re-estimation of μ and σ². Bad input is refused the same
way by both forms (covariance here, information in test_entry_info)."""

from __future__ import annotations

import numpy as np
import pytest

from dense_filter import dense_entry_reference, entry_stream
from learning.learners.entry_filter import EntryFilter, ef_copy
from learning.learners.entry_filter_arrays import ES_FIELDS, MAX_RESERVED, packed_size

USED = ES_FIELDS.index("used")
from learning.learners.entry_info import EntryInfoFilter


@pytest.mark.parametrize("n_states, width, steps, window, change_var, cut",
                         [(4, 6, 1500, 201, 0.0, True), (6, 5, 2000, 50, 0.0, True), (4, 6, 1500, 201, 0.0, False),
                          (6, 5, 2000, 50, 0.0, False), (3, 20, 1200, 201, 0.5, False), (8, 3, 900, 30, 2.0, False)])
def test_matches_dense_filter_of_the_same_model(rng, n_states, width, steps, window, change_var, cut):
    """§4.2.2.2-4.2.2.3 over entries: every filtered reward, the final r̂ and b̂ equal the dense
    filter's to 1e-8, including the online re-estimation of μ and σ², whether b carries over a
    change of world state or is cut."""
    steps_ = entry_stream(rng, n_states, width, steps)
    ref_filtered, ref_r, _, ref_b = dense_entry_reference(steps_, n_states, width, window=window,
                                                          change_var=change_var, cut=cut)
    f = EntryFilter(n_states, width, window=window, change_var=change_var, pool=16, cut=cut)
    fast = np.array([f.update(s, c, g) for s, c, g in steps_])
    np.testing.assert_allclose(fast, ref_filtered, rtol=0, atol=1e-8)
    np.testing.assert_allclose(f.f.r_hat, ref_r, rtol=0, atol=1e-8)
    assert f.bias == pytest.approx(ref_b[-1], abs=1e-8)


@pytest.mark.parametrize("cut", [True, False])
def test_blocks_held_in_float32_match_the_dense_filter_to_float32s_precision(rng, cut):
    """The same model with its covariance blocks held as float32 (`kalman_dtype`, five robots):
    each block value is rounded to float32 (relative 6e-8) as it is stored, so over 1,500
    steps the filtered rewards stay within 3e-5 of the dense float64 filter's."""
    n_states, width, steps = 4, 6, 1500
    steps_ = entry_stream(rng, n_states, width, steps)
    ref_filtered, ref_r, _, _ = dense_entry_reference(steps_, n_states, width, cut=cut)
    f = EntryFilter(n_states, width, pool=16, cut=cut, dtype="float32")
    fast = np.array([f.update(s, c, g) for s, c, g in steps_])
    assert f.f.pool.dtype == np.float32
    np.testing.assert_allclose(fast, ref_filtered, rtol=0, atol=3e-5)
    np.testing.assert_allclose(f.f.r_hat, ref_r, rtol=0, atol=3e-5)


@pytest.mark.parametrize("cut", [True, False])
def test_posterior_is_block_diagonal_by_world_state_and_blocks_match_the_dense_covariance(rng, cut):
    """The dense filter of this model never correlates two states' entries; each state's block
    of its covariance is the block the fast filter keeps."""
    n_states, width = 4, 6
    steps_ = entry_stream(rng, n_states, width, 800)
    _, _, P, _ = dense_entry_reference(steps_, n_states, width, cut=cut)
    f = EntryFilter(n_states, width, pool=16, cut=cut)
    for s, c, g in steps_:
        f.update(s, c, g)
    for s in range(n_states):
        rows = slice(s * width, (s + 1) * width)
        others = np.r_[0:s * width, (s + 1) * width: n_states * width]
        assert np.abs(P[rows, others]).max() == 0.0
        codes, block = f.covariance(s)
        idx = s * width + codes
        np.testing.assert_allclose(block, P[np.ix_(idx, idx)], rtol=0, atol=1e-8)


def test_filtered_reward_separates_the_actions_of_one_state():
    """The point of indexing by entry: two pushes in one world state with different rewards get
    different r̂ (a state-indexed filter gives every action of a state the same value)."""
    f = EntryFilter(2, 6)
    out = {}
    for t in range(400):
        code = t % 2
        out[code] = f.update(0, code, 1.0 if code == 0 else -1.0)
    assert out[0] - out[1] == pytest.approx(2.0, abs=1e-3)


def test_with_the_link_cut_a_state_s_estimates_are_relative_to_its_own_pushes():
    """Cut at every change of world state, a constant added to every reward of one state's
    stretches (what an unobserved cause does) leaves its estimates as they were."""
    a, b = EntryFilter(2, 6, cut=True), EntryFilter(2, 6, cut=True)
    for t in range(300):
        s, code = (t // 5) % 2, t % 3
        g = float(code) - 1.0
        a.update(s, code, g)
        b.update(s, code, g + (7.0 if s == 1 else 0.0))
    np.testing.assert_allclose(a.f.r_hat, b.f.r_hat, atol=1e-9)


def test_a_repeated_entry_only_repins_the_bias(rng):
    """Same state, same entry: the exact observation carries no information on r."""
    f = EntryFilter(4, 6)
    for s, c, g in [(1, 2, 0.5), (1, 4, -0.2), (2, 0, 1.0)]:
        f.update(s, c, g)
    before = f.f.r_hat.copy()
    for g in rng.normal(size=30):
        f.update(2, 0, float(g))
    np.testing.assert_array_equal(f.f.r_hat, before)


def test_pool_growth_keeps_the_estimates(rng):
    steps_ = entry_stream(rng, 10, 30, 1500)
    small, big = EntryFilter(10, 30, pool=1), EntryFilter(10, 30, pool=1 << 20)
    for s, c, g in steps_:
        assert small.update(s, c, g) == big.update(s, c, g)


def test_a_default_filter_keeps_one_pool_while_its_blocks_grow_and_are_compacted(rng):
    """§4.2.2's blocks grow with the entries tried: by default the pool is reserved for every block
    at full size, so a block outgrown is left behind and compacted away in place, and the pool is
    never replaced by a bigger copy (which held both at once)."""
    f = EntryFilter(10, 30)
    assert f.f.pool.shape[0] >= 10 * packed_size(30)
    at, used, compacted = f.f.pool.ctypes.data, 0, False
    for s, c, g in entry_stream(rng, 10, 30, 3000):
        f.update(s, c, g)
        compacted |= int(f.f.sc[USED]) < used
        used = int(f.f.sc[USED])
    assert compacted
    assert f.f.pool.ctypes.data == at


def _resident_bytes() -> int:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * 4096


def test_a_copy_of_a_filter_commits_only_the_pool_in_use(rng):
    """The full protocol snapshots the team before its evaluation rounds: a copy of a filter whose
    pool is reserved at 2²⁶ values (256 MiB as float32) writes, and so holds, only the blocks in use,
    and is the same filter."""
    f = EntryFilter(5, 8, pool=MAX_RESERVED, dtype="float32")
    for s, c, g in entry_stream(rng, 5, 8, 500):
        f.update(s, c, g)
    before = _resident_bytes()
    copied = ef_copy(f.f)
    assert _resident_bytes() - before < 16 << 20
    for mine, theirs in zip(copied, f.f):
        np.testing.assert_array_equal(mine, theirs)
        assert not np.shares_memory(mine, theirs)


def test_saved_filter_resumes_exactly(rng):
    steps_ = entry_stream(rng, 6, 12, 1200)
    a, b = EntryFilter(6, 12, window=50), EntryFilter(6, 12, window=50)
    for s, c, g in steps_[:600]:
        a.update(s, c, g)
    b.restore_saved(a.saved())
    for s, c, g in steps_[600:]:
        assert a.update(s, c, g) == b.update(s, c, g)


def test_a_saved_filter_holds_each_state_s_block_over_exactly_the_entries_tried_there(rng):
    """§4.2.2's covariance, block-diagonal by world state: saved, state s keeps the k(k+1)/2
    values of the lower triangle over its k tried entries, nothing for untried ones or the
    room the blocks grew into."""
    steps_ = entry_stream(rng, 7, 40, 2500)
    f = EntryFilter(7, 40, pool=1)
    for s, c, g in steps_:
        f.update(s, c, g)
    tried = [len({c for s, c, _ in steps_ if s == state}) for state in range(7)]
    saved = f.saved()
    assert list(saved["kf_block_len"]) == tried
    assert saved["kf_pool"].shape == (sum(k * (k + 1) // 2 for k in tried),)


def test_a_filter_saved_with_square_blocks_loads_with_the_same_estimates_and_covariances(rng):
    """Tables written before the blocks were packed (each block cap × cap, its lower triangle
    used, no ``packed`` flag) load into the packed layout and go on as the filter they were."""
    steps_ = entry_stream(rng, 5, 12, 1500)
    a = EntryFilter(5, 12, window=50)
    for s, c, g in steps_[:800]:
        a.update(s, c, g)
    old = a.saved()
    square, at = [], []
    for state in range(5):
        codes, cov = a.covariance(state)
        cap = len(codes) + 3  # a square block with rows to spare, as the old layout grew them
        block = np.zeros((cap, cap))
        block[: len(codes), : len(codes)] = np.tril(cov)
        at.append(sum(b.size for b in square) if len(codes) else -1)
        square.append(block if len(codes) else np.zeros((0, 0)))
    old["kf_pool"] = np.concatenate([b.ravel() for b in square])
    old["kf_block_at"] = np.array(at, dtype=np.int64)
    old["kf_block_cap"] = np.array([b.shape[0] for b in square], dtype=np.int32)
    old["kf_sc"] = old["kf_sc"][:13].copy()  # the 13 scalars of that layout: no packed, no held
    old["kf_sc"][7] = old["kf_pool"].shape[0]  # "used"
    b = EntryFilter(5, 12, window=50)
    b.restore_saved(old)
    for state in range(5):
        np.testing.assert_array_equal(b.covariance(state)[1], a.covariance(state)[1])
    for s, c, g in steps_[800:]:
        assert a.update(s, c, g) == b.update(s, c, g)


@pytest.mark.parametrize("form", [EntryFilter, EntryInfoFilter], ids=["covariance", "information"])
@pytest.mark.parametrize("kwargs, field", [({"window": 1}, "window"), ({"var0": 0.0}, "var0"),
                                           ({"min_var": 0.0}, "min_var")])
def test_bad_parameters_name_the_field(form, kwargs, field):
    with pytest.raises(ValueError, match=field):
        form(8, 6, **kwargs)


def test_a_negative_change_variance_is_refused_naming_it():
    with pytest.raises(ValueError, match="change_var"):
        EntryFilter(8, 6, change_var=-1.0)


@pytest.mark.parametrize("form", [EntryFilter, EntryInfoFilter], ids=["covariance", "information"])
@pytest.mark.parametrize("args, field", [((8, 0, 0.5), "state"), ((0, 6, 0.5), "code"), ((0, 0, float("nan")), "g")])
def test_bad_step_is_refused_and_nothing_changes(form, args, field):
    f = form(8, 6)
    f.update(1, 2, 0.5)
    saved = f.saved()
    with pytest.raises(ValueError, match=field):
        f.update(*args)
    assert f.steps == 1
    for k, v in f.saved().items():
        np.testing.assert_array_equal(v, saved[k])


@pytest.mark.parametrize("form", [EntryFilter, EntryInfoFilter], ids=["covariance", "information"])
def test_restoring_a_mismatched_filter_names_the_array(form):
    a = form(8, 6)
    a.update(0, 0, 1.0)
    with pytest.raises(ValueError, match="kf_slot_of"):
        form(8, 30).restore_saved(a.saved())
