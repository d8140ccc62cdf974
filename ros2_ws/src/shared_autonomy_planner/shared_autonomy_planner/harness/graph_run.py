"""The processes of one node-graph run, as the demo, the graph benchmark and tests start them.

Each node runs as its installed executable (``<prefix>/lib/<pkg>/<exe>``, what
``ros2 run`` starts) with its installed parameter file (``share/<pkg>/config/<node>.yaml``)
as ``--params-file``, what four terminals would do. ``ProcessGroup`` stops every process it
started, in order, also on failure or Ctrl-C.
"""

from dataclasses import dataclass, field
import os
from pathlib import Path
import signal
import subprocess
import time

from ament_index_python.packages import get_package_prefix, get_package_share_directory

STOP_GRACE_S = 10.0   # s a node gets to exit on SIGINT before SIGTERM, then SIGKILL


def installed_executable(package: str, executable: str) -> Path:
    """Where colcon installed ``executable`` of ``package`` (``ros2 run`` looks there)."""
    return Path(get_package_prefix(package)) / 'lib' / package / executable


def installed_params_file(package: str, node: str) -> Path:
    """The node's parameter file in its package's share directory."""
    return Path(get_package_share_directory(package)) / 'config' / f'{node}.yaml'


@dataclass(frozen=True)
class NodeCommand:
    """One node process: which executable, which parameter file, which overrides."""

    package: str
    executable: str
    params_file: Path | None = None                     # default: the installed one
    overrides: tuple = ()                               # ((name, value), ...)

    def argv(self) -> list[str]:
        """The command line: the installed executable, --params-file and ``-p`` overrides."""
        params_file = self.params_file or installed_params_file(self.package, self.executable)
        argv = [str(installed_executable(self.package, self.executable)), '--ros-args',
                '--params-file', str(params_file)]
        for name, value in self.overrides:
            argv += ['-p', f'{name}:={value}']
        return argv


def graph_commands(condition: str, scenario: str, solver: str = '',
                   demonstration_dir: str = '', extra: dict | None = None) -> dict:
    """The three long-running nodes in start order (sim, heuristic model, planner).

    Every node gets ``scenario``; the planner ``condition`` (and ``solver`` if given);
    the heuristic model writes to ``demonstration_dir`` (if given). ``extra`` maps a node
    name to more ``(name, value)`` overrides.
    """
    extra = extra or {}
    shared = (('scenario', scenario),)
    model = shared + ((('output_dir', demonstration_dir),) if demonstration_dir else ())
    planner = shared + (('condition', condition),) + ((('solver', solver),) if solver else ())
    return {
        'nextage_sim': NodeCommand('pusher_sim', 'nextage_sim',
                                   overrides=shared + tuple(extra.get('nextage_sim', ()))),
        'heuristic_model': NodeCommand(
            'shared_autonomy_planner', 'heuristic_model',
            overrides=model + tuple(extra.get('heuristic_model', ()))),
        'planner': NodeCommand('shared_autonomy_planner', 'planner',
                               overrides=planner + tuple(extra.get('planner', ()))),
    }


def replay_command(session: str, subscribers: int = 2, extra: tuple = ()) -> NodeCommand:
    """joy_replay of ``session``, waiting for ``subscribers`` on /joy, stamps as recorded.

    Two subscribers by default: heuristic_model and the watcher. The recorded stamps
    carry the recording's timing to heuristic_model exactly, so the demonstration is the
    one the session gives offline, whatever the machine's load.
    """
    return NodeCommand('joystick_bridge', 'joy_replay', overrides=(
        ('bag', session), ('wait_for_subscribers', subscribers), ('restamp', 'false'),
        *extra))


