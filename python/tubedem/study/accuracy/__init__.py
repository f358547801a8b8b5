"""The accuracy-cost study (``tubedem study accuracy``, tubedem.study.accuracy): each numerical knob swept on its own around
a base scene, every run timed and scored against theory and against the most refined run, and the
cheapest setting for each accuracy level recommended. The modules, each building on the ones before:
``knobs`` (what a knob sets, its values), ``points`` (the validated scenes of a sweep), ``identity``
(which runs are the same run), ``runner`` (running, resuming, the metrics of one run), ``aggregate``
(the errors and their seed statistics), ``recommend`` (Pareto front, recommendation), ``output``
and ``plots`` (the files written), ``formats`` (numbers as table text), ``study`` (the study itself); the command line is
``tubedem.cli.study``.
"""
from tubedem.study.accuracy.study import plan_study, run_accuracy_study
from tubedem.study.accuracy.aggregate import ERRORS, NOT_FITTED, NOT_TRACKED, aggregate, error_stats, measured_errors
from tubedem.study.accuracy.identity import identity_key, scene_identity, scene_key
from tubedem.study.accuracy.knobs import KNOBS, Knob, StudyInputError, parse_values, unknown_knob
from tubedem.study.accuracy.output import markdown_table, write_csv, write_markdown, write_runs_csv
from tubedem.study.accuracy.plots import plot_frontier
from tubedem.scenetext import toml_text
from tubedem.study.accuracy.points import Point, build_points
from tubedem.study.accuracy.recommend import (ACCURACY_LEVELS, combined_settings, mark_pareto, pareto_front, recommend,
                                     recommendation_text, seed_averaging)
from tubedem.study.accuracy.runner import RunRecord, Runner, run_metrics

__all__ = ["ACCURACY_LEVELS", "ERRORS", "KNOBS", "Knob", "NOT_FITTED", "NOT_TRACKED", "Point", "RunRecord", "Runner",
           "StudyInputError", "aggregate", "build_points", "combined_settings", "error_stats", "identity_key",
           "mark_pareto", "markdown_table", "measured_errors", "pareto_front", "parse_values", "plan_study",
           "plot_frontier", "recommend", "recommendation_text", "run_accuracy_study", "run_metrics",
           "scene_identity", "scene_key", "seed_averaging", "toml_text", "unknown_knob", "write_csv",
           "write_markdown", "write_runs_csv"]
