"""PPO-Lagrangian on stable-baselines3: PPO on ``r - lambda c`` with a learned multiplier.

The constrained-RL baseline of OmniSafe and Safety-Gymnasium (``PPOLag``): maximise the return
subject to the mean episodic cost ``J_c <= d`` (the cost limit) by the Lagrangian relaxation
``max_pi min_{lambda >= 0} J_r - lambda (J_c - d)``. After every rollout the multiplier takes
one step of gradient ascent on ``lambda (J_c - d)`` with the rollout's measured mean episodic
cost ``J_c`` (the sum of ``info["cost"]`` over each episode finished in the rollout) and is
projected onto ``[0, upper_bound]``; a rollout in which no episode finished leaves it unchanged.

Sources (the update rules are re-implemented here in numpy, not copied):

- OmniSafe 0.5 (Ji et al., *OmniSafe: An Infrastructure for Accelerating Safe Reinforcement
  Learning Research*, JMLR 2024), ``omnisafe/common/lagrange.py``: the loss
  ``-lambda (J_c - d)`` minimised by ``torch.optim.Adam`` (``lambda_lr = 0.035``,
  ``lagrangian_multiplier_init = 0.001`` in the ``PPOLag`` defaults), then
  ``lambda.clamp_(0, upper_bound)``. :class:`LagrangeMultiplier` with ``optimizer="adam"`` is
  that step (Adam's moments and bias correction), ``optimizer="sgd"`` the plain step
  ``lambda += lr (J_c - d)``.
- Stooke, Achiam, Abbeel, *Responsive Safety in Reinforcement Learning by PID Lagrangian
  Methods*, ICML 2020 (Algorithm 2; OmniSafe's ``common/pid_lagrange.py``):
  :class:`PIDLagrangeMultiplier`, ``lambda = max(0, K_p e_P + I + K_d max(0, D))`` with the
  integral ``I = max(0, I + K_i (J_c - d))``, the EMA-smoothed error ``e_P`` and the rise of the
  EMA-smoothed cost over ``d_delay`` updates ``D``.

How PPO sees the multiplier: reward shaping, :class:`CostShapedVecEnv` replaces each reward by
``(r - lambda c) / (1 + lambda)`` with the current ``lambda``. OmniSafe's ``PPOLag`` instead
shapes the advantages, ``(A_r - lambda A_c) / (1 + lambda)`` (``_compute_adv_surrogate``) with a
separate cost critic; since GAE is linear in the rewards, the two agree for a fixed ``lambda``
up to the error of the single critic fitted to the shaped return (here that critic lags a
changing ``lambda`` by a few updates). The ``1 / (1 + lambda)`` keeps the shaped reward bounded
as ``lambda`` grows. :class:`LagrangeCallback` updates the multiplier at the end of every
rollout, before PPO's update on that rollout (OmniSafe's order: the multiplier step precedes
the policy step of the epoch; the rollout's rewards were shaped with the previous ``lambda``,
OmniSafe's advantages with the new one) and logs ``lagrangian/lambda`` and
``lagrangian/ep_cost`` to the SB3 logger (tensorboard when the model has a ``tensorboard_log``
and tensorboard is installed); the same values are kept in ``multiplier.history``.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

__all__ = [
    "CostShapedVecEnv", "LagrangeCallback", "LagrangeMultiplier", "PIDLagrangeMultiplier",
    "ppo_lagrangian", "scaled_cost_limit",
]

#: Safety-Gymnasium's default cost limit (per episode of 1000 steps).
SAFETY_GYM_COST_LIMIT = 25.0
SAFETY_GYM_EPISODE_STEPS = 1000


def scaled_cost_limit(max_episode_steps: int, limit: float = SAFETY_GYM_COST_LIMIT,
                      episode_steps: int = SAFETY_GYM_EPISODE_STEPS) -> float:
    """Safety-Gymnasium's cost limit (25 per 1000-step episode) scaled to our episode length.

    The same cost *rate* (2.5 % of the steps) over ``max_episode_steps``: 7.5 for 300 steps.
    """
    if not (isinstance(max_episode_steps, int) and max_episode_steps >= 1):
        raise ValueError(f"max_episode_steps must be an int >= 1, got {max_episode_steps!r}")
    return float(limit) * max_episode_steps / float(episode_steps)


def _check(name: str, value: float, *, positive: bool = False) -> float:
    v = float(value)
    if not math.isfinite(v) or v < 0 or (positive and v == 0):
        need = "> 0" if positive else ">= 0"
        raise ValueError(f"{name} must be finite and {need}, got {value!r}")
    return v


class LagrangeMultiplier:
    """``lambda >= 0`` by projected gradient ascent on ``lambda (J_c - d)`` (OmniSafe's rule).

    Parameters
    ----------
    cost_limit : float
        ``d``, the allowed mean episodic cost (>= 0).
    lr : float
        Step size (OmniSafe's ``lambda_lr``, 0.035).
    init : float
        Initial ``lambda`` (OmniSafe: 0.001; values below 1e-5 are raised to 1e-5 as there).
    optimizer : {"adam", "sgd"}
        Adam on the loss ``-lambda (J_c - d)`` (OmniSafe's default; steps of about ``lr``
        whatever the size of the violation) or the plain step ``lambda += lr (J_c - d)``.
    upper_bound : float, optional
        Largest ``lambda`` (None: unbounded, OmniSafe's default).
    """

    def __init__(self, cost_limit: float, *, lr: float = 0.035, init: float = 0.001,
                 optimizer: str = "adam", upper_bound: float | None = None) -> None:
        self.cost_limit = _check("cost_limit", cost_limit)
        self.lr = _check("lr", lr, positive=True)
        if optimizer not in ("adam", "sgd"):
            raise ValueError(f"optimizer must be 'adam' or 'sgd', got {optimizer!r}")
        self.optimizer = optimizer
        self.upper_bound = (math.inf if upper_bound is None
                            else _check("upper_bound", upper_bound, positive=True))
        self.value = min(max(_check("init", init), 1e-5), self.upper_bound)
        self._m = self._v = 0.0
        self._t = 0
        self.history: list[dict[str, float]] = []

    def update(self, mean_episode_cost: float, timestep: int = 0) -> float:
        """One ascent step from the measured mean episodic cost; returns the new ``lambda``."""
        jc = float(mean_episode_cost)
        if not math.isfinite(jc) or jc < 0:
            raise ValueError(f"mean_episode_cost must be finite and >= 0, got {mean_episode_cost}")
        grad = jc - self.cost_limit  # d/d lambda of lambda (J_c - d), ascended
        if self.optimizer == "sgd":
            step = self.lr * grad
        else:  # Adam (torch's defaults: betas 0.9, 0.999, eps 1e-8) on the loss -lambda * grad
            b1, b2, eps = 0.9, 0.999, 1e-8
            self._t += 1
            self._m = b1 * self._m + (1 - b1) * grad
            self._v = b2 * self._v + (1 - b2) * grad * grad
            m_hat = self._m / (1 - b1 ** self._t)
            v_hat = self._v / (1 - b2 ** self._t)
            step = self.lr * m_hat / (math.sqrt(v_hat) + eps)
        self.value = min(max(self.value + step, 0.0), self.upper_bound)
        self.history.append({"timestep": int(timestep), "lambda": self.value, "ep_cost": jc})
        return self.value


class PIDLagrangeMultiplier:
    """PID-Lagrangian multiplier (Stooke et al. 2020, Algorithm 2).

    ``lambda = max(0, K_p e_P + I + K_d max(0, D))``, capped at ``upper_bound``: ``I`` integrates
    ``K_i (J_c - d)`` (kept >= 0), ``e_P`` is the EMA (``ema_alpha_p``) of ``J_c - d`` and ``D``
    the rise of the EMA (``ema_alpha_d``) of ``J_c`` over the last ``d_delay`` updates.
    ``K_p = K_d = 0`` is the plain Lagrangian (integral control) with step ``K_i``.

    Parameters
    ----------
    cost_limit : float
    kp, ki, kd : float
        Gains (>= 0; OmniSafe's CPPOPID defaults: 0.1, 0.01, 0.01).
    init : float
        Initial integral ``I`` (and ``lambda``).
    d_delay : int
        Updates over which the derivative is taken (>= 1).
    ema_alpha_p, ema_alpha_d : float
        EMA weights of the old value, in [0, 1).
    upper_bound : float, optional
    """

    def __init__(self, cost_limit: float, *, kp: float = 0.1, ki: float = 0.01,
                 kd: float = 0.01, init: float = 0.001, d_delay: int = 10,
                 ema_alpha_p: float = 0.95, ema_alpha_d: float = 0.95,
                 upper_bound: float | None = None) -> None:
        self.cost_limit = _check("cost_limit", cost_limit)
        self.kp, self.ki, self.kd = _check("kp", kp), _check("ki", ki), _check("kd", kd)
        if not (isinstance(d_delay, int) and d_delay >= 1):
            raise ValueError(f"d_delay must be an int >= 1, got {d_delay!r}")
        for name, a in (("ema_alpha_p", ema_alpha_p), ("ema_alpha_d", ema_alpha_d)):
            if not 0.0 <= float(a) < 1.0:
                raise ValueError(f"{name} must be in [0, 1), got {a!r}")
        self.alpha_p, self.alpha_d = float(ema_alpha_p), float(ema_alpha_d)
        self.upper_bound = (math.inf if upper_bound is None
                            else _check("upper_bound", upper_bound, positive=True))
        self.integral = _check("init", init)
        self.value = min(self.integral, self.upper_bound)
        self._e_p = 0.0
        self._cost_ema = 0.0
        self._past: deque[float] = deque([0.0], maxlen=d_delay)
        self.history: list[dict[str, float]] = []

    def update(self, mean_episode_cost: float, timestep: int = 0) -> float:
        """One PID step from the measured mean episodic cost; returns the new ``lambda``."""
        jc = float(mean_episode_cost)
        if not math.isfinite(jc) or jc < 0:
            raise ValueError(f"mean_episode_cost must be finite and >= 0, got {mean_episode_cost}")
        err = jc - self.cost_limit
        self.integral = max(0.0, self.integral + self.ki * err)
        self._e_p = self.alpha_p * self._e_p + (1 - self.alpha_p) * err
        self._cost_ema = self.alpha_d * self._cost_ema + (1 - self.alpha_d) * jc
        rise = max(0.0, self._cost_ema - self._past[0])
        self._past.append(self._cost_ema)
        self.value = min(max(0.0, self.kp * self._e_p + self.integral + self.kd * rise),
                         self.upper_bound)
        self.history.append({"timestep": int(timestep), "lambda": self.value, "ep_cost": jc})
        return self.value


Multiplier = LagrangeMultiplier | PIDLagrangeMultiplier


def _need_sb3() -> None:
    try:
        import stable_baselines3  # noqa: F401
    except ImportError as e:  # the optional extra
        raise ImportError("PPO-Lagrangian needs stable-baselines3: pip install "
                          "'safe_deepc_gym[rl]'") from e


def _shaped_venv_class() -> type:
    _need_sb3()
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class _CostShapedVecEnv(VecEnvWrapper):  # type: ignore[misc]
        """Rewards ``(r - lambda c) / (1 + lambda)`` with ``c = info["cost"]``.

        The unshaped reward is kept in ``info["unshaped_reward"]``.
        """

        def __init__(self, venv: Any, multiplier: Multiplier) -> None:
            super().__init__(venv)
            self.multiplier = multiplier

        def reset(self) -> Any:
            return self.venv.reset()

        def step_wait(self) -> Any:
            obs, rewards, dones, infos = self.venv.step_wait()
            lam = float(self.multiplier.value)
            costs = np.array([float(i.get("cost", 0.0)) for i in infos], dtype=np.float64)
            for i, info in enumerate(infos):
                info["unshaped_reward"] = float(rewards[i])
            shaped = (np.asarray(rewards, dtype=np.float64) - lam * costs) / (1.0 + lam)
            return obs, shaped.astype(np.float32), dones, infos

    return _CostShapedVecEnv


def CostShapedVecEnv(venv: Any, multiplier: Multiplier) -> Any:  # noqa: N802 - a class factory
    """Wrap an SB3 ``VecEnv`` so its rewards are ``(r - lambda c) / (1 + lambda)``."""
    return _shaped_venv_class()(venv, multiplier)


def LagrangeCallback(multiplier: Multiplier) -> Any:  # noqa: N802 - a class factory
    """An SB3 callback: sums ``info["cost"]`` per episode, updates ``lambda`` per rollout.

    Logs ``lagrangian/lambda`` and ``lagrangian/ep_cost`` (mean episodic cost of the episodes
    finished in the rollout) to the model's logger.
    """
    _need_sb3()
    from stable_baselines3.common.callbacks import BaseCallback

    class _LagrangeCallback(BaseCallback):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__()
            self.multiplier = multiplier
            self._running = np.zeros(0)
            self._finished: list[float] = []

        def _on_training_start(self) -> None:
            self._running = np.zeros(self.training_env.num_envs)

        def _on_step(self) -> bool:
            infos, dones = self.locals["infos"], self.locals["dones"]
            for i, info in enumerate(infos):
                self._running[i] += float(info.get("cost", 0.0))
                if dones[i]:
                    self._finished.append(float(self._running[i]))
                    self._running[i] = 0.0
            return True

        def _on_rollout_end(self) -> None:
            if self._finished:
                jc = float(np.mean(self._finished))
                self.multiplier.update(jc, self.num_timesteps)
                self.logger.record("lagrangian/ep_cost", jc)
                self._finished = []
            self.logger.record("lagrangian/lambda", float(self.multiplier.value))

    return _LagrangeCallback()


def ppo_lagrangian(env: Any, multiplier: Multiplier, *, seed: int | None = None,
                   tensorboard_log: str | None = None, **ppo_kwargs: Any) -> tuple[Any, Any]:
    """An SB3 ``PPO`` on the cost-shaped ``env`` and the callback that drives ``multiplier``.

    Parameters
    ----------
    env : gymnasium.Env or list of callables
        Gives ``info["cost"]`` per step (the ``SafeDeePC-*`` envs, shielded or not); a list of
        env factories runs them side by side (an SB3 ``DummyVecEnv``).
    multiplier : LagrangeMultiplier or PIDLagrangeMultiplier
    seed : int, optional
    tensorboard_log : str, optional
        Passed to PPO (ignored with a warning-free fallback when tensorboard is missing).
    **ppo_kwargs
        ``stable_baselines3.PPO`` arguments (``n_steps``, ``batch_size``, ...).

    Returns
    -------
    (PPO, BaseCallback)
        Train with ``model.learn(total_timesteps, callback=[callback, ...])``.
    """
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    if tensorboard_log is not None:
        try:
            import tensorboard  # noqa: F401
        except ImportError:
            tensorboard_log = None
    fns = env if isinstance(env, list) else [lambda: env]
    inner = DummyVecEnv(fns)
    if seed is not None:
        inner.seed(seed)
    venv = CostShapedVecEnv(inner, multiplier)
    model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0,
                tensorboard_log=tensorboard_log, **ppo_kwargs)
    return model, LagrangeCallback(multiplier)
