"""Tuned per-environment profiles: the data length, horizons, set shape and tracker options.

A profile is what the demo, the reproduction and the comparisons use for an env id; the
measurements behind the choices are in ``docs/online.md`` and ``docs/dev/notes_lower.md``.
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

#: Settings per environment id: data length ``T``, horizons ``T_ini`` and ``N``, ``robust``
#: (ROPT (12), else OPT (11)), the step budget, the safe-set shape and the tracker options.
#: Mecanum: Sec. 7.3 (T_ini = 20, N = 10, T = 200, ROPT) with Remark 5.2's tracking terms
#: Q = 30 I, R = 0.5 I, lambda_g = 0.1, lambda_sigma = 1e4, re-centred position outputs, box
#: safe sets planned 1 cm further from the obstacles (``plan_margin``); the output tightening
#: (formerly a hand-set 2 cm), ``lambda_g``, ``lambda_sigma``, the rank and the data length are
#: chosen from the data by ``DeePCTracker.from_env`` (``docs/self_configuring.md``), starting at
#: these values. Both ground robots use the least-squares predictor (``predictor=
#: "least_squares"``): its held-out error, which sets the tightening, is the error of the
#: closed loop. With (12)'s free slack ``sigma`` the optimiser bends the predicted trajectory
#: into the set instead (2.7 mm past ``d_min`` on noise-free Workspace2D scenes, and stalls of
#: the mecanum at 10 mm noise; ``docs/self_configuring.md``).
#: Workspace2D: the mecanum's ROPT tracker (T_ini = 20, re-centred outputs, Remark 5.2 terms)
#: on box sets (the paper's homothetic sets on scenes with rotated obstacles). The paper's
#: Example 2.3 setting (OPT, T_ini = 4, homothetic sets) stalled under 5-10 mm noise (0/7 and
#: 2/7 reached); ``docs/self_configuring.md``.
#: Quadcopter: Sec. 6.1 (T_ini = 10, N = 10, T = 246, OPT) on the four rotor thrusts with the
#: 12-state output; data around hover under a position hold (``hold_gain``, data collection
#: only) with dither 0.3 (a fraction of ``U``'s half-width, 0.368 N in either action units);
#: Q = 1000 I on the position, R = I per N^2 on ``u - u_hover`` (the thrusts in N, as the paper;
#: ``from_env`` puts it in the env's action units: ``R s^2`` with ``s = T_max / 2`` = 1.22625 N
#: per unit of the default ``normalize_actions=True``, so both units solve the same QP), damping
#: ``Q_other`` on velocities (30), attitudes (30) and rates (1), a 0.5 m ``lookahead``, box sets,
#: least-squares predictor. The velocity damping keeps the flight near the hover the data were
#: taken at: with 20 (median top speed 1.0 m/s) the nonlinear model braked at a set's face with a
#: tilt the linear predictor does not know, and under 1 mm noise crashed on 3 of 21 scenes; with
#: 30 (median top speed 0.7 m/s) it reaches on all 21, and flights take ~1.4x the steps
#: (``docs/self_configuring.md``).
DEMO_SETTINGS: dict[str, dict[str, Any]] = {
    "SafeDeePC-Mecanum-v0": dict(
        T=200, T_ini=20, N=10, robust=True, max_steps=600, set_shape="box", plan_margin=0.01,
        tracker=dict(Q=30.0, R=0.5, lambda_g=0.1, lambda_sigma=1e4, predictor="least_squares",
                     relative_outputs=True, solver="daqp"),
    ),
    "SafeDeePC-Workspace2D-v0": dict(
        T=200, T_ini=20, N=10, robust=True, max_steps=800, set_shape="box",
        tracker=dict(Q=30.0, R=0.5, lambda_g=0.1, lambda_sigma=1e4, predictor="least_squares",
                     relative_outputs=True, solver="daqp"),
    ),
    "SafeDeePC-Quadcopter-v0": dict(
        T=246, T_ini=10, N=10, robust=False, max_steps=3000, set_shape="box",
        quad_mode="thrust", n_x=12, dither=0.3, hold_gain=1.0,
        tracker=dict(Q=1000.0, R=1.0, Q_other=[30.0] * 3 + [30.0] * 3 + [1.0] * 3,
                     lookahead=0.5, predictor="least_squares", relative_outputs=True,
                     solver="daqp"),
    ),
}

#: ``run_demo("SafeDeePC-Quadcopter-v0", quad_mode="velocity")``: DeePC commands velocities of
#: the hand-tuned PD loop :class:`QuadVelocityLoop` (which computes the thrusts).
QUAD_VELOCITY_SETTINGS: dict[str, Any] = dict(
    T=246, T_ini=10, N=10, robust=False, max_steps=3000, set_shape="box",
    quad_mode="velocity", velocity_loop=True, n_x=12,
    tracker=dict(Q=30.0, R=1e-3, lambda_g=1e-3, predictor="least_squares",
                 relative_outputs=True, solver="active_set"),
)

#: The quadcopter modes of :func:`run_demo` (``quad_mode``).
QUAD_MODES: tuple[str, ...] = ("thrust", "velocity")

#: ``run_demo("SafeDeePC-Quadcopter-v0", env_kwargs={"measurement_noise_std": s})`` with ``s > 0``
#: (thrust mode), picked by :func:`demo_settings`: the quadcopter entry of
#: :data:`DEMO_SETTINGS` with T = 3000 samples (more than the paper's 246), dither 1.0, a 6 cm
#: ``output_margin`` and attitude damping 100 (R per N^2, as in :data:`DEMO_SETTINGS`).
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
