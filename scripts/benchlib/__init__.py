"""The benchmark scripts' shared parts (``scripts/bench_*.py``; not part of the installed package).

A script run as ``python scripts/bench_x.py`` has ``scripts/`` on ``sys.path`` and imports these
modules as ``benchlib.*``:

* :mod:`.report`: time statistics, a pure-JSON stdout, where the JSON goes;
* :mod:`.yardstick`: the cvxpy yardsticks that scale absolute times to a quiet machine;
* :mod:`.systems`: the synthetic LTI systems of the paper's sizes, trackers, logged closed loops
  and their replays;
* :mod:`.direct`: the tracker's QP in cvxpy's direct forms, for the cross-checks;
* :mod:`.backends`: every qpsolvers backend on the reduced QP;
* :mod:`.env_cases`: the real env configurations of ``safe-deepc demo``;
* :mod:`.predict` and :mod:`.lockstep`: ``DeePCTracker.predict()`` through the public API, and
  another source tree's tracker beside this one's.
"""
