"""Regenerate the generated parts of the docs from the code and the benchmark results.

Writes the results table of README.md (between its ``results`` markers),
docs/benchmarks.md (every figure of bench/results/*.json with its machine and date) and
docs/nodes/<node>.md (each node's parameter table, from the node's own ``PARAMETERS``).
``tests/test_docs.py`` fails when a committed file differs from what this script writes.
Usage, from the repository root with env.sh sourced:

    python scripts/generate_docs.py [--check]
"""

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
import importlib
import json
import math
from pathlib import Path
import sys

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / 'bench' / 'results'
README = REPO / 'README.md'
BENCHMARKS = REPO / 'docs' / 'benchmarks.md'
NODES_DIR = REPO / 'docs' / 'nodes'
BEGIN = '<!-- results:begin -->'
END = '<!-- results:end -->'
NOT_MEASURED = 'not measured'
# raw material kept in the results files but too long for a page: per-run lists, settings
SKIPPED_KEYS = frozenset({'config', 'runs', 'measurements', 'settings'})


@dataclass(frozen=True)
class ResultRow:
    """One row of the README's results table: a figure read from one results file."""

    what: str
    results_file: str
    figure: Callable[[dict], str]
    target: str


def _pct(value: float) -> str:
    return f'{100.0 * value:.1f} %'.replace('.0 %', ' %') if value != 1.0 else '100 %'


def _ms(seconds: float) -> str:
    return f'{1000.0 * seconds:.1f} ms'


def _fig4(results: dict, session: str, condition: str) -> dict:
    for row in results['fig4']:
        if row['session'] == session and row['condition'] == condition:
            return row
    raise KeyError(f'fig4 {session} {condition}')


def _graph(results: dict, condition: str) -> dict:
    for row in results['conditions']:
        if row['condition'] == condition:
            return row
    raise KeyError(f'graph {condition}')


def _by(rows: list, key: str, value: object) -> dict:
    for row in rows:
        if row.get(key) == value:
            return row
    raise KeyError(f'{key} = {value}')


def _nav_rates(results: dict) -> str:
    conditions = results['studies']['0']['conditions']
    return ' / '.join(_pct(conditions[c]['success_rate']) for c in ('C1', 'C2', 'C3'))


def _nav_gradients(results: dict) -> str:
    studies = results['studies']
    ours = [f"{studies[s]['conditions']['C3']['fit']['m']:.2f}" for s in studies
            if not studies[s].get('held_out')]
    held = [f"{studies[s]['conditions']['C3']['fit']['m']:.2f}" for s in studies
            if studies[s].get('held_out')]
    return ', '.join(ours) + (f'; held out {", ".join(held)}' if held else '')


def _nav_solve(results: dict) -> str:
    block = results['c3_30_35_obstacles']
    return (f"{_ms(block['fatrop']['median_solve_time_s'])} fatrop, "
            f"{_ms(block['ipopt']['median_solve_time_s'])} IPOPT "
            f"(ratio {block['fatrop_over_ipopt_time']:.2f})")


def _paper_settings(results: dict) -> str:
    conditions = results['variants']['paper settings (--paper-settings)']['conditions']
    return ' / '.join(_pct(conditions[c]['success_rate']) for c in ('C1', 'C2', 'C3'))


def _fig4_iterations(results: dict) -> str:
    return ' / '.join(str(_fig4(results, 'fig4_a', c)['iterations'])
                      for c in ('C1', 'C2', 'C3', 'C4'))


def _fig4_c4_solve(results: dict) -> str:
    return f"{_fig4(results, 'fig4_a', 'C4')['median_solve_time_s']:.2f} s"


def _random_c4(results: dict) -> str:
    summary = results['random_summary']['C4']
    return f"{_pct(summary['success_rate'])} of {summary['trials']}"


def _c5_ratios(results: dict) -> str:
    rows = [row for row in results['c5_scan'] if row['c5_finished']]
    text = ' / '.join(f"{row['wall_time_ratio_c5_to_c4']:.0f}x" for row in rows)
    knots = ' / '.join(str(row['knots']) for row in rows)
    return f'{text} at {knots} knots'


def _graph_latency(results: dict) -> str:
    return (f"{_graph(results, 'C4')['end_to_trajectory_p50_s']:.3f} s / "
            f"{_graph(results, 'C2')['end_to_trajectory_p50_s']:.3f} s")


def _bridge_p99(results: dict) -> str:
    row = _by(results['summary']['bridge_latency'], 'coalesce_interval_ms', 1)
    return f"{row['p99_ms']:.2f} ms"


