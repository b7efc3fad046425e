"""Tuned per-environment profiles: the data length, horizons, set shape and tracker options.

A profile is what the demo, the reproduction and the comparisons use for an env id; the
measurements behind every choice are in ``docs/online.md``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "DEMO_SETTINGS",
    "QUAD_MODES",
    "QUAD_NOISY_SETTINGS",
    "QUAD_VELOCITY_SETTINGS",
    "demo_settings",
]

#: Settings per environment id: data length and DeePC horizons from the paper, plus the tracker
#: options chosen per env (docs/online.md has the measurements behind every choice).
#: Mecanum: Sec. 7.3 (T_ini = 20, N = 10, T = 200, robust ROPT (12)) with Remark 5.2's tracking
#: terms Q = 30 I, R = 0.5 I (the weights of Sec. 6.2), lambda_g = 0.1, lambda_sigma = 1e4,
#: translation-invariant (re-centred) position outputs, box safe sets (13 sets; the paper's
#: homothetic sets are 50 thin copies of the workspace on which the noisy closed loop needs
#: ~280 steps and grazes d_min), planned with a 1 cm planning margin (``plan_margin``: the sets
#: keep d_min + 1 cm from the obstacles; min clearance over seeds 0-9: 0.2692 m instead of
#: 0.2505 m without it, 96 instead of 89 steps) and a 2 cm tightening against the 5 mm
#: measurement noise.
#: Workspace2D: Example 2.3 (point robot, noise-free, OPT (11)) on the paper's homothetic sets.
#: Quadcopter: Sec. 6.1 (T_ini = 10, N = 10, T = 246, OPT (11)) directly on the four rotor
#: thrusts (the env's own action, U = [0, 2.4525]^4 N) with the full 12-state output: data
#: collected around hover with a position-hold pre-controller (data collection only), Remark 5.2
#: terms Q = 1000 I on the position, R = I on ``u - u_hover`` (``u_ref`` = the hover thrust),
#: damping weights ``Q_other`` on velocities (20), attitudes (30) and rates (1) towards the
#: equilibrium 0, a 0.5 m ``lookahead`` of the Q term, box sets, least-squares predictor (works
#: on the linear and the nonlinear dynamics). ``quad_mode="velocity"``
#: (:data:`QUAD_VELOCITY_SETTINGS`) is the earlier DeePC-over-a-PD-velocity-loop variant; with
#: measurement noise :func:`run_demo` uses :data:`QUAD_NOISY_SETTINGS` (these are noise-free).
DEMO_SETTINGS: dict[str, dict[str, Any]] = {
    "SafeDeePC-Mecanum-v0": dict(
        T=200, T_ini=20, N=10, robust=True, max_steps=600, set_shape="box", plan_margin=0.01,
        tracker=dict(Q=30.0, R=0.5, lambda_g=0.1, lambda_sigma=1e4, output_margin=0.02,
                     relative_outputs=True, solver="daqp"),
    ),
    "SafeDeePC-Workspace2D-v0": dict(
        T=200, T_ini=4, N=10, robust=False, max_steps=800, set_shape="homothety",
        tracker=dict(Q=30.0, R=0.5, solver="daqp"),
    ),
    "SafeDeePC-Quadcopter-v0": dict(
        T=246, T_ini=10, N=10, robust=False, max_steps=3000, set_shape="box",
        quad_mode="thrust", n_x=12, dither=0.3, hold_gain=1.0,
        tracker=dict(Q=1000.0, R=1.0, Q_other=[20.0] * 3 + [30.0] * 3 + [1.0] * 3,
                     lookahead=0.5, predictor="least_squares", relative_outputs=True,
                     solver="daqp"),
    ),
}

#: ``run_demo("SafeDeePC-Quadcopter-v0", quad_mode="velocity")``: DeePC commands velocities of
#: the hand-tuned PD loop :class:`QuadVelocityLoop` (which computes the thrusts); the previous
#: default (docs/online.md).
QUAD_VELOCITY_SETTINGS: dict[str, Any] = dict(
    T=246, T_ini=10, N=10, robust=False, max_steps=3000, set_shape="box",
    quad_mode="velocity", velocity_loop=True, n_x=12,
    tracker=dict(Q=30.0, R=1e-3, lambda_g=1e-3, predictor="least_squares",
                 relative_outputs=True, solver="active_set"),
)

#: The quadcopter modes of :func:`run_demo` (``quad_mode``).
QUAD_MODES: tuple[str, ...] = ("thrust", "velocity")

#: ``run_demo("SafeDeePC-Quadcopter-v0", env_kwargs={"measurement_noise_std": s})`` with ``s > 0``
#: (thrust mode): the noisy-measurement variant of the thrust-level settings, picked by
#: :func:`demo_settings` (docs/online.md, "Nonlinear quadcopter dynamics", has the measurements).
#: Four changes to :data:`DEMO_SETTINGS` ``["SafeDeePC-Quadcopter-v0"]``, all data-only:
#: T = 3000 samples instead of the paper's 246 (a deviation from Sec. 6.1: with 200 regressors
#: ``[u_ini; y_ini; u]`` and 226 Hankel columns the least-squares predictor interpolates the
#: noise; more columns average it out), the full-range dither 1.0 (uniform thrusts in U around
#: the hold, about 3.5x the signal RMS of dither 0.3; the drone stays within 0.23 m and 0.22 rad
#: of hover during the 30 s of data), a 6 cm ``output_margin`` and the attitude damping 100
#: instead of 30. Measured (linear): 1 mm noise 30/30 seeds reached and safe, 0 fallbacks; 5 mm
#: 19/20 reached, 20/20 safe (the other hovers); 0.1 mm 10/10; noise-free it also flies (1337
#: steps). Nonlinear dynamics: 1 mm 10/10 seeds, 5 mm 8/10 with two crashes (not solved).
QUAD_NOISY_SETTINGS: dict[str, Any] = dict(
    T=3000, T_ini=10, N=10, robust=False, max_steps=3000, set_shape="box",
    quad_mode="thrust", n_x=12, dither=1.0, hold_gain=1.0,
    tracker=dict(Q=1000.0, R=1.0, Q_other=[20.0] * 3 + [100.0] * 3 + [1.0] * 3,
                 lookahead=0.5, output_margin=0.06, predictor="least_squares",
                 relative_outputs=True, solver="daqp"),
)


def demo_settings(env_id: str, quad_mode: str | None = None,
                  measurement_noise_std: float = 0.0,
                  noise_settings: bool | None = None) -> dict[str, Any]:
    """The settings :func:`run_demo` uses for ``env_id`` (an entry of :data:`DEMO_SETTINGS`).

    Parameters
    ----------
    env_id : str
        A key of :data:`DEMO_SETTINGS`.
    quad_mode : {"thrust", "velocity"}, optional
        Quadcopter only; "velocity" gives :data:`QUAD_VELOCITY_SETTINGS`.
    measurement_noise_std : float
        The env's measurement noise; quadcopter thrust mode with a value > 0 gives
        :data:`QUAD_NOISY_SETTINGS` (unless ``noise_settings`` says otherwise).
    noise_settings : bool, optional
        Force (True) or refuse (False) :data:`QUAD_NOISY_SETTINGS` in quadcopter thrust mode;
        ``None`` (default): by the noise level.

    Returns
    -------
    dict
        The settings (not a copy: do not modify).
    """
    if env_id not in DEMO_SETTINGS:
        raise ValueError(f"no demo settings for {env_id!r}; choose one of {sorted(DEMO_SETTINGS)}")
    cfg = DEMO_SETTINGS[env_id]
    if quad_mode is not None:
        if "quad_mode" not in cfg:
            raise ValueError(f"quad_mode is for the quadcopter only, not {env_id!r}")
        if quad_mode not in QUAD_MODES:
            raise ValueError(f"quad_mode must be one of {list(QUAD_MODES)}, got {quad_mode!r}")
        if quad_mode == "velocity":
            return QUAD_VELOCITY_SETTINGS
    if noise_settings is not None and "quad_mode" not in cfg:
        raise ValueError(f"noise_settings is for the quadcopter only, not {env_id!r}")
    noise = float(measurement_noise_std)
    if not (np.isfinite(noise) and noise >= 0.0):
        raise ValueError(f"measurement_noise_std must be finite and >= 0, got {noise}")
    if cfg.get("quad_mode") == "thrust":
        use = noise > 0.0 if noise_settings is None else bool(noise_settings)
        if use:
            return QUAD_NOISY_SETTINGS
    return cfg
