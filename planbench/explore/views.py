"""The content of each view, independent of how it is shown: figures and tables for the app and the export alike."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import pandas as pd
import plotly.graph_objects as go

from planbench.explore import figures, tables
from planbench.explore.attributes import attribute_figure
from planbench.explore.data import ExploreData, ProblemRef, optimal_path


@dataclass
class ViewContent:
    """A view's title, its figures (in order, each with an id) and tables (name -> frame), and plain notes."""

    title: str
    figures: list[tuple[str, go.Figure]] = field(default_factory=list)
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def problem_view(data: ExploreData, ref: ProblemRef, shown: set[str] | None, runs_shown: set[str] = frozenset(),
                 image: str | None = None) -> ViewContent:
    """Map with paths, convergence, the attribute picker and runs table of one problem; its paths are read from the
    store now. ``image``: where the browser finds the map's PNG (a data URI when None)."""
    runs = data.problem_runs(ref)
    labels = data.labels(ref.experiment)
    grid = data.grid(ref)
    v = ViewContent(f"{ref.experiment} / {ref.slug}")
    # each figure gets only the columns it reads: selecting a planner's rows of 40 columns cost most of a view's time
    paths = runs[["label", "valid", "length", "seed", "path", "smoothed_path", "smoothed_length"]]
    v.figures.append(("map-graph", figures.map_figure(grid, ref, paths, labels, shown, optimal_path(grid, ref), image,
                                                      runs_shown)))
    curves = runs[["label", "history", "history_time", "time_s"]]
    v.figures.append(("convergence-graph", figures.convergence_figure(curves, labels, shown, ref.optimum)))
    v.figures.append(("attribute-graph", attribute_figure(runs, labels, figures.colours(labels), across=False)))
    v.tables["runs"] = tables.runs_table(runs)
    v.notes.append(f"optimum {ref.optimum:.4f}; {int(runs['valid'].sum())} of {len(runs)} runs valid")
    return v


def experiment_view(data: ExploreData, ex: str, link: Callable[[ProblemRef], str]) -> ViewContent:
    """Across the experiment's problems: critical differences, performance profiles, by-bucket curves, gap heat map."""
    from planbench.report.buckets import bucket_table
    from planbench.report.suite_stats import friedman, length_matrix, time_matrix

    runs = data.runs_of(ex)
    labels = data.labels(ex)
    refs = data.problems[ex]
    v = ViewContent(f"experiment {ex}")
    v.tables["planners"] = tables.planners_table(data).query("experiment == @ex").drop(columns="experiment")
    length = length_matrix(runs)
    if len(labels) >= 3 and len(refs) >= 2:
        v.figures.append(("cd-graph", figures.cd_figure(friedman(length), f"{ex}: critical differences")))
    else:
        v.notes.append("critical-difference diagram: needs 3 or more planners and 2 or more problems "
                       f"(this experiment has {len(labels)} and {len(refs)})")
    v.figures.append(("profile-graph", figures.profile_figure(length, time_matrix(runs), labels)))
    buckets = bucket_table(runs)
    if len(buckets):
        v.figures.append(("bucket-graph", figures.bucket_figure(buckets, labels)))
    else:
        v.notes.append("by-bucket curves: no problem has a finite optimum")
    v.figures.append(("attribute-graph", attribute_figure(runs, labels, figures.colours(labels), across=True)))
    v.figures.append(("heatmap-graph", figures.gap_heatmap(runs, refs, labels, link)))
    return v
