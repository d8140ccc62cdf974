"""Reading YAML documents at the boundary, with one-line errors."""

from pathlib import Path

import yaml

from shared_autonomy_planner.errors import ScenarioError


def load_yaml_mapping(path):
    """The top-level mapping of a YAML file; ``ScenarioError`` when it is not one."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f'{path}: no such file')
    try:
        document = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        raise ScenarioError(f'{path}: not valid YAML{where}') from None
    if not isinstance(document, dict):
        raise ScenarioError(f'{path}: expected a mapping at the top level')
    return document
