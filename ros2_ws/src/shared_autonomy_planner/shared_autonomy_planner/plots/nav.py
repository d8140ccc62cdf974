"""Navigation figures: the paper's Fig. 3 (iterations against obstacles) and Fig. 2b.

Figures are drawn on ``matplotlib.figure.Figure`` without pyplot, so writing a PNG works
under any backend, including the interactive viewer's.
"""

from matplotlib.figure import Figure
from matplotlib.patches import Circle
import numpy as np

_COLOURS = {'C1': 'tab:red', 'C2': 'tab:blue', 'C3': 'tab:green'}


def plot_iterations_figure(rows, summary, path) -> None:
    """Three panels, one per condition: iterations against obstacles, fitted line, and
    m, c, rho and the success rate in the title (failed trials drawn as crosses)."""
    names = list(summary)
    figure = Figure(figsize=(5 * len(names), 4.2))
    axes = figure.subplots(1, len(names), sharey=True, squeeze=False)
    top = max([row['iterations'] for row in rows if row['success']] + [10])
    for axis, name in zip(axes[0], names, strict=True):
        mine = [row for row in rows if row['condition'] == name]
        good = [row for row in mine if row['success']]
        bad = [row for row in mine if not row['success']]
        colour = _COLOURS.get(name, 'tab:gray')
        axis.scatter([r['obstacles'] for r in good], [r['iterations'] for r in good], s=14,
                     color=colour, alpha=0.7, label='success')
        if bad:
            axis.scatter([r['obstacles'] for r in bad],
                         [min(r['iterations'], 1.05 * top) for r in bad], s=22, marker='x',
                         color='black', label='failure (clipped)')
        fit = summary[name]['fit']
        if np.isfinite(fit['m']):
            xs = np.array([0, max(r['obstacles'] for r in mine)])
            axis.plot(xs, fit['m'] * xs + fit['c'], color='black', linewidth=1.2,
                      label='least squares')
        axis.set_title(f"{name}: m={fit['m']:.3f}, c={fit['c']:.1f}, rho={fit['rho']:.0f}\n"
                       f"success {100 * summary[name]['success_rate']:.2f} % "
                       f"({summary[name]['successes']}/{summary[name]['trials']})",
                       fontsize=10)
        axis.set_xlabel('number of obstacles')
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8, loc='upper left')
    axes[0][0].set_ylabel('solver iterations')
    axes[0][0].set_ylim(0, 1.12 * top)
    figure.tight_layout()
    figure.savefig(path, dpi=110)


def draw_world(axis, scenario) -> None:
    """Bounds, obstacles, start and goal of a navigation scenario on ``axis``."""
    for center, radius in zip(scenario.centers, scenario.radii, strict=True):
        axis.add_patch(Circle(center, radius, color='0.55', alpha=0.8, linewidth=0))
    axis.plot(*scenario.start, 'o', color='tab:green', markersize=9, label='start')
    axis.plot(*scenario.goal, '*', color='tab:red', markersize=13, label='goal')
    axis.set_xlim(scenario.lower[0], scenario.upper[0])
    axis.set_ylim(scenario.lower[1], scenario.upper[1])
    axis.set_aspect('equal')
    axis.set_xlabel('x [m]')
    axis.set_ylabel('y [m]')


def draw_plan(axis, scenario, plan=None, rrt_path=None) -> None:
    """Clicks, heuristic path, RRT* path and the plan, as in Fig. 2b."""
    if scenario.waypoints is not None and len(scenario.waypoints):
        axis.plot(scenario.waypoints[:, 0], scenario.waypoints[:, 1], 's', color='tab:purple',
                  markersize=7, label='clicks')
    if plan is not None and plan.heuristic is not None:
        axis.plot(plan.heuristic.states[:, 0], plan.heuristic.states[:, 1], '--',
                  color='tab:purple', linewidth=1, label='heuristic $x_H$')
    if rrt_path is not None:
        axis.plot(rrt_path[:, 0], rrt_path[:, 1], '-', color='tab:orange', linewidth=1.5,
                  label='RRT*')
    if plan is not None:
        style = '-' if plan.success else ':'
        axis.plot(plan.states[:, 0], plan.states[:, 1], style, color='tab:blue',
                  marker='.', markersize=4, linewidth=1.8,
                  label=f'plan {plan.condition} ({"ok" if plan.success else "failed"})')


def plot_plan(scenario, plan, rrt_path, path) -> None:
    """Fig. 2b-style PNG of one solved scenario."""
    figure = Figure(figsize=(6, 6))
    axis = figure.subplots()
    draw_world(axis, scenario)
    draw_plan(axis, scenario, plan, rrt_path)
    stats = plan.stats
    axis.set_title(f'{plan.condition} / {stats.solver}: {stats.iterations} iterations, '
                   f'{1000 * stats.solve_time_s:.1f} ms, '
                   f'{"success" if plan.success else plan.failure_reason}', fontsize=9)
    axis.legend(fontsize=8, loc='lower right')
    figure.tight_layout()
    figure.savefig(path, dpi=110)
