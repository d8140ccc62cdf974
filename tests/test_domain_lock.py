"""The domain claim of the graph harness: private lock directory, no links followed."""

import os
from pathlib import Path
import subprocess
import sys

import pytest

from shared_autonomy_planner.harness.domain import claim_free_domain_id, DOMAIN_IDS, LOCK_DIR


def test_claims_in_one_process_and_in_another_never_share_a_domain(tmp_path):
    locks = tmp_path / 'locks'
    first, second = claim_free_domain_id(locks), claim_free_domain_id(locks)
    assert first != second and {first, second} <= set(DOMAIN_IDS)
    assert oct(os.stat(locks).st_mode & 0o777) == oct(0o700)
    child = subprocess.run(
        [sys.executable, '-c', 'import sys; from shared_autonomy_planner.harness.domain import '
         'claim_free_domain_id; print(claim_free_domain_id(sys.argv[1]))', str(locks)],
        capture_output=True, text=True, check=True)
    assert int(child.stdout) not in (first, second)


def test_a_link_planted_in_place_of_a_lock_file_is_refused_and_its_target_untouched(tmp_path):
    locks = tmp_path / 'locks'
    locks.mkdir(mode=0o700)
    victim = tmp_path / 'precious.txt'
    victim.write_text('keep me\n')
    for domain_id in DOMAIN_IDS:
        (locks / f'{domain_id}.lock').symlink_to(victim)
    with pytest.raises(PermissionError, match='symbolic link'):
        claim_free_domain_id(locks)
    assert victim.read_text() == 'keep me\n'


def test_a_lock_directory_that_is_a_link_or_writable_by_others_is_refused(tmp_path):
    real = tmp_path / 'real'
    real.mkdir(mode=0o700)
    link = tmp_path / 'link'
    link.symlink_to(real)
    with pytest.raises(PermissionError, match='not a directory'):
        claim_free_domain_id(link)
    shared = tmp_path / 'shared'
    shared.mkdir()
    shared.chmod(0o777)
    with pytest.raises(PermissionError, match='writable by others'):
        claim_free_domain_id(shared)


def test_the_default_lock_directory_is_the_users_own():
    assert LOCK_DIR.name == f'sa_domain_locks-{os.getuid()}'
    info = os.lstat(LOCK_DIR)   # this session's conftest claimed a domain there
    assert info.st_uid == os.getuid() and info.st_mode & 0o077 == 0


@pytest.mark.parametrize(('given', 'expected'), [(None, 'LOCALHOST'), ('', 'LOCALHOST'),
                                                 ('SUBNET', 'SUBNET')])
def test_nodes_and_env_sh_discover_on_localhost_unless_told_otherwise(given, expected):
    from joystick_bridge.nodes.lifecycle import localhost_unless_set
    from shared_autonomy_planner.nodes.entry import apply_network_defaults

    for default in (apply_network_defaults, localhost_unless_set):
        environ = {} if given is None else {'ROS_AUTOMATIC_DISCOVERY_RANGE': given}
        assert default(environ) == expected == environ['ROS_AUTOMATIC_DISCOVERY_RANGE']
    env = {'PATH': os.environ['PATH'], 'HOME': os.environ.get('HOME', '/root')}
    if given is not None:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = given
    root = Path(__file__).resolve().parents[1]
    shown = subprocess.run(['bash', '-c', f'source {root}/env.sh && '
                            'echo "$ROS_AUTOMATIC_DISCOVERY_RANGE"'], env=env,
                           capture_output=True, text=True, check=True).stdout.strip()
    assert shown == expected
