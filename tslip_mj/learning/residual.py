"""What the learned policy controls: a residual on the designed controller's touch-down angle, seen through a
terrain sensor.

`DesignedResidual` wraps a vector env of `TSLIPStepEnv`s (the batched `TSLIPStepVectorEnv`, or Gymnasium's
`SyncVectorEnv` of the single envs: the same bits). At every apex each sub-environment's designed controller
(`tslip_mj.envs.policies.PaperPolicy`, the paper's two-phase controller designed for the env's condition)
decides the step: touch-down angle, virtual point and PID weight. The policy's one action entry r in [-1, 1]
adds r * `max_residual` to that touch-down angle; everything else is the designed controller's. With r = 0 the
env receives exactly the designed controller's actions (tested), so the designed controller is the zero policy of
this env and both are evaluated on the same seeds and terrains.

The reward is the env's own (`TSLIPStepEnv`'s reward, unchanged). The observation (float32, `FEATURES`) is the
apex state scaled to order one, the designed controller's action and, as a terrain sensor that the designed
controller does not have, the next ground edges ahead of the CoM (distance and height change):

| Num | Feature | Scaling |
|-----|---------|---------|
| 0 | apex CoM height above the ground under it, minus the start's apex height | / 0.05 m |
| 1 | apex speed minus the target speed | / 0.5 m/s |
| 2 | apex pitch minus theta_des | / 0.1 rad |
| 3 | apex pitch rate | / 1 rad/s |
| 4 | mean pitch of the last step minus theta_des | / 0.1 rad |
| 5 | last touch-down angle minus the start's | / 0.1 rad |
| 6-9 | the designed controller's action (touch-down angle, r_VP, theta_VP, PID weight) | action units |
| 10 + 2k | distance from the CoM to the k-th ground edge ahead (k < `edges_seen`), at most 4 m | (d - 1 m) / 1 m |
| 11 + 2k | that edge's height change | / 0.02 m |

Autoreset: the wrapped env must not autoreset (``autoreset_mode=AutoresetMode.DISABLED``); the wrapper resets an
ended sub-environment in the step that ended it (its own ``metadata["autoreset_mode"]`` is
``AutoresetMode.SAME_STEP``), after taking the features of its last apex (``info["final_obs"]``, with
``info["_final_obs"]``), and its designed controller starts again. ``info`` is the wrapped env's step info for
every sub-environment (for an ended one, that of its last step).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv, VectorWrapper
from gymnasium.vector.utils import batch_space

from ..analysis.control_design import start_state
from ..controllers.two_phase import TwoPhaseParams
from ..controllers.validation import check_int, check_range
from ..envs.policies import PaperPolicy, designed_controller
from ..envs.step import TSLIPStepEnv

EDGE_RANGE = 4.0  # m: edges further ahead than this are not seen (their distance reads EDGE_RANGE)
FEATURES = ("height", "speed", "pitch", "pitch_rate", "mean_pitch", "theta_td", "a_td", "a_rvp", "a_thvp", "a_pid")


def sub_envs_of(venv: VectorEnv) -> list[TSLIPStepEnv]:
    """The single `TSLIPStepEnv`s of a vector env (the batched one's, or a SyncVectorEnv's unwrapped envs)."""
    envs = [getattr(e, "unwrapped", e) for e in getattr(venv.unwrapped, "envs", [])]
    if len(envs) != venv.num_envs or not all(isinstance(e, TSLIPStepEnv) for e in envs):
        raise ValueError(f"{type(venv.unwrapped).__name__} does not hold {venv.num_envs} TSLIPStepEnv sub-envs")
    return envs


def edges_ahead(env: TSLIPStepEnv, k: int) -> np.ndarray:
    """(k, 2): distance (m, at most EDGE_RANGE) from the CoM to each of the next k ground edges ahead of it and
    the edge's height change (m); edges not there read (EDGE_RANGE, 0)."""
    sim = env.sim
    x = float(sim.data.qpos[sim.tmodel.ids.qx])
    edges, heights = np.asarray(sim.terrain.edges), np.asarray(sim.terrain.heights)
    out = np.zeros((k, 2))
    out[:, 0] = EDGE_RANGE
    i = int(np.searchsorted(edges, x, side="right"))
    level = heights[i - 1] if i > 0 else 0.0
    for j in range(k):
        if i + j >= edges.size or edges[i + j] - x > EDGE_RANGE:
            break
        out[j] = edges[i + j] - x, heights[i + j] - level
        level = heights[i + j]
    return out


