"""Reading YAML documents at the boundary, with one-line errors."""

from pathlib import Path

import yaml

from shared_autonomy_planner.errors import ScenarioError

MAX_FILE_BYTES = 1 << 20   # a scenario, settings or robot file is a few kB
MAX_DEPTH = 50             # nesting of lists and mappings; ours nest four deep


def load_yaml_mapping(path) -> dict:
    """The top-level mapping of a YAML file; ``ScenarioError`` when it is not one.

    One line for each way a file can be wrong: missing, a directory, larger than
    ``MAX_FILE_BYTES``, not UTF-8 text (a binary file), not YAML, nested deeper than
    ``MAX_DEPTH``, or not a mapping.
    """
    path = Path(path)
    if path.is_dir():
        raise ScenarioError(f'{path}: is a directory, not a YAML file')
    if not path.is_file():
        raise ScenarioError(f'{path}: no such file')
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise ScenarioError(f'{path}: {size} bytes, above the limit of {MAX_FILE_BYTES} for '
                            'a YAML file')
    try:
        text = path.read_bytes().decode('utf-8')
    except UnicodeDecodeError:
        raise ScenarioError(f'{path}: not a text file (not UTF-8): a binary file?') from None
    if _nesting(text) > MAX_DEPTH:
        raise ScenarioError(f'{path}: nested deeper than {MAX_DEPTH} levels')
    try:
        document = yaml.safe_load(text)
    except RecursionError:
        raise ScenarioError(f'{path}: nested deeper than {MAX_DEPTH} levels') from None
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        raise ScenarioError(f'{path}: not valid YAML{where}') from None
    if not isinstance(document, dict):
        raise ScenarioError(f'{path}: expected a mapping at the top level')
    return document


def _nesting(text):
    """An upper bound on the flow-style nesting depth ([ and { not closed), cheaply."""
    depth = deepest = 0
    for character in text:
        if character in '[{':
            depth += 1
            deepest = max(deepest, depth)
        elif character in ']}':
            depth = max(0, depth - 1)
    return deepest