def graph_environment(claim_domain=None) -> dict:
    """The caller's environment for the graph's processes; it stays on this machine.

    Without a ROS_DOMAIN_ID of the caller's, the graph gets a domain no other demo, bench
    or test session on this machine holds (``claim_domain``, default
    ``harness.domain.claim_free_domain_id``), so that concurrent runs never cross-talk.
    This process's environment gets the same domain and discovery range.
    """
    if claim_domain is None:
        from shared_autonomy_planner.harness.domain import claim_free_domain_id
        claim_domain = claim_free_domain_id
    env = dict(os.environ)
    if not env.get('ROS_DOMAIN_ID'):
        env['ROS_DOMAIN_ID'] = str(claim_domain())
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    for key in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'RMW_IMPLEMENTATION'):
        os.environ[key] = env[key]
    env['PYTHONUNBUFFERED'] = '1'
    return env


@dataclass
class ProcessGroup:
    """The processes a run started, so that every one of them is stopped."""

    log_dir: Path
    cwd: Path | None = None                             # working directory of the nodes
    processes: dict = field(default_factory=dict)       # name -> Popen
    logs: dict = field(default_factory=dict)            # name -> open log file

    def start(self, name: str, command: NodeCommand, env: dict) -> subprocess.Popen:
        """Start ``command`` as ``name``, its output to ``log_dir/<name>.log``."""
        log = open(Path(self.log_dir) / f'{name}.log', 'w')  # noqa: SIM115 - closed in stop_all
        self.logs[name] = log
        # A session of its own: the terminal's Ctrl-C reaches the caller only, which then
        # stops the nodes in order instead of all of them dying at once.
        self.processes[name] = subprocess.Popen(
            command.argv(), cwd=self.cwd, env=env, stdout=log, stderr=subprocess.STDOUT,
            start_new_session=True)
        return self.processes[name]

    def exited(self, name: str) -> bool:
        """Whether the process started as ``name`` has ended."""
        return self.processes[name].poll() is not None

    def failed_early(self) -> list[str]:
        """Names of nodes (not joy_replay, which ends by design) that have exited."""
        return [name for name, process in self.processes.items()
                if not name.startswith('joy_replay') and process.poll() is not None]

    def stop_all(self) -> dict:
        """SIGINT every live process, then SIGTERM, then SIGKILL; return exit codes."""
        for process in self.processes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        for escalate in (signal.SIGTERM, signal.SIGKILL):
            deadline = time.monotonic() + STOP_GRACE_S
            while time.monotonic() < deadline and any(
                    process.poll() is None for process in self.processes.values()):
                time.sleep(0.05)
            for process in self.processes.values():
                if process.poll() is None:
                    process.send_signal(escalate)
        codes = {name: process.wait() for name, process in self.processes.items()}
        for log in self.logs.values():
            log.close()
        return codes

    def log_tail(self, name: str, lines: int = 15) -> str:
        """The last ``lines`` of a process's log, indented."""
        text = (Path(self.log_dir) / f'{name}.log').read_text(errors='replace').splitlines()
        return '\n'.join(f'    {line}' for line in text[-lines:])


def spin_until_shutdown(executor, context) -> None:
    """Spin ``executor`` until ``context`` shuts down (the body of a spinner thread)."""
    while context.ok():
        try:
            executor.spin_once(timeout_sec=0.1)
        except Exception:  # noqa: BLE001 - context shut down under the spinner
            if context.ok():
                raise
            return


def reset_cycle(node, timeout_s: float = 30.0) -> None:
    """Start a new cycle as an operator does: the box back and the arm home
    (/nextage_sim/reset), then the model's virtual scene onto the measured box
    (/heuristic_model/reset). It returns when both have answered: the waiting model
    follows /box/pose, so the reset box reaches it (and the planner) on the sim's next
    sample, in either order (decision 0022). ``node`` must be spun by another thread;
    raises RuntimeError when a service is not offered or does not succeed."""
    from std_srvs.srv import Trigger

    for service in ('/nextage_sim/reset', '/heuristic_model/reset'):
        client = node.create_client(Trigger, service)
        try:
            if not client.wait_for_service(timeout_sec=timeout_s):
                raise RuntimeError(f'{service} is not offered')
            future = client.call_async(Trigger.Request())
            deadline = time.monotonic() + timeout_s
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.02)
            if not future.done() or not future.result().success:
                raise RuntimeError(f'{service} did not succeed within {timeout_s:.0f} s')
        finally:
            node.destroy_client(client)
