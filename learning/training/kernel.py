"""The compiled round loop of the fast trainer.

It composes the env's step kernel (`world.kernel`) with the learners' selection,
update and filter kernels, calling exactly the functions the per-robot `Learner`
classes and the env service call one step at a time; only the loop is compiled. This
module imports env_service in-process on purpose: the trainer is the one place where
world and learners meet (docs/architecture.md §2).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from world.kernel import (P_RADIUS, S_MOVED, S_R_DISTANCE, S_R_OBSTACLE, S_R_ROTATION, S_REACHED, S_REWARD,
                                STEP_SIZE, drift_reward, step_box, toggle_obstacles)
from learning.compiled.entry_filter import ef_needs_room, ef_step
from learning.compiled.entry_info import ei_needs_room, ei_step
from learning.compiled.joint import extend_code
from learning.compiled.kalman import kf_needs_room, kf_step
from learning.compiled.selection import iql_select, own_action, q_update, sqkf_select, teamq_select
from learning.learners.filter_arrays import FilterArrays
from world.perception import state_code
from learning.compiled.arbitration import A_MODE, PLAN, arbitration_observe

__all__ = ["run_round", "KIND_CODES", "LP_FIELDS", "RS_FIELDS", "DONE", "NEED_FILTER_ROOM", "NEED_PLAN"]

KIND_CODES = {"independent": 0, "team": 1, "sqkf": 2}
LP_FIELDS = ("eta", "beta", "tau", "p_random", "c_r", "p_threshold", "tau_decay", "tau_min", "kalman", "entry_filter",
             "arbitrate")
# plan: 0 none asked for this step, 1 the leader's joint push is in `forced`, −1 no plan (the learners decide)
RS_FIELDS = ("step", "state", "max_steps", "reward_sum", "reached", "goal_move_index", "moves_blocked", "plan",
             "planned")
DONE, NEED_FILTER_ROOM, NEED_PLAN = 0, 1, 2
(_ETA, _BETA, _TAU, _PRAND, _CR, _PTHR, _TDEC, _TMIN, _KAL, _ENTRY, _ARB) = range(len(LP_FIELDS))
(_STEP, _STATE, _MAX, _RSUM, _REACHED, _GMI, _BLOCKED, _PLAN, _PLANNED) = range(len(RS_FIELDS))


@njit(cache=True)
def run_round(
    kind: int,
    pose: np.ndarray, obstacles: np.ndarray, active: np.ndarray, removable: np.ndarray, goal: np.ndarray,
    forces: np.ndarray, contacts: np.ndarray, directions: np.ndarray, params: np.ndarray,
    world_rng: np.ndarray, bias: np.ndarray, goal_moves: np.ndarray,
    tables: np.ndarray, offsets: np.ndarray, visits: np.ndarray, rngs: np.ndarray, taus: np.ndarray,
    lp: np.ndarray,
    kf: FilterArrays, efs: tuple, eis: tuple, forms: np.ndarray, arb: np.ndarray, forced: np.ndarray,
    rs: np.ndarray, trace_rewards: np.ndarray, trace_terms: np.ndarray, trace_poses: np.ndarray,
    trace_actions: np.ndarray, trace_states: np.ndarray,
) -> int:
    """Run (or resume) one round; returns DONE, NEED_FILTER_ROOM (grow, then call again) or
    NEED_PLAN (set rs[plan] and ``forced``, then call again).

    SQKF's filter is ``kf`` (one for the team: indexed by world state, every robot's is the
    same) or, with lp[entry_filter], each robot's own, indexed by its Q entry: ``efs[i]`` where
    ``forms[i]`` is 0 (the covariance form), ``eis[i]`` where it is 1 (the information form); each
    grown, and compacted, by the caller (`learning.learners.entry_filter.ef_grown`, `entry_info.ei_grown`).
    With lp[arbitrate] the §2.5 switch ``arb`` watches the box after every step; while it
    hands the rights to the leader, each step's joint push is the leader's plan, which the
    caller makes, and the robots learn from it as from their own choice."""
    n = forces.shape[0]
    n_actions = directions.shape[0]
    actions = np.empty(n, dtype=np.int64)
    codes = np.empty(n, dtype=np.int64)
    out = np.empty(STEP_SIZE)
    radius = params[P_RADIUS]
    record = trace_rewards.shape[0] > 0
    step = int(rs[_STEP])
    s = int(rs[_STATE])
    max_steps = int(rs[_MAX])
    while step < max_steps:
        gmi = int(rs[_GMI])
        while gmi < goal_moves.shape[0] and int(goal_moves[gmi, 0]) <= step:
            goal[0], goal[1] = goal_moves[gmi, 1], goal_moves[gmi, 2]
            gmi += 1
        rs[_GMI] = gmi
        if kind == 2 and lp[_KAL] > 0:
            full = False
            if lp[_ENTRY] > 0:
                for i in range(n):
                    full = full or (ei_needs_room(eis[i]) if forms[i] else ef_needs_room(efs[i]))
            else:
                full = kf_needs_room(kf, s)
            if full:
                rs[_STEP] = step
                rs[_STATE] = s
                return NEED_FILTER_ROOM
        planned = False
        if lp[_ARB] > 0 and arb[A_MODE] == PLAN:
            if rs[_PLAN] == 0:
                rs[_STEP] = step
                rs[_STATE] = s
                return NEED_PLAN
            planned = rs[_PLAN] > 0
        joint = 0
        if kind == 0:
            for i in range(n):
                actions[i] = iql_select(tables[:, offsets[i]:offsets[i + 1]], s, lp[_TAU], lp[_PRAND], rngs[i])
        elif kind == 1:
            joint = teamq_select(tables, visits, s, lp[_CR], lp[_PTHR], rngs[0])
            for i in range(n):
                actions[i] = own_action(joint, i, n, n_actions)
        else:
            code = 0
            taken = 0
            for i in range(n):
                if planned:
                    a = forced[i]
                else:
                    a = sqkf_select(tables[:, offsets[i]:offsets[i + 1]], s, code, taken, i, n_actions, taus[i],
                                    rngs[i])
                code = extend_code(code, taken, a, n_actions, i)
                codes[i] = code
                taken |= 1 << a
                actions[i] = a
        if record:
            trace_poses[step, 0], trace_poses[step, 1], trace_poses[step, 2] = pose[0], pose[1], pose[2]
        step_box(pose, obstacles, active, goal, actions, forces, contacts, directions, params, out)
        drift_reward(out, bias, params, world_rng)
        toggle_obstacles(pose, obstacles, active, removable, goal, params, world_rng)
        if planned:
            rs[_PLANNED] += 1
        rs[_PLAN] = 0
        if lp[_ARB] > 0:
            arbitration_observe(arb, pose[0], pose[1], goal[0], goal[1])
        s2 = state_code(pose, goal, obstacles, active, radius)
        reward = out[S_REWARD]
        terminal = out[S_REACHED] > 0
        if kind == 0:
            for i in range(n):
                q_update(tables[:, offsets[i]:offsets[i + 1]], s, actions[i], reward, s2, lp[_ETA], lp[_BETA], terminal)
        elif kind == 1:
            q_update(tables, s, joint, reward, s2, lp[_ETA], lp[_BETA], terminal)
        else:
            used = reward
            if lp[_KAL] > 0 and lp[_ENTRY] == 0:
                used = kf_step(kf, s, reward)
            for i in range(n):
                if lp[_KAL] > 0 and lp[_ENTRY] > 0:
                    used = ei_step(eis[i], s, codes[i], reward) if forms[i] else ef_step(efs[i], s, codes[i], reward)
                q_update(tables[:, offsets[i]:offsets[i + 1]], s, codes[i], used, s2, lp[_ETA], lp[_BETA], terminal)
                t = taus[i] * lp[_TDEC]
                taus[i] = t if t > lp[_TMIN] else lp[_TMIN]
        if record:
            trace_rewards[step] = reward
            trace_terms[step, 0] = out[S_R_DISTANCE]
            trace_terms[step, 1] = out[S_R_ROTATION]
            trace_terms[step, 2] = out[S_R_OBSTACLE]
            trace_states[step] = s
            for i in range(n):
                trace_actions[step, i] = actions[i]
        rs[_RSUM] += reward
        if out[S_MOVED] == 0.0:
            rs[_BLOCKED] += 1
        s = s2
        step += 1
        if terminal:
            rs[_REACHED] = 1
            break
    if record:
        trace_poses[step, 0], trace_poses[step, 1], trace_poses[step, 2] = pose[0], pose[1], pose[2]
    rs[_STEP] = step
    rs[_STATE] = s
    return DONE
