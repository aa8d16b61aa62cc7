"""Index arithmetic for joint actions (team Q, §3.5.1) and for the sequential action prefixes
of SQKF (§4.2.1), where robot i sees only distinct actions: integer arithmetic, the same in
plain Python as compiled (`learning.compiled.joint` for the trainer's round loop)."""

from __future__ import annotations

from typing import Sequence

from protocol.actions import N_ACTIONS
from protocol.models import ABSENT

__all__ = ["joint_index", "n_prefixes", "prefix_code", "extend_code", "untaken_action", "fill_absent",
           "learned_joint"]


def fill_absent(actions: tuple[int, ...]) -> tuple[int, ...]:
    """The joint action as a Q-table index sees it: each absent robot's slot (−1) takes the
    lowest action no other robot in the tuple took, so the SQKF prefix stays a tuple of
    distinct actions (§4.2.1). The world applied no force for that slot."""
    if ABSENT not in actions:
        return actions
    used = {a for a in actions if a != ABSENT}
    out = []
    for a in actions:
        if a == ABSENT:
            a = next((k for k in range(N_ACTIONS) if k not in used), 0)  # all taken: only non-SQKF teams, repeats fine
            used.add(a)
        out.append(a)
    return tuple(out)


def learned_joint(actions: Sequence[int], sequential: bool) -> tuple[int, ...]:
    """The joint action a robot learns a step from: the env's record of who pushed what (issue #31:
    the same whether the robot saw the step's event or asked for it later, and what a replay of
    the env's log gives). In a sequential team an action repeated by a later slot (a list lost
    on the way) counts as absent there, so the prefix stays distinct."""
    record = tuple(map(int, actions))  # plain ints (a compiled trainer's may be numpy's); no frame per slot
    if sequential:
        taken: set[int] = set()
        distinct = []
        for a in record:
            distinct.append(ABSENT if a in taken else a)
            if a != ABSENT:
                taken.add(a)
        record = tuple(distinct)
    return fill_absent(record)


def joint_index(actions: Sequence[int], n_actions: int = N_ACTIONS) -> int:
    """Joint action (a_1..a_n) → row offset, robot 1 the most significant digit."""
    j = 0
    for a in actions:
        j = j * n_actions + int(a)
    return j


def n_prefixes(length: int, n_actions: int = N_ACTIONS) -> int:
    """How many ordered tuples of ``length`` distinct actions exist: m!/(m − length)!."""
    if not 0 <= length <= n_actions:
        raise ValueError(f"sequence position {length} needs more than {n_actions} distinct actions")
    count = 1
    for k in range(length):
        count *= n_actions - k
    return count


def extend_code(code: int, taken_mask: int, action: int, n_actions: int, position: int) -> int:
    """Code of (prefix, action) from the prefix's code: code·(m − position) + rank(action).

    rank is the action's place among those not yet taken, so codes of the tuples with
    ``position + 1`` distinct actions fill 0 .. m!/(m − position − 1)! − 1 exactly.
    """
    rank = 0
    for k in range(action):
        if not (taken_mask >> k) & 1:
            rank += 1
    return code * (n_actions - position) + rank


def untaken_action(taken_mask: int, rank: int, n_actions: int) -> int:
    """The ``rank``-th action (0-based) among those not in ``taken_mask``; −1 if there is none."""
    seen = -1
    for a in range(n_actions):
        if not (taken_mask >> a) & 1:
            seen += 1
            if seen == rank:
                return a
    return -1


def prefix_code(actions: Sequence[int], n_actions: int = N_ACTIONS) -> tuple[int, int]:
    """(code, taken-mask) of a tuple of distinct actions; raises on repeats."""
    key = (tuple(actions), n_actions)
    got = _CODES.get(key)
    if got is None:
        got = _CODES[key] = _prefix_code(key[0], n_actions)
    return got


_CODES: dict[tuple[tuple[int, ...], int], tuple[int, int]] = {}  # at most Σ m!/(m−i)! prefixes: 1957 for m = 6


def _prefix_code(actions: tuple[int, ...], n_actions: int) -> tuple[int, int]:
    code = 0
    mask = 0
    for pos, a in enumerate(actions):
        a = int(a)
        if not 0 <= a < n_actions:
            raise ValueError(f"action_list[{pos}]: {a} is not a push action 0..{n_actions - 1}")
        if mask >> a & 1:
            raise ValueError(f"action_list[{pos}]: action {a} already taken by an earlier robot")
        code = extend_code(code, mask, a, n_actions, pos)
        mask |= 1 << a
    return code, mask
