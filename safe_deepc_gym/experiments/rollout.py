"""One closed-loop episode of a controller on a ``SafeDeePC-*`` env (Algorithm 4's online loop).

Every experiment that drives an env with a controller runs the same loop::

    obs, info = env.reset(seed=seed);  policy.reset()
    until the output is in the target set (info["is_success"]), the env ends the episode or
    max_steps steps were taken:
        u = policy.predict(obs, output=y_t)          # timed: the controller's wall time
        obs, ..., info = env.step(u)
        policy.observe(u_applied, y_{t+1})           # the input the env applied, the new output

``u_applied`` is ``info["applied_action"]`` (the env's clipped input, or the velocity command
of :class:`~safe_deepc_gym.wrappers.quad_velocity_loop.QuadVelocityLoop`), the plant's input
``info["thrust"]`` when the env reports it (rotor thrusts, N), and the clearance
``info["clearance"]`` is the exact distance (m) of the position to the nearest obstacle.
:func:`run_closed_loop` records all of it in a :class:`Rollout`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from .._typing import FloatArray

__all__ = ["Policy", "Rollout", "run_closed_loop"]


class Policy(Protocol):
    """A controller in the closed loop: ``reset``, ``predict`` (SB3 style) and ``observe``."""

    def reset(self) -> None:
        """Start a new episode."""

    def predict(self, observation: Any, *, output: Any) -> tuple[Any, Any]:
        """The input for the measured output ``output``, and an SB3 state (ignored)."""

    def observe(self, u: Any, y: Any) -> None:
        """Record that ``u`` was applied and ``y`` measured next."""


@dataclass
class Rollout:
    """What one closed-loop episode measured (``steps`` inputs, ``steps + 1`` outputs)."""

    #: measured outputs ``y_0 .. y_steps`` (``info["output"]``), one row per time step
    outputs: FloatArray
    #: applied inputs ``u_0 .. u_{steps-1}`` (``info["applied_action"]``)
    inputs: FloatArray
    #: inputs as applied to the plant (``info["thrust"]`` when reported, else ``inputs``)
    plant_inputs: FloatArray
    #: exact clearance (m) at every output
    clearance: FloatArray
    #: wall time (s) of every ``predict`` call
    step_times: FloatArray
    #: the tracker's QP time per step (ms): ``1e3 (solve_time + setup_time)`` of its diagnostics
    solve_ms: list[float]
    #: the last output is in the target set
    reached: bool
    #: ``env.render()`` frames (``render=True`` only)
    frames: list[Any] = field(default_factory=list)

    @property
    def steps(self) -> int:
        """Number of control steps."""
        return int(self.inputs.shape[0])


def run_closed_loop(env: Any, policy: Policy, seed: int, *, max_steps: int | None = None,
                    render: bool = False) -> Rollout:
    """Run ``policy`` on ``env`` from ``env.reset(seed=seed)`` until success or the end.

    Parameters
    ----------
    env : gymnasium.Env
        A ``SafeDeePC-*`` env (its ``info`` carries ``output``, ``clearance``, ``is_success``).
    policy : Policy
        Reset after the env; ``predict(obs, output=info["output"])`` gives the action,
        ``observe(applied, info["output"])`` reports the transition. A tracker with
        ``last_diagnostics`` also gets its QP time recorded.
    seed : int
        Seed of the env's reset.
    max_steps : int, optional
        Step cap besides the env's own time limit.
    render : bool
        Record ``env.render()`` at the reset and after every step.

    Returns
    -------
    Rollout
    """
    obs, info = env.reset(seed=seed)
    policy.reset()
    ys = [np.asarray(info["output"], dtype=np.float64)]
    us: list[FloatArray] = []
    plant_u: list[FloatArray] = []
    clear = [float(info["clearance"])]
    frames = [env.render()] if render else []
    times: list[float] = []
    solve_ms: list[float] = []
    reached = bool(info.get("is_success", False))
    while not reached and (max_steps is None or len(us) < max_steps):
        t0 = time.perf_counter()
        action, _ = policy.predict(obs, output=info["output"])
        times.append(time.perf_counter() - t0)
        obs, _, terminated, truncated, info = env.step(action)
        applied = np.asarray(info.get("applied_action", action), dtype=np.float64)
        policy.observe(applied, info["output"])
        diag = getattr(policy, "last_diagnostics", None)
        if diag is not None:
            solve_ms.append(1e3 * float(diag.solve_time + diag.setup_time))
        us.append(applied)
        plant_u.append(np.asarray(info.get("thrust", applied), dtype=np.float64))
        ys.append(np.asarray(info["output"], dtype=np.float64))
        clear.append(float(info["clearance"]))
        if render:
            frames.append(env.render())
        reached = bool(info.get("is_success", False))
        if terminated or truncated:
            break
    n_u = int(env.action_space.shape[0])
    n_plant = int(env.unwrapped.input_set.A.shape[1])
    return Rollout(
        outputs=np.array(ys),
        inputs=np.array(us).reshape(-1, n_u) if us else np.zeros((0, n_u)),
        plant_inputs=np.array(plant_u) if plant_u else np.zeros((0, n_plant)),
        clearance=np.array(clear), step_times=np.array(times), solve_ms=solve_ms,
        reached=reached, frames=frames,
    )
