"""Both environments as batched vector environments: N simulations per call, decided and stepped together.

``gym.make_vec("tslip_mj/TSLIPHip-v0", num_envs=N)`` and ``gym.make_vec("tslip_mj/TSLIPStep-v0", num_envs=N)``
give these classes (their registrations name them as vector entry points; ``vectorization_mode="sync"`` gives
Gymnasium's `SyncVectorEnv` of the single envs instead). Each holds N single envs of the same keyword arguments,
for their arguments, spaces, resets and simulations, but does not step them one by one:

- `TSLIPHipVectorEnv`: one compiled call (`tslip_mj.envs.kernels.hip_steps`, numba's threads, the GIL
  released) runs the control step of every sub-environment: the hip torque, the physics to each event, the
  Raibert law at an apex, the health checks, the observation and the reward terms.
- `TSLIPStepVectorEnv`: the apex-to-apex steps of all sub-environments run in one call
  (`tslip_mj.core.sim.run_steps`, threads), recorded without the forward pass per sample (the metrics need no
  constraint force); the hip works of all steps come from one pass of the quadrature
  (`tslip_mj.analysis.metrics.step_metrics_many`) and the reward terms from one compiled loop.

Their observations, rewards, terminations, truncations and infos equal a `SyncVectorEnv` of the single envs bit for
bit, with the same seeds, over long random-action rollouts with resets (tested), except the infos they leave out
(`INFO_LEFT_OUT`: a list or a costly metric per sub-environment).

Autoreset: Gymnasium 1.x's modes, as `SyncVectorEnv` runs them (``autoreset_mode=``, default
``AutoresetMode.NEXT_STEP``, in ``metadata["autoreset_mode"]``): next-step (the call after an episode ends resets
that sub-environment, returns its first observation and the reset's info with reward 0, not terminated, not
truncated, and ignores its action), same-step (the sub-environment is reset in the step that ends it; the returned
observation is the new episode's first, ``info["final_obs"]`` and ``info["final_info"]`` hold the last one's) or
disabled (``reset(options={"reset_mask": mask})`` resets the chosen ones; stepping a finished sub-environment
raises). A single env refuses `step` after termination; a vector env never needs it to. Truncation comes from
``max_episode_steps`` (the registration's by default with `gym.make_vec`), counted per sub-environment.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..analysis.metrics import step_metrics_many
from ..controllers.hip_laws import VPLaw
from ..controllers.pid import PIDGains
from ..controllers.state import ApexState
from ..controllers.validation import check_int
from ..controllers.virtual_point import VirtualPoint
from ..core import callbacks
from ..core.machine import layout as L
from ..core.machine.runtime import THREADS_MIN, MachineBatch
from ..core.sim import run_steps
from . import kernels
from .hip import FOOT_BELOW_AT_APEX, NO_APEX, TSLIPHipEnv
from .hip import REWARD_TERMS as REWARD_TERMS_HIP
from .step import INFO_METRICS, REWARD_TERMS, TSLIPStepEnv

_EVENT_NAMES = {L.EV_TD: "touchdown", L.EV_TO: "takeoff", L.EV_SECTION: "apex", L.EV_NO_APEX: "no_apex"}
_EVENT_NAMES[L.EV_FAIL] = "fail"
INFO_LEFT_OUT = {"TSLIPHipVectorEnv": (), "TSLIPStepVectorEnv": ("excursion_deg",)}
"""The single env's info keys a vector env does not give (everything else equals the single env's)."""
STEP_INFO_METRICS = tuple(k for k in INFO_METRICS if k not in INFO_LEFT_OUT["TSLIPStepVectorEnv"])


def _autoreset_mode(mode) -> AutoresetMode:
    try:
        return AutoresetMode(mode)
    except ValueError:
        allowed = ", ".join(m.value for m in AutoresetMode)
        raise ValueError(f"autoreset_mode = {mode!r} is not allowed: choose one of {allowed}") from None


class _Columns:
    """Infos of some sub-environments as columns: key -> (values over those envs, present or None: all)."""

    def __init__(self, idx: np.ndarray) -> None:
        self.idx = idx
        self.data: dict[str, tuple[np.ndarray, np.ndarray | None]] = {}

    def add(self, key: str, values, present: np.ndarray | None = None) -> None:
        self.data[key] = (values, present)

    def info(self, j: int) -> dict:
        """The info of the j-th of these envs as the single env gives it (for final_info)."""
        out = {}
        for key, (values, present) in self.data.items():
            if present is None or present[j]:
                v = values[j]
                out[key] = v.item() if isinstance(v, np.generic) else v
        return out


class _BatchedVectorEnv(VectorEnv):
    """What both vector envs share: N single envs for arguments, spaces, resets; autoreset; batched infos."""

    env_class: type = TSLIPHipEnv

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **env_kwargs: Any,
    ) -> None:
        self.num_envs = check_int("num_envs", num_envs, 1, 4096)
        if max_episode_steps is not None:
            max_episode_steps = check_int("max_episode_steps", max_episode_steps, 1, 10**9)
        self.max_episode_steps = max_episode_steps
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.envs = [self.env_class(**env_kwargs) for _ in range(self.num_envs)]
        first = self.envs[0]
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {
            "autoreset_mode": self.autoreset_mode,
            "render_modes": [],
            "render_fps": first.metadata["render_fps"],
        }
        self.render_mode = None
        n = self.num_envs
        self._obs = np.zeros((n, *self.single_observation_space.shape))
        self._steps = np.zeros(n, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=bool)
        self._low = self.single_action_space.low.astype(np.float64)
        self._high = self.single_action_space.high.astype(np.float64)

    # --- resets ---------------------------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        n = self.num_envs
        if seed is None or isinstance(seed, int | np.integer):
            seeds = [None if seed is None else int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed has {len(seeds)} entries, expected num_envs = {n}")
        mask = np.ones(n, dtype=bool)
        if options is not None and "reset_mask" in options:
            options = dict(options)
            mask = options.pop("reset_mask")
            if not (isinstance(mask, np.ndarray) and mask.shape == (n,) and mask.dtype == np.bool_ and mask.any()):
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},) with a True entry")
        infos: dict = {}
        for i in np.flatnonzero(mask):
            self._obs[i], info = self._reset_one(int(i), seeds[i], options)
            infos = self._add_info(infos, info, int(i))
        self._steps[mask] = 0
        self._autoreset[mask] = False
        return self._obs.copy(), infos

    def _reset_one(self, i: int, seed: int | None = None, options: dict | None = None):
        """Reset sub-environment i (its single env's reset: the same start, terrain and info)."""
        return self.envs[i].reset(seed=seed, options=options)

    # --- steps ----------------------------------------------------------------------------------------------
    def _checked_actions(self, actions) -> np.ndarray:
        """The actions as float64 (num_envs, action dim), clipped to the action space; the single env's
        ValueError for a row it would refuse."""
        a = np.asarray(actions, dtype=np.float64)
        shape = (self.num_envs, *self.single_action_space.shape)
        if a.ndim == 0 or a.shape[0] != self.num_envs:
            rows = a.shape[0] if a.ndim else 0
            raise ValueError(f"actions has {rows} rows, expected num_envs = {self.num_envs}")
        if a.shape != shape or not np.isfinite(a).all():
            for i in range(self.num_envs):
                self.envs[i]._checked_action(actions[i])  # raises the single env's message
        return np.minimum(np.maximum(a, self._low), self._high)

    def step(self, actions):
        n = self.num_envs
        a = self._checked_actions(actions)
        mode = self.autoreset_mode
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        infos: dict = {}
        resets = self._autoreset.copy() if mode is AutoresetMode.NEXT_STEP else np.zeros(n, dtype=bool)
        if mode is AutoresetMode.DISABLED and self._autoreset.any():
            i = int(np.flatnonzero(self._autoreset)[0])
            raise RuntimeError(f"sub-environment {i} has ended: reset it (options={{'reset_mask': ...}}) first")
        idx = np.flatnonzero(~resets)
        if idx.size:
            obs, rew, term, cols = self._step_some(idx, a[idx])
            self._obs[idx] = obs
            rewards[idx] = rew
            terminated[idx] = term
            self._steps[idx] += 1
            if self.max_episode_steps is not None:
                truncated[idx] = self._steps[idx] >= self.max_episode_steps
        else:
            cols = _Columns(idx)
        ended = terminated | truncated
        reset_infos: dict[int, dict] = {}
        for i in np.flatnonzero(resets):
            self._obs[i], reset_infos[int(i)] = self._reset_one(int(i))
            self._steps[i] = 0
        if mode is AutoresetMode.SAME_STEP:
            final_obs = {}
            for j, i in enumerate(idx):
                if ended[i]:
                    final_obs[int(i)] = (self._obs[i].copy(), cols.info(j))
                    self._obs[i], reset_infos[int(i)] = self._reset_one(int(i))
                    self._steps[i] = 0
            for i, (o, info) in final_obs.items():
                infos = self._add_info(infos, {"final_obs": o, "final_info": info}, i)
        infos = _merge_infos(self, infos, cols, ended if mode is AutoresetMode.SAME_STEP else None, reset_infos)
        self._autoreset = ended
        return self._obs.copy(), rewards, terminated, truncated, infos

    def _step_some(self, idx: np.ndarray, actions: np.ndarray):
        """Step the sub-environments idx (checked, clipped actions): (obs, rewards, terminated, info columns)."""
        raise NotImplementedError

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()


def _merge_infos(venv: VectorEnv, infos: dict, cols: _Columns, replaced: np.ndarray | None, reset_infos: dict):
    """The batched infos as `VectorEnv._add_info` makes them env by env: the step columns (minus the envs whose
    step info was `replaced` by a reset's), then each reset's info."""
    n = venv.num_envs
    idx = cols.idx
    if idx.size == n and replaced is None:  # every env stepped, none was reset: the columns are the arrays
        for key, (values, present) in cols.data.items():
            if present is None:
                infos[key], infos[f"_{key}"] = values, np.ones(n, dtype=np.bool_)
            elif present.any():
                array = np.full(n, None, dtype=object) if values.dtype.hasobject else np.zeros(n, dtype=values.dtype)
                array[present] = values[present]
                infos[key], infos[f"_{key}"] = array, present.copy()
        return infos
    keep = np.ones(idx.size, dtype=bool) if replaced is None else ~replaced[idx]
    for key, (values, present) in cols.data.items():
        mask = keep.copy() if present is None else keep & present
        if not mask.any():
            continue
        array = np.full(n, None, dtype=object) if values.dtype.hasobject else np.zeros(n, dtype=values.dtype)
        where = idx[mask]
        array[where] = values[mask]
        full = np.zeros(n, dtype=np.bool_)
        full[where] = True
        infos[key], infos[f"_{key}"] = array, full
    for i, info in sorted(reset_infos.items()):
        infos = venv._add_info(infos, info, i)
    return infos


class TSLIPHipVectorEnv(_BatchedVectorEnv):
    """N `TSLIPHipEnv` (the keyword arguments are theirs) stepped together in one compiled call; see the module
    docstring. Without native callbacks (``sim_config.native=False``) each control step runs through the single
    env's own methods instead (the same results, slower)."""

    env_class = TSLIPHipEnv
    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = None, **kwargs: Any) -> None:
        super().__init__(num_envs, max_episode_steps, **kwargs)
        first = self.envs[0]
        self.dt = first.dt
        n = self.num_envs
        self._batch = MachineBatch([env.sim._machine for env in self.envs])
        self._C = kernels.hip_constants(first)
        self._R = np.zeros((n, kernels.N_R))
        self._terms = np.zeros((n, 4))
        self._out = np.zeros((n, 7))
        self._ev = np.zeros((n, kernels.MAX_EVENTS), dtype=np.int64)
        self._suffix = first.sim._suffixes[0]
        self._new_terrain: list[int] = []

    def _reset_one(self, i, seed=None, options=None):
        obs, info = self.envs[i].reset(seed=seed, options=options)
        kernels.hip_state(self.envs[i], self._R[i])
        self._new_terrain.append(i)  # the reset set the ground again
        return obs, info

    def _step_some(self, idx, actions):
        callbacks.ensure_installed()  # another simulation may have changed MuJoCo's global callbacks
        if not callbacks.native_installed():
            return self._step_in_python(idx, actions)
        n = self.num_envs
        active = np.zeros(n, dtype=bool)
        active[idx] = True
        A = np.zeros((n, actions.shape[1]))
        A[idx] = actions
        b = self._batch
        edges, heights, n_edges = b.terrain(self._new_terrain)
        self._new_terrain = []
        kernel = kernels.hip_steps if idx.size >= THREADS_MIN else kernels.hip_steps_serial
        obs, terms, out, ev = self._obs, self._terms, self._out, self._ev
        kernel(active, b.m, b.d, b.OFF, b.P, b.S, b.saved, edges, heights, n_edges, A, self._C, self._R, obs, terms,
               out, ev)  # fmt: skip
        t, o = terms[idx], out[idx]
        failure = np.full(idx.size, "", dtype=object)
        for j in np.flatnonzero(o[:, 0] != kernels.F_NONE):
            env = self.envs[idx[j]]
            failure[j] = self._failure_message(env, int(o[j, 0]))
            env._ended = True
        events = np.empty(idx.size, dtype=object)
        counts = o[:, 6].astype(np.int64)
        for j in range(idx.size):
            events[j] = [self._event_name(c) for c in ev[idx[j], : counts[j]]] if counts[j] else []
        for j, i in enumerate(idx):
            self.envs[i]._laws._laws[0] = float(o[j, 1])  # the law's settings, as `set_external` keeps them
        modes = b.S[idx, L.s_leg(0) + L.SL_MODE]
        phase = np.where(modes == L.STANCE, "stance", np.where(modes == L.ARMED, "descent", "ascent")).astype(object)
        cols = _Columns(idx)
        for k, name in enumerate(REWARD_TERMS_HIP):
            cols.add(name, t[:, k])
        cols.add("x_position", o[:, 4])
        cols.add("x_velocity", o[:, 5])
        cols.add("time", o[:, 3])
        cols.add("phase", phase)
        cols.add("events", events)
        cols.add("hip_torque", o[:, 1])
        cols.add("hip_work", o[:, 2])
        cols.add("theta_td", self._R[idx, kernels.R_THETA_TD].copy())
        cols.add("failure", failure)
        reward = t[:, 0] + t[:, 1] + t[:, 2] + t[:, 3]
        return obs[idx], reward, o[:, 0] != kernels.F_NONE, cols

    def _event_name(self, code: int) -> str:
        return _EVENT_NAMES[code] + (self._suffix if code in (L.EV_TD, L.EV_TO) else "")

    @staticmethod
    def _failure_message(env: TSLIPHipEnv, code: int) -> str:
        """The single env's `info["failure"]` of a failure code (made from the same state)."""
        if code == kernels.F_FOOT_BELOW:
            return FOOT_BELOW_AT_APEX
        if code == kernels.F_NO_APEX:
            return NO_APEX
        if code == kernels.F_MACHINE:
            env.sim._event(L.EV_FAIL, 0)
            return env.sim.failure[1]
        return env._unhealthy_reason()

    def _step_in_python(self, idx, actions):
        """Each control step through the single env's own methods (the Python callbacks cannot run in threads)."""
        obs, rew, term, infos = [], [], [], []
        for j, i in enumerate(idx):
            env = self.envs[i]
            env._raibert = _raibert_of(self._R[i], env._raibert)
            env._td_command, env.theta_td = self._R[i, kernels.R_TD_COMMAND], self._R[i, kernels.R_THETA_TD]
            o, r, t, _, info = env.step(actions[j])
            kernels.hip_state(env, self._R[i])
            obs.append(o)
            rew.append(r)
            term.append(t)
            infos.append(info)
        cols = _Columns(idx)
        for key in infos[0]:
            values = np.empty(len(infos), dtype=float if isinstance(infos[0][key], float) else object)
            for j, info in enumerate(infos):
                values[j] = info[key]
            cols.add(key, values)
        return np.stack(obs), np.array(rew), np.array(term), cols