def _replay_p99(results: dict) -> str:
    row = _by(results['summary']['replay_timing'], 'rate_hz', 100.0)
    return f"{row['receipt_p99_ms']:.2f} ms"


def _sim_steps(results: dict) -> str:
    return f"{results['core_step']['steps_per_s']:,.0f} steps/s"


def _ik_median(results: dict) -> str:
    return f"{results['ik_per_waypoint']['median_ms']:.2f} ms"


def _fatrop_ratio(results: dict) -> str:
    block = results['solvers']
    return (f"{block['fatrop_over_ipopt_time']:.2f} ({block['fatrop']['median_solve_time_s']:.2f}"
            f" s / {block['ipopt']['median_solve_time_s']:.2f} s), plans within "
            f"{block['max_box_pose_difference']:.0e} m")


def _open_loop_worlds(results: dict) -> str:
    reached = {physics: sum(counts.values()) for physics, counts in results['success'].items()}
    runs = {physics: sum(1 for run in results['runs'] if run.get('physics') == physics)
            for physics in reached}
    return ', '.join(f'{physics} {reached[physics]} / {runs[physics]}' for physics in reached)


def _mujoco_rate(results: dict) -> str:
    return f"{results['mujoco_simulator_step']['real_time_factor_at_100_hz']:.1f}x real time"


def _soak(results: dict) -> str:
    def rate(node: dict) -> str:
        whole = f"{node['growth_mb_per_h']:.2f} MB/h"
        if 'second_half_growth_kb_per_min' not in node:
            return whole
        return f"{whole} ({node['second_half_growth_kb_per_min'] * 60 / 1024:.2f} in the 2nd half)"
    return ', '.join(f'{name} {rate(node)}' for name, node in results['nodes'].items())


def _crash_loss(results: dict) -> str:
    worst = {}
    for run in results['runs']:
        if run.get('rate_hz') == 100.0 and not run.get('error'):
            worst[run['storage']] = max(worst.get(run['storage'], 0.0), run['lost_s'])
    return ', '.join(f'{storage} {lost:.2f} s' for storage, lost in sorted(worst.items()))


def _repair(results: dict) -> str:
    summary = results['summary']
    return (f"{_pct(summary['c4_repair_success_rate'])} with repair, "
            f"{_pct(summary['c4_no_repair_success_rate'])} without, of "
            f"{summary['sessions']} keyboard sessions; median iterations "
            f"{summary['c4_repair_median_iterations_total']:.0f} / "
            f"{summary['c4_no_repair_median_iterations']:.0f}")


def _closed_loop(results: dict) -> str:
    reached = sum(1 for row in results['rows'] if row['mpc_reached'])
    opened = sum(1 for row in results['rows'] if row['open_reached'])
    runs = len(results['rows'])
    return (f"closed {reached} / {runs}, open {opened} / {runs} "
            f"({runs} of the grid's {results['covers']['grid_runs']} runs); loop solve "
            f"p95 {_ms(results['loop_solve_p95_s'])} (load "
            f"{results['machine']['load_average_1min']:.0f})")


def _mpc_profile(results: dict) -> str:
    # the planner's default: rti with its default settings (decision 0025)
    chosen = next(variant for variant in results['variants'].values()
                  if variant['settings'] == {'solver': 'rti'})['warm']
    return (f"warm CPU p50 / p95 {_ms(chosen['cpu_s']['p50'])} / "
            f"{_ms(chosen['cpu_s']['p95'])}, wall p95 {_ms(chosen['wall_s']['p95'])} "
            f"(load {results['machine']['load_average_1min']:.0f})")


def _graph_fresh(results: dict) -> str:
    row = next(row for row in results['conditions']
               if (row['condition'], row['execution']) == ('C4', 'open_loop'))
    load = row['load_average_1min']
    later = (f", {row['first_over_later_p50']:.2f} of a later plan in the same graph"
             if row.get('first_over_later_p50') is not None else '')
    return (f"{row['first_trajectory_p50_s']:.2f} s (solve {row['solve_time_p50_s']:.2f} s, "
            f"load average {min(load):.0f}-{max(load):.0f}{later})")


def _graph_mpc(results: dict, rate_hz: float = 20.0) -> str:
    rows = [row for row in results['conditions']
            if row['condition'] == 'C4' and row['mpc_rate_hz'] == rate_hz]
    return '; '.join(f"{row['mpc_solver']} {row['reached']} / {row['runs']} reached, loop "
                     f"{row['loop_rate_hz_p50']:.1f} Hz p50 (load "
                     f"{row['load_average_1min_end']:.0f})" for row in rows)