class DesignedResidual(VectorWrapper):
    """The designed controller plus a learned residual on its touch-down angle (see the module docstring).

    Args:
        env: a vector env of `TSLIPStepEnv`s that autoresets in the same step.
        design: the designed controller's settings (None: designed for the sub-envs' condition, cached in the
            process: `tslip_mj.envs.policies.designed_controller`).
        max_residual: rad, the touch-down angle change at action 1.
        edges_seen: ground edges ahead in the observation.
    """

    def __init__(
        self,
        env: VectorEnv,
        design: TwoPhaseParams | None = None,
        max_residual: float = math.radians(8.0),
        edges_seen: int = 2,
    ) -> None:
        super().__init__(env)
        if env.metadata.get("autoreset_mode") is not AutoresetMode.DISABLED:
            raise ValueError("DesignedResidual needs a vector env with autoreset_mode=AutoresetMode.DISABLED")
        self.metadata = {**env.metadata, "autoreset_mode": AutoresetMode.SAME_STEP}
        self.sub_envs = sub_envs_of(env)
        first = self.sub_envs[0]
        if design is None:
            s = first.sim
            design = designed_controller(s.params, first.target_speed, 0.0, first.theta_des, s.config)
        self.design = design
        self.policies = [PaperPolicy(e, design=design) for e in self.sub_envs]
        self.max_residual = check_range("max_residual", max_residual, 0.0, math.radians(30.0), "rad")
        self.edges_seen = check_int("edges_seen", edges_seen, 0, 16)
        lo, hi = first.ranges[0]
        self._residual_scale = self.max_residual / (0.5 * (hi - lo))  # action units per unit residual
        apex, theta_td = start_state(first.sim.params, first.target_speed, first.theta_des)
        self._ref = (apex.y, first.target_speed, first.theta_des, 0.0, first.theta_des, theta_td)
        n_feat = len(FEATURES) + 2 * self.edges_seen
        self.single_observation_space = spaces.Box(-np.inf, np.inf, shape=(n_feat,), dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._designed = np.zeros((self.num_envs, 4))

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        for i, p in enumerate(self.policies):
            p.reset()
            self._designed[i] = p(obs[i])
        return self.features(obs), info

    def step(self, actions):
        actions = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, 1)
        obs, rewards, terminated, truncated, info = self.env.step(self.env_actions(actions))
        ended = terminated | truncated
        for i in np.flatnonzero(~ended):  # the designed controller's decision at the new apex
            self._designed[i] = self.policies[i](obs[i])
        features = self.features(obs)
        if ended.any():
            final = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(ended):
                final[i] = features[i]
            info = {**info, "final_obs": final, "_final_obs": ended.copy()}
            obs, _ = self.env.reset(options={"reset_mask": ended})
            for i in np.flatnonzero(ended):  # a new episode: the designed controller starts again
                self.policies[i].reset()
                self._designed[i] = self.policies[i](obs[i])
            features = self.features(obs)
        return features, rewards, terminated, truncated, info

    def env_actions(self, residual: np.ndarray) -> np.ndarray:
        """The wrapped env's actions: the designed controller's, with the residual added to the touch-down angle."""
        combined = self._designed.copy()
        r = np.clip(np.asarray(residual, dtype=np.float64)[:, 0], -1.0, 1.0)
        combined[:, 0] = np.clip(combined[:, 0] + self._residual_scale * r, -1.0, 1.0)
        return combined

    @property
    def designed_actions(self) -> np.ndarray:
        """The designed controller's actions at the current apexes (what a zero residual sends)."""
        return self._designed.copy()

    def features(self, obs: np.ndarray) -> np.ndarray:
        """The policy's observation (module docstring) from the wrapped env's observations."""
        first = self.sub_envs[0]
        names = first.named_observation(obs[0]).keys()
        col = {n: j for j, n in enumerate(names)}
        y0, v0, th0, _, mth0, td0 = self._ref
        ground = np.array([e.sim.ground_height(float(e.sim.data.qpos[e.sim.tmodel.ids.qx])) for e in self.sub_envs])
        out = np.zeros((self.num_envs, self.single_observation_space.shape[0]), dtype=np.float32)
        out[:, 0] = (obs[:, col["y"]] - ground - y0) / 0.05
        out[:, 1] = (obs[:, col["x_dot"]] - v0) / 0.5
        out[:, 2] = (obs[:, col["theta"]] - th0) / 0.1
        out[:, 3] = obs[:, col["theta_dot"]]
        out[:, 4] = (obs[:, col["mean_theta"]] - mth0) / 0.1
        out[:, 5] = (obs[:, col["theta_td"]] - td0) / 0.1
        out[:, 6:10] = self._designed
        if self.edges_seen:
            seen = np.stack([edges_ahead(env, self.edges_seen) for env in self.sub_envs])
            out[:, 10::2] = seen[:, :, 0] - 1.0
            out[:, 11::2] = seen[:, :, 1] / 0.02
        return np.clip(out, -10.0, 10.0)

    def close(self, **kwargs: Any) -> None:
        self.env.close(**kwargs)
