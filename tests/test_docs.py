"""The docs stay true: generated parts equal the code and results, links stay inside."""

from pathlib import Path
import re

import pytest
from script_module import script_module

REPO = Path(__file__).resolve().parents[1]
README_MAX_LINES = 250
LINK = re.compile(r'\]\(([^)#\s]+)(?:#[^)]*)?\)')


def _generator():
    return script_module('scripts/generate_docs.py', 'generate_docs')


def _documents():
    return [REPO / 'README.md'] + sorted((REPO / 'docs').rglob('*.md'))


def test_readme_is_a_front_page():
    lines = (REPO / 'README.md').read_text().splitlines()
    assert len(lines) <= README_MAX_LINES
    assert lines[2:6] == ['```bash',
                          'make demo    # the full node graph on a shipped joystick session: '
                          'prints what was planned and how it went',
                          'make test    # sets up everything from nothing (venv, pinned '
                          'installs, colcon build), then runs the tests',
                          '```']


@pytest.mark.parametrize('path', _generator().generated_files(), ids=lambda p: p.name)
def test_generated_file_is_up_to_date(path):
    expected = _generator().generated_files()[path]
    assert path.exists(), f'{path} missing: run python scripts/generate_docs.py'
    assert path.read_text() == expected, \
        f'{path.relative_to(REPO)} is stale: run python scripts/generate_docs.py'


def test_results_table_reads_every_row_from_the_results():
    generator = _generator()
    table = generator.results_table(generator.load_results())
    assert generator.NOT_MEASURED not in table


def test_results_table_says_when_a_file_is_missing():
    generator = _generator()
    table = generator.results_table({})
    assert table.count(generator.NOT_MEASURED) == len(generator.RESULT_ROWS)


@pytest.mark.parametrize('document', _documents(), ids=lambda p: str(p.relative_to(REPO)))
def test_links_point_inside_the_repository(document):
    text = document.read_text()
    for name in ('DESIGN.md', 'KINEMATICS.md', '../shared', 'shared/nextage'):
        assert name not in text, f'{document.name} points outside the repository: {name}'
    for target in LINK.findall(text):
        if target.startswith(('http://', 'https://', 'mailto:')):
            continue
        resolved = (document.parent / target).resolve()
        assert resolved.exists(), f'{document.name}: link to missing {target}'
        assert REPO in resolved.parents or resolved == REPO, \
            f'{document.name}: link outside the repository: {target}'
