"""The tracker's plan: its sets, references, tightening and switcher, and taking a new plan.

:class:`TrackerPlan` is a base of :class:`~safe_deepc_gym.control.DeePCTracker`. The tracker
installs its plan once at construction; :meth:`TrackerPlan.set_plan` installs another one in
the middle of an episode (e.g. the chain :meth:`~safe_deepc_gym.planning.SafeSetPlan.update`
repaired after an obstacle appeared): the sets' QP rows are rebuilt from the same data, the
input/output history is kept, the active set is found again from the next output (Algorithm
4's switching over the new chain) and the fallback restarts from a stop.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from safe_deepc_gym.control.config import TrackerConfig
from safe_deepc_gym.control.fallback import FallbackChain
from safe_deepc_gym.control.switching import SetSwitcher
from safe_deepc_gym.control.tightening import tighten_sets
from safe_deepc_gym.control.tracking_setup import resolve_setup
from safe_deepc_gym.data.iodata import IOData

__all__ = ["TrackerPlan"]


class TrackerPlan:
    """Install a plan (construction) and take a new one (:meth:`set_plan`); a tracker base."""

    config: TrackerConfig
    data: IOData
    fallback: FallbackChain
    n_u: int
    n_y: int

    def _build(self, data: IOData) -> None:  # pragma: no cover - the tracker's
        raise NotImplementedError

    def _install_plan(self, plan: Any) -> None:
        """Sets, references, output tightening and the set switcher of ``plan``."""
        c = self.config
        s = self.setup = resolve_setup(c, plan, self.n_u, self.n_y)
        self.n_sets, self.n_pos, self.output_indices = len(s.sets), s.n_pos, s.output_indices
        self._pos = np.array(s.output_indices, dtype=int)  # y -> the position components
        ix = [int(i) for i in s.output_indices]  # adjacent components: a slice (its copy)
        self._pos_slice = slice(ix[0], ix[-1] + 1) if ix and ix == list(
            range(ix[0], ix[-1] + 1)) else None
        self.stop_input, self.u_ref = s.stop_input, s.u_ref
        self.other_outputs, self.y_other_ref = s.other_outputs, s.y_other_ref
        ts = self.tightened = tighten_sets(s.sets, s.references, c.output_margin,
                                           c.final_approach)
        self.margins, self.facet_weights = ts.margins, ts.facet_weights
        self.references, self.qp_references = ts.references, ts.qp_references
        self._qp_ref_lists: list[list[float]] = ts.qp_references.tolist()  # the stall's distance
        self.final_approach_active = ts.final_approach_active
        self.switcher = SetSwitcher(ts.switch_sets, c.set_tol)
        self.plan = plan

    def set_plan(self, plan: Any) -> None:
        """Continue on ``plan`` (same robot and data); see the module docstring.

        Parameters
        ----------
        plan : SafeSetPlan or object with ``sets`` and ``references``
            E.g. ``tracker.plan.update(scene, start=y)``.

        Raises
        ------
        TrackerConfigError
            For an inconsistent plan (the tracker keeps its previous one).
        """
        old = (self.setup, self.tightened, self.switcher, self.plan)
        try:
            self._install_plan(plan)
        except Exception:
            self.setup, self.tightened, self.switcher, self.plan = old
            raise
        self._build(self.data)
        self.fallback.reset()