def _key_joy(results: dict) -> str:
    old, new = results['results'][0], results['results'][-1]
    return f"{new['median_s']:.2f} s (was {old['median_s']:.2f} s)"


RESULT_ROWS = (
    ResultRow('navigation, 130 worlds, success C1 / C2 / C3 (seed 0)', 'nav.json',
              _nav_rates, '56.15 / 98.46 / 98.46 %'),
    ResultRow('navigation, C3 iterations per obstacle m (seeds)', 'nav.json',
              _nav_gradients, '1.105 (target <= 0.55)'),
    ResultRow('navigation, C3 median solve at 30-35 obstacles', 'nav.json', _nav_solve,
              '<= 20 ms'),
    ResultRow('navigation, `--paper-settings` success C1 / C2 / C3', 'nav_sensitivity.json',
              _paper_settings, '56 / 98 / 98 %'),
    ResultRow('pushing fig4_a, IPOPT iterations C1 / C2 / C3 / C4', 'push_fig4.json',
              _fig4_iterations, '770 / 511 / 655 / never measured'),
    ResultRow('pushing fig4_a, C4 median solve', 'push.json', _fig4_c4_solve, '< 1 s'),
    ResultRow('pushing, random scenes, checked C4 plans', 'push.json', _random_c4, '>= 95 %'),
    ResultRow('pushing, C5 (bonmin) / C4 wall time, one-face push, quiet machine', 'push.json',
              _c5_ratios,
              '"intractable"'),
    ResultRow('pushing fig4_a C4, fatrop / IPOPT solve time (same declaration, same run)',
              'push_solvers.json', _fatrop_ratio, 'fatrop faster'),
    ResultRow('open loop in worlds that differ from the model, reached (model / MuJoCo)',
              'world.json', _open_loop_worlds, 'baseline for the closed loop'),
    ResultRow('MuJoCo physics in nextage_sim, 100 Hz ticks of 2 ms substeps', 'sim_world.json',
              _mujoco_rate, '> 1x real time'),
    ResultRow('C4 on imperfect keyboard demonstrations, checked plans', 'repair.json', _repair,
              '>= 95 %, median <= 40'),
    ResultRow('closed loop (MPC, 10 Hz) vs open loop in changed worlds, model physics, '
              'reached', 'closed_loop.json', _closed_loop, '>= 95 %; p95 <= 20 ms'),
    ResultRow('the same grid under MuJoCo physics, reached', 'closed_loop_mujoco.json',
              _closed_loop, '>= 95 %; p95 <= 20 ms'),
    ResultRow('closed loop on six held-out keyboard sessions (C4, model physics), reached',
              'closed_loop_heldout.json', _closed_loop, 'as the grid'),
    ResultRow("MPC horizon solve (rti, the planner's default; fig4_a C4 horizons, warm)",
              'mpc_profile.json',
              _mpc_profile, 'p95 <= 20 ms'),
    ResultRow('graph closed loop at 20 Hz (C4, warm runs): pushes reached, loop rate',
              'graph_mpc.json', _graph_mpc, '>= 20 Hz'),
    ResultRow('graph closed loop at 50 Hz (C4, warm runs): pushes reached, loop rate',
              'graph_mpc_50hz.json', partial(_graph_mpc, rate_hz=50.0), '50 Hz (stretch)'),
    ResultRow('key_joy: stop after releasing a held key, median', 'key_joy.json', _key_joy,
              'no 0.6 s overshoot'),
    ResultRow('graph, end of demonstration -> arm trajectory p50, C4 / C2', 'graph.json',
              _graph_latency, 'C4 <= 0.5 s'),
    ResultRow('graph from a fresh start, end of demonstration -> first arm trajectory p50, C4',
              'graph_fresh.json', _graph_fresh, '<= 0.5 s'),
    ResultRow('joy_bridge, device write -> `/joy` receipt p99', 'joy.json', _bridge_p99,
              '< 5 ms'),
    ResultRow('joy_replay, 100 Hz timing error p99', 'joy.json', _replay_p99, '< 2 ms'),
    ResultRow('simulator, tool FK + push step (one core)', 'sim.json', _sim_steps,
              '>= 1,000 steps/s'),
    ResultRow('IK per waypoint, median', 'sim.json', _ik_median, '<= 1 ms'),
    ResultRow('node memory growth over a 35 min soak', 'soak.json', _soak, 'flat'),
    ResultRow('joy_record killed (SIGKILL) at 100 Hz: recording lost, worst run',
              'crash_recording.json', _crash_loss, '<= 1 s'),
)


