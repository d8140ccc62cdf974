"""Figures of pushing plans and studies (matplotlib, Agg)."""

import matplotlib

matplotlib.use('Agg')
from matplotlib.patches import Circle, Polygon, Rectangle  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from shared_autonomy_planner.trajectories import ContactMode, NO_FACE  # noqa: E402

# contact mode -> colour and label of the pusher path
CONTACT_STYLE = {ContactMode.NONE: ('0.6', 'free'), ContactMode.STICK: ('tab:green', 'stick'),
              ContactMode.SLIDE_POS: ('tab:orange', 'slide +t'),
              ContactMode.SLIDE_NEG: ('tab:red', 'slide -t')}
FACE_COLOURS = ('tab:blue', 'tab:purple', 'tab:cyan', 'tab:olive')
FACE_NAMES = ('face +x', 'face +y', 'face -x', 'face -y')


def box_corners(pose, half_size) -> np.ndarray:
    """(4, 2) corners of a box of half extents half_size at pose (x, y, yaw)."""
    x, y, yaw = pose
    a, b = half_size
    local = np.array([[a, b], [-a, b], [-a, -b], [a, -b]])
    rotation = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    return local @ rotation.T + [x, y]


def draw_scene(axes, scenario) -> None:
    """Workspace, wall circles, start box and goal box outline."""
    lower, upper = scenario.workspace.lower, scenario.workspace.upper
    axes.add_patch(Rectangle(lower, upper[0] - lower[0], upper[1] - lower[1], fill=False,
                             linestyle=':', edgecolor='0.4', label='pusher workspace'))
    for circle in scenario.obstacles:
        axes.add_patch(Circle(circle.center, circle.radius, color='0.25'))
    half = scenario.box.half_size
    axes.add_patch(Polygon(box_corners(scenario.box.start, half), closed=True, fill=False,
                           edgecolor='k', linewidth=1.5, label='box start'))
    axes.add_patch(Polygon(box_corners(scenario.goal.pose, half), closed=True, fill=False,
                           edgecolor='tab:red', linestyle='--', linewidth=1.5, label='goal'))
    axes.set_aspect('equal')
    axes.set_xlim(lower[0] - 0.03, upper[0] + 0.03)
    axes.set_ylim(lower[1] - 0.03, upper[1] + 0.03)
    axes.set_xlabel('x (m, table frame)')
    axes.set_ylabel('y (m)')


def draw_trajectory(axes, scenario, trajectory, every=6, label=True) -> None:
    """Pusher path of a ``PushTrajectory`` coloured by contact mode; box outlines coloured
    by the face pushed."""
    half = scenario.box.half_size
    box_pose, pusher_xy = trajectory.box_pose, trajectory.pusher_xy
    mode, face = trajectory.mode, trajectory.face
    for k in range(0, len(box_pose), every):
        colour = FACE_COLOURS[face[k]] if face[k] != NO_FACE else '0.7'
        axes.add_patch(Polygon(box_corners(box_pose[k], half), closed=True, fill=False,
                               edgecolor=colour, linewidth=0.7, alpha=0.8))
    if label:
        for pushed in sorted({int(f) for f in face if f != NO_FACE}):
            axes.plot([], [], color=FACE_COLOURS[pushed], linewidth=0.8,
                      label=f'box, pushed on {FACE_NAMES[pushed]}')
    seen = set()
    for k in range(len(pusher_xy) - 1):
        colour, name = CONTACT_STYLE[ContactMode(mode[k])]
        axes.plot(pusher_xy[k:k + 2, 0], pusher_xy[k:k + 2, 1], color=colour, linewidth=2.2,
                  label=f'pusher: {name}' if label and name not in seen else None)
        seen.add(name)
    axes.plot(box_pose[:, 0], box_pose[:, 1], color='k', linewidth=0.8, linestyle='-',
              label='box centre' if label else None)
    axes.add_patch(Polygon(box_corners(box_pose[-1], half), closed=True, fill=False,
                           edgecolor='k', linewidth=1.2))


