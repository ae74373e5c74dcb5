"""Blueprints of the learning recording (entities in :mod:`.learning_layout`),
one per view, each selecting the timeline its stage lives on:

- ``overview`` (``time``): demonstrations in 3D with their marked and
  converted keyframes, every state dimension over time, the parameter and
  decision log;
- ``conversion`` (``iteration``): keyframes chosen so far and the spline
  through them, the error against the threshold;
- ``alignment`` (``alignment_step``): the pool, the newcomer, its DTW links
  and the growing average; join costs; the step log; pairwise DTW costs;
- ``clusters`` (``time``, all static): members coloured by cluster, means in
  order, covariance ellipsoids, orientation frames;
- ``reproduction`` (``time``): KLfD and GMM+GMR beside the demonstrations in
  3D (with GMM components) and per dimension over time.

The default ``learn.rbl`` holds all five as tabs. Robot meshes are shown
(collision geometries hidden) when the recording has a robot.

The small per-dimension plots draw no legend (Rerun's legend lies over the
curves and lists only what fits); the "Colour key" document beside them
(``P/key``, static) names every series' colour. Plots with few series keep
their legend, in the corner the curves leave free. The time panel starts
"following": the cursor sits at the end of the selected timeline, where
every stage's data and log rows are shown.
"""

from __future__ import annotations

import rerun.blueprint as rrb

from viewer_blueprints.learning_layout import LearningPaths

VIEW_TIMELINES = {
    "overview": "time",
    "conversion": "iteration",
    "alignment": "alignment_step",
    "clusters": "time",
    "reproduction": "time",
}


def _robot(robot_name: str | None) -> list[str]:
    if not robot_name:
        return []
    return [f"+ /{robot_name}/**", f"- /{robot_name}/collision_geometries/**"]


NO_LEGEND = rrb.PlotLegend(visible=False)


def _state_plots(paths: LearningPaths, dimensions: list[str]) -> rrb.Grid:
    plots = [rrb.TimeSeriesView(name=f"{dim} over time", origin=paths("state", dim), plot_legend=NO_LEGEND)
             for dim in dimensions]
    return rrb.Grid(*plots, rrb.TextDocumentView(name="Colour key", origin=paths.key))


def _log(paths: LearningPaths) -> rrb.TextLogView:
    return rrb.TextLogView(name="Parameters and decisions", origin=paths.log)


def overview_view(paths: LearningPaths, dimensions: list[str], robot_name: str | None = None) -> rrb.Container:
    scene = rrb.Spatial3DView(
        name="Demonstrations",
        origin="/",
        contents=[f"+ {paths('demos')}/**", f"+ {paths('conversion', 'keyframes')}/**", *_robot(robot_name)],
    )
    return rrb.Horizontal(scene, rrb.Vertical(_state_plots(paths, dimensions), _log(paths), row_shares=[3, 1]),
                          column_shares=[1, 1], name="Overview")


def conversion_view(paths: LearningPaths) -> rrb.Container:
    scene = rrb.Spatial3DView(
        name="Conversion: keyframes and spline",
        origin="/",
        contents=[f"+ {paths('conversion', 'keyframes')}/**", f"+ {paths('conversion', 'reproduction')}/**",
                  f"+ {paths('demos', 'path')}/**"],
    )
    error = rrb.TimeSeriesView(name="Largest weighted error per iteration", origin=paths("conversion", "error"),
                               plot_legend=rrb.PlotLegend("RightTop"))  # errors fall from the left
    return rrb.Horizontal(scene, rrb.Vertical(error, _log(paths)), column_shares=[3, 2], name="Conversion")


def alignment_view(paths: LearningPaths) -> rrb.Container:
    scene = rrb.Spatial3DView(
        name="Alignment: pool, newcomer, links, average",
        origin="/",
        contents=[f"+ {paths('alignment')}/**", f"- {paths('alignment', 'pairwise_cost')}",
                  f"- {paths('alignment', 'cost')}", f"- {paths('alignment', 'log')}"],
    )
    side = rrb.Vertical(
        rrb.TextLogView(name="Alignment steps", origin=paths("alignment", "log")),
        rrb.TimeSeriesView(name="Join cost", origin=paths("alignment", "cost"), plot_legend=NO_LEGEND),
        rrb.TensorView(name="Pairwise DTW costs", origin=paths("alignment", "pairwise_cost")),
    )
    return rrb.Horizontal(scene, side, column_shares=[3, 2], name="Alignment")


def clusters_view(paths: LearningPaths, name: str = "Clusters") -> rrb.Container:
    """Members coloured by cluster, means numbered in order and joined, covariances."""
    scene = rrb.Spatial3DView(
        name="Clusters: means, covariances, orientations",
        origin="/",
        contents=[f"+ {paths('clusters')}/**", f"+ {paths('demos', 'path')}/**"],
    )
    return rrb.Horizontal(scene, _log(paths), column_shares=[3, 1], name=name)


def reproduction_view(paths: LearningPaths, dimensions: list[str], robot_name: str | None = None) -> rrb.Container:
    scene = rrb.Spatial3DView(
        name="Reproductions beside the demonstrations",
        origin="/",
        contents=[f"+ {paths('reproduction')}/**", f"+ {paths('demos', 'path')}/**", *_robot(robot_name)],
    )
    return rrb.Horizontal(scene, _state_plots(paths, dimensions), column_shares=[1, 1], name="Reproduction")


def time_panel(timeline: str) -> rrb.TimePanel:
    """The time panel on ``timeline``, its cursor following the end (module docstring)."""
    return rrb.TimePanel(timeline=timeline, play_state="following")


def learning_views(prefix: str, dimensions: list[str], robot_name: str | None = None) -> dict[str, rrb.Container]:
    """The five views of one skill, by name (keys of :data:`VIEW_TIMELINES`)."""
    paths = LearningPaths(prefix)
    return {
        "overview": overview_view(paths, dimensions, robot_name),
        "conversion": conversion_view(paths),
        "alignment": alignment_view(paths),
        "clusters": clusters_view(paths),
        "reproduction": reproduction_view(paths, dimensions, robot_name),
    }


def learning_blueprints(prefix: str, dimensions: list[str], robot_name: str | None = None,
                        compared: dict[str, str] | None = None) -> tuple[rrb.Blueprint, dict[str, rrb.Blueprint]]:
    """(default blueprint with every view as a tab, {view name: blueprint of
    that view alone}) for a skill logged under ``prefix``; ``compared``
    (tab name -> prefix) adds a clusters tab for each further learning
    logged in the same recording."""
    def single(name: str) -> rrb.Blueprint:
        view = learning_views(prefix, dimensions, robot_name)[name]
        return rrb.Blueprint(view, time_panel(VIEW_TIMELINES[name]), collapse_panels=True)

    tabs = list(learning_views(prefix, dimensions, robot_name).values())
    tabs += [clusters_view(LearningPaths(other), name) for name, other in (compared or {}).items()]
    default = rrb.Blueprint(rrb.Tabs(*tabs), time_panel("time"), collapse_panels=True)
    return default, {name: single(name) for name in VIEW_TIMELINES}