def _raibert_of(row: np.ndarray, state):
    """The single env's RaibertState with the values of a row of R (its prev apex's height and speed)."""
    state.theta_td = float(row[kernels.R_RAIBERT_TD])
    if row[kernels.R_HAS_PREV] != 0.0:
        state.prev = ApexState(float(row[kernels.R_PREV_Y]), float(row[kernels.R_PREV_XDOT]), 0.0, 0.0)
    return state


class TSLIPStepVectorEnv(_BatchedVectorEnv):
    """N `TSLIPStepEnv` (the keyword arguments are theirs) stepped together; see the module docstring."""

    env_class = TSLIPStepEnv
    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = None, **kwargs: Any) -> None:
        super().__init__(num_envs, max_episode_steps, **kwargs)
        first = self.envs[0]
        lo = np.array([r[0] for r in first.ranges])
        hi = np.array([r[1] for r in first.ranges])
        self._centre, self._half, self._lo, self._hi = 0.5 * (lo + hi), 0.5 * (hi - lo), lo, hi
        self._constants = np.array(first._reward_constants)

    def decode_actions(self, actions: np.ndarray) -> np.ndarray:
        """(num_envs, 4): theta_td (rad), r_vp (m), theta_vp (rad), PID weight of each row of checked actions: the
        single env's `decode_action`, row by row."""
        return np.minimum(np.maximum(self._centre + self._half * actions, self._lo), self._hi)

    def _step_some(self, idx, actions):
        envs = [self.envs[i] for i in idx]
        decoded = self.decode_actions(actions)
        k = idx.size
        laws, tds, pid_ints, t0 = [], [], [], np.zeros(k)
        for j, env in enumerate(envs):
            theta_td, r_vp, theta_vp, w = (float(v) for v in decoded[j])
            g = env.pid_gains
            pid = PIDGains(g.kp * w, g.kd * w, g.ki * w) if w > 0.0 else None
            if pid is None:
                env._pid_state.reset()  # as the paper's controller does when it switches the PID off
            laws.append(VPLaw(VirtualPoint(r_vp, theta_vp), pid, env.theta_des))
            tds.append(theta_td)
            pid_ints.append(env._pid_state.integral if pid is not None else None)
            t0[j] = env.sim.time
        record = envs[0].record_series
        results = run_steps([env.sim for env in envs], tds, laws, pid_ints, record=record, contact_forces=False)

        ok = np.zeros(k, dtype=bool)
        healthy = np.zeros(k, dtype=bool)
        status, failure = np.empty(k, dtype=object), np.empty(k, dtype=object)
        x_dot, mean_theta = np.zeros(k), np.zeros(k)
        raw = np.zeros((k, 9))
        x_now, vx_now, step_time = np.zeros(k), np.zeros(k), np.zeros(k)
        for j, (env, res) in enumerate(zip(envs, results, strict=True)):
            if laws[j].pid is not None:
                env._pid_state.integral = res.pid_integral
            env.last_step = res
            sim = env.sim
            if res.ok:
                e = res.end
                why = env._unhealthy_apex_reason(e)
                raw[j] = e.y, e.x_dot, e.theta, e.theta_dot, res.mean_theta, tds[j], 0.0, 0.0, e.x
                x_dot[j] = e.x_dot
            else:
                why = res.reason
                x, y, th, vx, _, om = sim.tmodel.trunk_state(sim.data)
                raw[j] = y, vx, th, om, res.mean_theta, tds[j], 0.0, 0.0, x
            ok[j], healthy[j], failure[j], status[j] = res.ok, not why, why, res.status.value
            mean_theta[j] = res.mean_theta
            trunk = sim.tmodel.trunk_state(sim.data)
            x_now[j], vx_now[j] = trunk[0], trunk[3]
            step_time[j] = sim.time - t0[j]
            env._ended = bool(why)
        raw[:, 6:8] = decoded[:, 1:3]
        obs = self._observations(raw)
        for j, env in enumerate(envs):
            env._obs = obs[j].copy()

        cols = _Columns(idx)
        recorded = ok & record
        hip_work_pos = np.zeros(k)
        if recorded.any():
            done = np.flatnonzero(recorded)
            metrics = step_metrics_many([results[j] for j in done], STEP_INFO_METRICS)
            for key in STEP_INFO_METRICS:
                values = np.zeros(k)
                values[done] = [m[key] for m in metrics]
                cols.add(key, values, recorded)
            hip_work_pos[done] = [m["hip_work_pos"] for m in metrics]
        terms = kernels.step_rewards(ok, healthy, recorded, x_dot, mean_theta, hip_work_pos, self._constants)
        for name, values in zip(REWARD_TERMS, terms, strict=True):
            cols.add(name, values)
        reward = terms[0] + terms[1] + terms[2] + terms[3]
        cols.add("x_position", x_now)
        cols.add("x_velocity", vx_now)
        cols.add("status", status)
        cols.add("failure", failure)
        cols.add("step_time", step_time)
        cols.add("mean_theta", np.where(np.isfinite(mean_theta), mean_theta, 0.0))
        for j, name in enumerate(("theta_td", "r_vp", "theta_vp", "pid_weight")):
            cols.add(name, decoded[:, j].copy())
        return obs, reward, ~healthy, cols

    def _observations(self, raw: np.ndarray) -> np.ndarray:
        """Observations from rows (y, x_dot, theta, theta_dot, mean_theta, theta_td, r_vp, theta_vp, x): the
        single env's `_make_obs`, row by row."""
        first = self.envs[0]
        cols = [raw[:, :8], np.full((raw.shape[0], 1), first.target_speed)]
        if not first._exclude_x:
            cols.insert(0, raw[:, 8:9])
        return np.nan_to_num(np.concatenate(cols, axis=1), nan=0.0, posinf=1e6, neginf=-1e6)
