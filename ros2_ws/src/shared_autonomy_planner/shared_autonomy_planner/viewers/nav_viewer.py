"""``sa-nav-viewer``: click waypoints through clutter, solve, compare with RRT* (Fig. 2a/b).

Left click adds a waypoint, Backspace (or u) removes the last one, c clears them, 1/2/3
choose the condition C1/C2/C3, Enter solves. Each solve draws the plan against the RRT*
path, writes the clicks into the scenario file (``operator.waypoints``) so that
``sa-plan`` can solve the same input again, and saves a PNG when one was asked for.
"""

import argparse
from pathlib import Path
import sys

import numpy as np

from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.plots.nav import draw_plan, draw_world
from shared_autonomy_planner.problems.navigation.planner import NavigationPlanner
from shared_autonomy_planner.problems.navigation.scenario import (
    load_nav_scenario,
    NavScenario,
    save_nav_scenario,
)
from shared_autonomy_planner.problems.navigation.settings import NavigationSettings, paper_settings
from shared_autonomy_planner.problems.navigation.worlds import rrt_star_path

_CONDITION_KEYS = {'1': 'C1', '2': 'C2', '3': 'C3'}


class NavViewer:
    """The interactive state: clicks so far, the last plan, and the figure that shows them."""

    def __init__(self, figure, scenario, save_path, condition='C3', solver=None, config=None,
                 png_path=None):
        self.figure = figure
        self.scenario = scenario
        self.save_path = Path(save_path)
        self.png_path = None if png_path is None else Path(png_path)
        self.condition = condition_from_name(condition)
        self.solver = solver
        self.config = config or NavigationSettings()
        self.planner = NavigationPlanner(self.config)
        initial = scenario.waypoints if scenario.waypoints is not None else np.zeros((0, 2))
        self.waypoints = [tuple(point) for point in initial]
        self.plan = None
        self.rrt_path = None
        self.message = 'click waypoints, Enter solves'
        self.axis = figure.subplots()
        figure.canvas.mpl_connect('button_press_event', self.on_click)
        figure.canvas.mpl_connect('key_press_event', self.on_key)
        self.redraw()

    def current_scenario(self) -> NavScenario:
        """The scenario with the clicked waypoints."""
        return self.scenario.with_waypoints(np.array(self.waypoints).reshape(-1, 2))

    def on_click(self, event) -> None:
        """Left click inside the bounds: add a waypoint and redraw."""
        if event.inaxes is not self.axis or event.button != 1 or event.xdata is None:
            return
        point = np.array([event.xdata, event.ydata])
        if np.any(point < self.scenario.lower) or np.any(point > self.scenario.upper):
            return
        self.waypoints.append((float(point[0]), float(point[1])))
        self.plan = None
        self.message = f'{len(self.waypoints)} waypoints'
        self.redraw()

    def on_key(self, event) -> None:
        """Keys: Backspace/u undo, c clear, 1/2/3 condition, Enter solve."""
        if event.key in ('backspace', 'u') and self.waypoints:
            self.waypoints.pop()
            self.plan = None
            self.message = f'undo: {len(self.waypoints)} waypoints'
        elif event.key == 'c':
            self.waypoints.clear()
            self.plan = None
            self.message = 'cleared'
        elif event.key in _CONDITION_KEYS:
            self.condition = condition_from_name(_CONDITION_KEYS[event.key])
            self.message = f'condition {self.condition.name}'
        elif event.key == 'enter':
            self.solve()
        else:
            return
        self.redraw()

    def solve(self) -> None:
        """Plan the current clicks, save them into the scenario file, and the PNG if asked."""
        scenario = self.current_scenario()
        if self.rrt_path is None:
            self.rrt_path = rrt_star_path(scenario, self.config.world, seed=0)
        self.plan = self.planner.plan(scenario, self.condition, self.solver)
        save_nav_scenario(scenario, self.save_path)
        stats = self.plan.stats
        outcome = 'success' if self.plan.success else self.plan.failure_reason
        self.message = (f'{self.condition.name}/{stats.solver}: {outcome}, '
                        f'{stats.iterations} it, {1000 * stats.solve_time_s:.1f} ms; '
                        f'saved {self.save_path.name}')
        self.redraw()
        if self.png_path is not None:
            self.figure.savefig(self.png_path, dpi=110)

    def redraw(self) -> None:
        """Draw the world, the clicks and the plan again."""
        axis = self.axis
        axis.clear()
        scenario = self.current_scenario()
        draw_world(axis, scenario)
        polyline = np.vstack([scenario.start, np.array(self.waypoints).reshape(-1, 2),
                              scenario.goal])
        if self.plan is None:
            axis.plot(polyline[:, 0], polyline[:, 1], '--', color='tab:purple', linewidth=1)
        draw_plan(axis, scenario, self.plan, self.rrt_path)
        axis.legend(fontsize=8, loc='lower right')
        axis.set_title(f'{self.condition.name} | {self.message}\n'
                       'click: waypoint, Backspace: undo, 1/2/3: condition, Enter: solve',
                       fontsize=9)
        self.figure.canvas.draw_idle()


def build_parser() -> argparse.ArgumentParser:
    """The sa-nav-viewer argument parser."""
    parser = argparse.ArgumentParser(prog='sa-nav-viewer', description=__doc__.split('\n')[0])
    parser.add_argument('scenario', type=Path, help='navigation scenario YAML')
    parser.add_argument('--save', type=Path, default=None,
                        help='scenario file to write the clicks into (default: the input)')
    parser.add_argument('--condition', default='C3', choices=sorted(_CONDITION_KEYS.values()))
    parser.add_argument('--solver', choices=('ipopt', 'fatrop'), default=None)
    parser.add_argument('--paper-settings', action='store_true')
    parser.add_argument('--png', type=Path, default=None, help='save the figure on each solve')
    return parser


def main(argv=None) -> int:
    """The sa-nav-viewer command: open the click window; 2 for a bad scenario."""
    args = build_parser().parse_args(argv)
    try:
        scenario = load_nav_scenario(args.scenario)
    except InputError as error:
        print(f'sa-nav-viewer: {error}', file=sys.stderr)  # noqa: T201 - command-line front end
        return 2
    import matplotlib.pyplot as plt

    figure = plt.figure(figsize=(7, 7.4))
    config = paper_settings() if args.paper_settings else NavigationSettings()
    NavViewer(figure, scenario, args.save or args.scenario, args.condition, args.solver,
              config, args.png)
    plt.show()
    return 0


if __name__ == '__main__':
    sys.exit(main())
