"""House rules that the code keeps (the architecture issue's 'done when'): no function
over 50 lines, and no branch on a deck's name outside its geometry descriptor."""
import ast
from pathlib import Path

from dem_inputs.geometries import GEOMETRIES

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("rheo_model", "dem_inputs", "validation", "rheo_cli", "benchmarks")
MAX_FUNCTION_LINES = 50
"""Past about 50 lines a function wants to become an object or several functions."""


def _modules():
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            yield path.relative_to(ROOT), ast.parse(path.read_text())


def test_no_function_is_over_50_lines():
    long = [f"{path}:{node.lineno} {node.name} ({node.end_lineno - node.lineno + 1} lines)"
            for path, tree in _modules() for node in ast.walk(tree)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert long == []


def test_no_code_compares_with_a_deck_name_outside_the_geometries():
    """`deck == "chute"` and its kin belong to the descriptor (dem_inputs/geometries): ask the
    geometry (geometry_of(deck).angle, .profile, .scored_by(...)) instead."""
    names = set(GEOMETRIES)
    found = []
    for path, tree in _modules():
        if path.parts[:2] == ("dem_inputs", "geometries"):
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.Compare):
                operands = [node.left, *node.comparators]
                constants = [c.value for o in operands for c in
                             ([o] if isinstance(o, ast.Constant) else getattr(o, "elts", []))
                             if isinstance(c, ast.Constant)]
                if names & {c for c in constants if isinstance(c, str)}:
                    found.append(f"{path}:{node.lineno}")
    assert found == []


def _singles_out(node, kinds):
    """Whether an AST node names one measurement kind: MEASUREMENTS["field"], or a
    `measurement` (a name or attribute) compared with a kind's name."""
    if isinstance(node, ast.Subscript):
        return (isinstance(node.value, ast.Name) and node.value.id == "MEASUREMENTS"
                and isinstance(node.slice, ast.Constant) and node.slice.value in kinds)
    if not isinstance(node, ast.Compare):
        return False
    operands = [node.left, *node.comparators]
    measured = any(getattr(o, "id", getattr(o, "attr", None)) == "measurement" for o in operands)
    return measured and any(isinstance(o, ast.Constant) and o.value in kinds for o in operands)


def test_no_code_singles_out_a_measurement_kind_outside_its_module():
    """`measurement == "field"` and MEASUREMENTS["field"] belong to the kind's own module
    (validation/post/measurements): loop over the registry, or ask the kind
    (Measurement.written_by_run, .reader, .origin, ...) instead (issue 31: adding the
    split-bottom field took edits in eight files that did)."""
    from validation.post import MEASUREMENTS

    found = [f"{path}:{node.lineno}" for path, tree in _modules()
             if path.parts[:3] != ("validation", "post", "measurements")
             for node in ast.walk(tree) if _singles_out(node, set(MEASUREMENTS))]
    assert found == []