def plot_plan(scenario, plan, demonstration, path) -> None:
    """One plan: scene, the human demonstration (dashed) and the plan."""
    figure, axes = plt.subplots(figsize=(6.5, 7.5))
    draw_scene(axes, scenario)
    if demonstration is not None:
        axes.plot(demonstration.pusher_xy[:, 0], demonstration.pusher_xy[:, 1], '--',
                  color='tab:blue', linewidth=1.0, label='operator pusher (H)')
        axes.plot(demonstration.box_pose[:, 0], demonstration.box_pose[:, 1], ':',
                  color='tab:blue', linewidth=1.0, label='operator box (H)')
    draw_trajectory(axes, scenario, plan.trajectory)
    status = 'checked plan' if plan.success else f'FAILED: {plan.failure_reason}'
    axes.set_title(f'{scenario.name}, {plan.condition}: {plan.stats.iterations} iterations, '
                   f'{plan.stats.solve_time_s:.2f} s\n{status}', fontsize=9)
    axes.legend(loc='upper right', fontsize=7, framealpha=0.9)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def plot_study_trajectories(scenes, path, columns=3) -> None:
    """A grid of scenes: each a (scenario, {condition: plan}) pair; one plan per panel."""
    rows = int(np.ceil(len(scenes) / columns))
    figure, grid = plt.subplots(rows, columns, figsize=(4.2 * columns, 4.6 * rows),
                                squeeze=False)
    for index, (scenario, name, plan) in enumerate(scenes):
        axes = grid[index // columns][index % columns]
        draw_scene(axes, scenario)
        draw_trajectory(axes, scenario, plan.trajectory, label=index == 0)
        axes.set_title(f'{scenario.name} {name}: '
                       f'{"ok" if plan.success else "failed"}, {plan.stats.iterations} it',
                       fontsize=9)
        if index == 0:
            axes.legend(loc='upper right', fontsize=6)
    for index in range(len(scenes), rows * columns):
        grid[index // columns][index % columns].axis('off')
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def plot_iterations(summary, path, title='Pushing: IPOPT iterations per condition') -> None:
    """Bar chart: median iterations per condition with the interquartile range, success
    rate written above each bar; the paper's pushing numbers for C1..C3 as markers.

    Conditions solved by bonmin (C5) report no iteration count and are left out; their
    wall times are in the summary.
    """
    paper = {'C1': 770, 'C2': 511, 'C3': 655}
    names = [name for name in summary if summary[name]['median_iterations'] > 0]
    medians = [summary[name]['median_iterations'] for name in names]
    lower = [summary[name]['median_iterations'] - summary[name]['q25_iterations']
             for name in names]
    upper = [summary[name]['q75_iterations'] - summary[name]['median_iterations']
             for name in names]
    figure, axes = plt.subplots(figsize=(max(6.0, 1.1 * len(names)), 4.5))
    positions = np.arange(len(names))
    axes.bar(positions, medians, yerr=[lower, upper], color='tab:blue', alpha=0.75,
             capsize=4, label='this work (median, IQR)')
    labelled = False
    for position, name in zip(positions, names, strict=True):
        if name in paper:
            axes.plot(position, paper[name], 'r_', markersize=28, markeredgewidth=2.5,
                      label=None if labelled else 'paper (fig4, one session)')
            labelled = True
        rate = summary[name]['success_rate']
        axes.text(position, summary[name]['q75_iterations'] * 1.08, f'{100 * rate:.0f}%',
                  ha='center', fontsize=8)
    axes.set_xticks(positions)
    axes.set_xticklabels(names, rotation=20, fontsize=8)
    axes.set_yscale('log')
    axes.set_ylabel('IPOPT iterations (log)')
    axes.set_title(title + '\n(above a bar: checked-plan success rate; C5/bonmin: no '
                   'iteration count, see summary)', fontsize=9)
    top = max(max(summary[name]['q75_iterations'] for name in names), max(paper.values()))
    axes.set_ylim(top=top * 8)   # room for the legend above the bars
    axes.legend(fontsize=8, loc='upper left')
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def plot_operator_levels(summary, path, title='Operator skill') -> None:
    """Two panels against the operator level, one line per condition: the checked-plan
    success rate, and the median IPOPT iterations with the interquartile range (for
    C4+repair: every attempt of the ladder counted)."""
    levelled = {name: entry for name, entry in summary.items() if 'operator_level' in entry}
    conditions = list(dict.fromkeys(entry['condition'] for entry in levelled.values()))
    figure, (success_axes, iteration_axes) = plt.subplots(1, 2, figsize=(10.0, 4.2))
    for index, condition in enumerate(conditions):
        entries = sorted((entry for entry in levelled.values()
                          if entry['condition'] == condition),
                         key=lambda entry: entry['operator_level'])
        levels = np.array([entry['operator_level'] for entry in entries])
        offset = 0.04 * (index - (len(conditions) - 1) / 2.0)   # lines side by side
        success_axes.plot(levels + offset, [100 * e['success_rate'] for e in entries],
                          'o-', label=condition)
        medians = np.array([e['median_iterations'] for e in entries])
        lower = medians - np.array([e['q25_iterations'] for e in entries])
        upper = np.array([e['q75_iterations'] for e in entries]) - medians
        iteration_axes.errorbar(levels + offset, medians, yerr=[lower, upper], fmt='o-',
                                capsize=3, label=condition)
    success_axes.axhline(95, color='0.5', linestyle=':', linewidth=1, label='target 95 %')
    success_axes.set_ylim(-5, 105)
    success_axes.set_ylabel('checked plans, %')
    iteration_axes.axhline(40, color='0.5', linestyle=':', linewidth=1, label='target 40')
    iteration_axes.set_yscale('log')
    iteration_axes.set_ylabel('IPOPT iterations (median, IQR; log)')
    for axes in (success_axes, iteration_axes):
        axes.set_xlabel('operator level (0: scripted operator)')
        axes.set_xticks(sorted({e['operator_level'] for e in levelled.values()}))
        axes.grid(alpha=0.3)
        axes.legend(fontsize=8)
    figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