def load_results() -> dict[str, dict]:
    """Every bench/results/*.json by file name."""
    return {path.name: json.loads(path.read_text()) for path in sorted(RESULTS.glob('*.json'))}


def results_table(results: dict[str, dict]) -> str:
    """The README's results table (Markdown)."""
    lines = ['| what | ours | paper / target | from |', '|---|---|---|---|']
    for row in RESULT_ROWS:
        try:
            figure = row.figure(results[row.results_file])
        except (KeyError, IndexError, TypeError):
            figure = NOT_MEASURED
        lines.append(f'| {row.what} | {figure} | {row.target} | '
                     f'`bench/results/{row.results_file}` |')
    return '\n'.join(lines)


def readme_with_results(readme: str, table: str) -> str:
    """README text with the block between the results markers replaced by ``table``."""
    head, begin, rest = readme.partition(BEGIN)
    _, end, tail = rest.partition(END)
    if not begin or not end:
        raise ValueError(f'README.md has no {BEGIN} ... {END} block')
    return f'{head}{BEGIN}\n{table}\n{END}{tail}'


def _scalar(value: object) -> str:
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        return f'{value:.4g}'
    return str(value).replace('|', '\\|').replace('\n', ' ')


def _is_scalar(value: object) -> bool:
    return value is None or isinstance(value, (bool, int, float, str))


def _flat(prefix: str, value: object, out: list[tuple[str, str]]) -> None:
    if _is_scalar(value):
        out.append((prefix, _scalar(value)))
    elif isinstance(value, dict):
        for key, item in value.items():
            if key not in SKIPPED_KEYS and not str(key).endswith('_runs'):
                _flat(f'{prefix}.{key}' if prefix else str(key), item, out)
    elif isinstance(value, list) and all(_is_scalar(item) for item in value):
        out.append((prefix, ', '.join(_scalar(item) for item in value[:12])
                    + (' ...' if len(value) > 12 else '')))


def _row_table(rows: list[dict]) -> list[str]:
    columns = []
    for row in rows:
        for key, value in row.items():
            if _is_scalar(value) and key not in columns and not key.endswith('_runs'):
                columns.append(key)
    lines = ['| ' + ' | '.join(columns) + ' |', '|' + '---|' * len(columns)]
    for row in rows:
        lines.append('| ' + ' | '.join(_scalar(row.get(column, '')) for column in columns)
                     + ' |')
    return lines


def _machine_line(results: dict) -> str:
    machine = results.get('machine')
    if isinstance(machine, dict):
        keys = ('cpu', 'processor', 'cores_visible', 'cpus', 'platform', 'python',
                'load_average_1min', 'rmw', 'date_utc', 'note')
        parts = [f'{key} {_scalar(machine[key])}' for key in keys if key in machine]
        return '; '.join(parts)
    return _scalar(machine) if machine is not None else 'not recorded'


def benchmarks_markdown(results: dict[str, dict]) -> str:
    """docs/benchmarks.md: every results file, its machine, its date, its figures."""
    lines = ['# Benchmark results', '',
             'Generated by `python scripts/generate_docs.py` from `bench/results/*.json`;',
             'each file is written by the `bench/` script of the same name (`make bench`',
             'runs them all). Discussion of each benchmark is in the page of its topic.', '']
    for name, data in results.items():
        lines += [f'## `{name}`', '', f'Machine: {_machine_line(data)}.', '']
        date = data.get('date_utc') or data.get('measured')
        if date is None and isinstance(data.get('machine'), dict):
            date = data['machine'].get('date_utc')
        lines += [f'Date: {date if date else "not recorded in the file"}.', '']
        scalars: list[tuple[str, str]] = []
        for key, value in data.items():
            if key == 'machine' or key in SKIPPED_KEYS:
                continue
            if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
                lines += [f'### {key}', ''] + _row_table(value) + ['']
            else:
                _flat(key, value, scalars)
        if scalars:
            lines += ['| figure | value |', '|---|---|']
            lines += [f'| {key} | {value} |' for key, value in scalars]
            lines.append('')
    return '\n'.join(lines).rstrip() + '\n'


