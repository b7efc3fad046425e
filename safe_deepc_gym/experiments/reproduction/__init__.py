"""Reproduction of the paper's numerical results (Sec. 6.1, 6.2, Table 1, Figs. 6-7 and 9-12).

:mod:`.table1`
    :func:`run_table1`: the Sec. 6.2 comparison on ``two_obstacles`` -- Algorithm 4, MIP-based
    DeePC, subspace-identification DeePC and model-based MPC -- and its variants.
:mod:`.scenes`
    :func:`run_scene_alg4`: Algorithm 4 on ``quadcopter_walls`` (Sec. 6.1) and ``six_obstacles``
    (Example 4.6 / 5.3) through the demo's pipeline, with the paper's homothetic set counts.
:mod:`.plots`
    The equivalents of Figs. 6-7 and 9-12.
:mod:`.report`
    :func:`render_document`: ``docs/reproduction.md``, rendered from ``report_template.md``.
:mod:`.reproduce`
    :func:`reproduce_all`: every run, every figure, the JSON record and the page in one call.
"""

from .plots import plot_fig11, plot_fig12, plot_sets_before_after, plot_tracking
from .report import SOLVER_NAMES, bar_check, render_document, table1_markdown
from .reproduce import reproduce_all
from .scenes import (
    NOT_COUNTED,
    PAPER_SCENES,
    QUAD_MODE_LABELS,
    SCENE_ENV_KWARGS,
    SCENE_ENVS,
    HomothetyCount,
    SceneRun,
    homothety_count,
    run_scene_alg4,
    scenes_markdown,
)
from .table1 import (
    METHODS,
    PAPER_CLEARANCE,
    PAPER_TABLE1,
    Q_COST,
    R_COST,
    TABLE1_WEIGHTS,
    WS2D,
    MethodRun,
    Table1Result,
    jp_lower_bound,
    plan_path,
    run_table1,
    table1_variants,
)

__all__ = [
    "METHODS",
    "NOT_COUNTED",
    "PAPER_CLEARANCE",
    "PAPER_SCENES",
    "PAPER_TABLE1",
    "QUAD_MODE_LABELS",
    "Q_COST",
    "R_COST",
    "SCENE_ENV_KWARGS",
    "SCENE_ENVS",
    "SOLVER_NAMES",
    "TABLE1_WEIGHTS",
    "WS2D",
    "HomothetyCount",
    "MethodRun",
    "SceneRun",
    "Table1Result",
    "bar_check",
    "homothety_count",
    "jp_lower_bound",
    "plan_path",
    "plot_fig11",
    "plot_fig12",
    "plot_sets_before_after",
    "plot_tracking",
    "render_document",
    "reproduce_all",
    "run_scene_alg4",
    "run_table1",
    "scenes_markdown",
    "table1_markdown",
    "table1_variants",
]
