"""The paper's experiments, each behind a script of ``scripts/``.

``demo`` runs Algorithm 4 end to end, ``reproduction`` Table 1 and the paper's other scenes,
``shape_comparison`` the safe-set shapes in closed loop and ``ppo_study`` the safe-RL comparison
(PPO, PPO-Lagrangian, the shield, the DeePC policy; ``scripts/compare_ppo.py``); ``rollout`` is
the closed loop they share.
"""
