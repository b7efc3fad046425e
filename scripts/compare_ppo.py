"""Compare PPO with/without the DeePC safety filter and the standalone DeePC tracker.

Thin command line around :mod:`safe_deepc_gym.experiments.ppo`::

    python scripts/compare_ppo.py            # full run, writes docs/results/ppo_comparison.md
    python scripts/compare_ppo.py --quick --out /tmp/ppo_quick
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from dataclasses import replace

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy loads: the QPs are tiny, threads add latency

from safe_deepc_gym.experiments.ppo import (  # noqa: E402 - after the thread limits
    default_config,
    quick_config,
    run_comparison,
    save_json,
    write_report,
)


def main(argv: list[str] | None = None) -> int:
    """Parse arguments, run the comparison, write the report."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="seconds-long smoke run")
    p.add_argument("--seeds", type=int, default=None, help="number of seeds (0..n-1)")
    p.add_argument("--timesteps", type=int, default=None, help="env steps per trained arm")
    p.add_argument("--eval-episodes", type=int, default=None)
    p.add_argument("--workers", type=int, default=None, help="worker processes")
    p.add_argument("--envs", nargs="+", default=None, help="env ids")
    p.add_argument("--correction-penalty", type=float, default=None)
    p.add_argument("--out", default="docs/results", help="output directory")
    p.add_argument("--json", default=None, help="also write every episode record here")
    p.add_argument("--from-json", default=None,
                   help="only re-render the report from a saved --json result (no run)")
    p.add_argument("--command", default=None,
                   help="with --from-json: the command that produced the result (if the JSON "
                        "does not record it)")
    a = p.parse_args(argv)
    if a.from_json:
        import json

        with open(a.from_json) as fh:
            result = json.load(fh)
        run_cmd = result.get("command") or a.command or "(not recorded)"
        render = "python scripts/compare_ppo.py " + " ".join(
            shlex.quote(x) for x in (argv if argv is not None else sys.argv[1:]))
        md = write_report(result, a.out, run_cmd, rendered_by=render)
        print(f"wrote {md} from {a.from_json}")
        return 0
    cfg = quick_config() if a.quick else default_config()
    if a.seeds is not None:
        cfg = replace(cfg, seeds=tuple(range(a.seeds)))
    if a.timesteps is not None:
        cfg = replace(cfg, total_timesteps=a.timesteps)
    if a.eval_episodes is not None:
        cfg = replace(cfg, eval_episodes=a.eval_episodes)
    if a.workers is not None:
        cfg = replace(cfg, workers=a.workers)
    if a.envs is not None:
        cfg = replace(cfg, env_ids=tuple(a.envs))
    if a.correction_penalty is not None:
        cfg = replace(cfg, correction_penalty=a.correction_penalty)
    cmd = "python scripts/compare_ppo.py " + " ".join(shlex.quote(x) for x in
                                                     (argv if argv is not None else sys.argv[1:]))
    result = run_comparison(cfg)
    result["command"] = cmd.strip()
    md = write_report(result, a.out, cmd.strip())
    if a.json:
        save_json(result, a.json)
    print(f"wrote {md} ({result['wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