# (package, executable, module holding PARAMETERS, module of parameter_rows, topic page)
NODES = (
    ('joystick_bridge', 'joy_bridge', 'joystick_bridge.nodes.joy_bridge',
     'joystick_bridge.nodes.parameters', 'joystick.md'),
    ('joystick_bridge', 'key_joy', 'joystick_bridge.nodes.key_joy',
     'joystick_bridge.nodes.parameters', 'joystick.md'),
    ('joystick_bridge', 'joy_record', 'joystick_bridge.nodes.joy_record',
     'joystick_bridge.nodes.parameters', 'joystick.md'),
    ('joystick_bridge', 'joy_replay', 'joystick_bridge.nodes.joy_replay',
     'joystick_bridge.nodes.parameters', 'joystick.md'),
    ('shared_autonomy_planner', 'heuristic_model',
     'shared_autonomy_planner.nodes.heuristic_model_node',
     'shared_autonomy_planner.nodes.parameters', 'graph.md'),
    ('shared_autonomy_planner', 'planner', 'shared_autonomy_planner.nodes.planner_node',
     'shared_autonomy_planner.nodes.parameters', 'graph.md'),
    ('shared_autonomy_planner', 'scene_viewer', 'shared_autonomy_planner.nodes.scene_viewer_node',
     'shared_autonomy_planner.nodes.parameters', 'graph.md'),
    ('pusher_sim', 'nextage_sim', 'pusher_sim.nextage_sim_node',
     'shared_autonomy_planner.nodes.parameters', 'simulator.md'),
)


def _cell(value: object) -> str:
    if isinstance(value, str):
        return f'`{value}`' if value else "`''`"
    if isinstance(value, bool):
        return '`true`' if value else '`false`'
    if isinstance(value, (list, tuple)):
        return '`[' + ', '.join(str(item) for item in value) + ']`'
    return f'`{value}`'


def node_page(package: str, executable: str, module_name: str, rows_module: str,
              topic_page: str) -> str:
    """The Markdown page of one node: what it is and its parameter table, from its code."""
    module = importlib.import_module(module_name)
    rows = importlib.import_module(rows_module).parameter_rows(module.PARAMETERS)
    summary = (module.__doc__ or '').strip().split('\n\n')[0].replace('\n', ' ')
    lines = [f'# `{executable}` ({package})', '',
             "Generated by `python scripts/generate_docs.py` from the node's `PARAMETERS`",
             f'table in `{module_name}`; `{executable} --help` prints the same.', '',
             summary, '',
             '```bash',
             f'ros2_ws/install/{package}/lib/{package}/{executable} --ros-args '
             '[-p name:=value ...] [--params-file FILE]',
             f'# with a full ROS 2 install: ros2 run {package} {executable} --ros-args ...',
             '```', '',
             '| parameter | type | default | meaning |', '|---|---|---|---|']
    for row in rows:
        description = ' '.join(str(row.description).split()).replace('|', '\\|')
        lines.append(f'| `{row.name}` | {row.type} | {_cell(row.default)} | {description} |')
    lines += ['', f'Topics, behaviour and tests: [{topic_page}](../{topic_page}).']
    return '\n'.join(lines) + '\n'


def node_pages() -> dict[str, str]:
    """docs/nodes/<executable>.md for every node, and docs/nodes/README.md listing them."""
    pages = {f'{node[1]}.md': node_page(*node) for node in NODES}
    index = ['# Node pages', '', 'One page per node, generated from its code.', '',
             '| node | package |', '|---|---|']
    index += [f'| [`{exe}`]({exe}.md) | {package} |' for package, exe, *_ in NODES]
    pages['README.md'] = '\n'.join(index) + '\n'
    return pages


def generated_files() -> dict[Path, str]:
    """Every generated file and the text it must hold."""
    results = load_results()
    files = {README: readme_with_results(README.read_text(), results_table(results)),
             BENCHMARKS: benchmarks_markdown(results)}
    for name, text in node_pages().items():
        files[NODES_DIR / name] = text
    return files


def main(argv: list[str] | None = None) -> int:
    """Write the generated files, or with ``--check`` list those that differ (exit 1)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--check', action='store_true',
                        help='write nothing; exit 1 when a generated file is out of date')
    args = parser.parse_args(argv)
    stale = []
    for path, text in generated_files().items():
        current = path.read_text() if path.exists() else None
        if current == text:
            continue
        stale.append(path.relative_to(REPO))
        if not args.check:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
    for path in stale:
        print(f'generate_docs: {"out of date" if args.check else "wrote"} {path}')
    return 1 if args.check and stale else 0


if __name__ == '__main__':
    sys.exit(main())
