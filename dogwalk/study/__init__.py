"""``dogwalk study``: ablations and parameter sweeps with confidence intervals, locally or on Ray.

:mod:`~dogwalk.study.spec` (what a study is, YAML and validation; built-in studies in ``specs/``),
:mod:`~dogwalk.study.run` (running it through the episode runner, on one machine or a Ray cluster),
:mod:`~dogwalk.study.report` (JSON, CSV and figures). In Python::

    from dogwalk.study import load_study, run_study, write_all
    result = run_study(load_study("paper_ablation").with_episodes(20))
    write_all(result, "runs/study/paper_ablation")   # study.json, summary.csv and the figures
"""

from dogwalk.study.report import write_all
from dogwalk.study.run import StudyResult, run_study
from dogwalk.study.spec import Study, StudyError, Variant, builtin_names, load_study, parse_study

__all__ = ["Study", "StudyError", "StudyResult", "Variant", "builtin_names", "load_study", "parse_study", "run_study",
           "write_all"]
