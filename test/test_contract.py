"""The contract's names: defined once (``uarm_control/contract.py``), documented, never respelled."""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from uarm_control import contract

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "uarm_control"
INTERFACES = ROOT.parent / "shared" / "INTERFACES.md"

TOPICS = [contract.JOINT_STATES, contract.COMMANDS, contract.DISTURBANCE, contract.REFERENCE, contract.PHASE,
          contract.CLOCK, contract.ACTUATORS]
SERVICES = [contract.RESET_SERVICE, contract.START_SERVICE, contract.brake_service("joint1"),
            contract.motor_service("joint3")]
NODES = [contract.PLANT_NODE, contract.PLANT_SERVICES_NODE, contract.CONTROLLER_NODE, contract.DISTURBANCE_NODE,
         contract.RECORDER_NODE]
#: values compared whole (a short word such as "none" or "ct" may be part of other strings)
VALUES = [*contract.LAWS, *contract.DISTURBANCE_PROFILES, *contract.UARM_JOINTS, *contract.PLANT_MODES,
          *contract.MODELS, contract.ARRAY_STAMP_PREFIX]
#: a line that says why its literal is not the contract's name (e.g. the English word "none")
ALLOW = "# not a contract name:"
#: names searched inside every string (they cannot occur by accident), relative (``joint_states``)
#: and as in the root namespace (``/joint_states``)
_NAMES = TOPICS + NODES + [contract.RESET_SERVICE, contract.START_SERVICE, contract.ARRAY_STAMP_PREFIX]
PATTERNS = [re.compile(rf"(?<![\w/]){re.escape(name)}(?![\w/])")
            for name in {*_NAMES, *(contract.resolve(n) for n in TOPICS + SERVICES[:2])}]
PATTERNS.append(re.compile(r"(?<![\w])/?uarm/joint\d/(brake|motor)"))

#: the modules that define the names, and the seed's own data (its tables are keyed by them)
OWNERS = {PACKAGE / "contract.py", PACKAGE / "seed000.py"}


def _docstring_nodes(tree: ast.AST) -> set[int]:
    """Strings that stand alone as statements: module, class, function and attribute docstrings."""
    return {id(node.value) for node in ast.walk(tree)
            if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)
            and isinstance(node.value.value, str)}


def literal_spellings(path: Path) -> list[tuple[int, str]]:
    """``(line, string)`` of every string literal in ``path`` (docstrings excepted) that spells a
    contract name: equal to a contract value, or containing a topic, service or node name."""
    source = path.read_text()
    lines = source.splitlines()
    tree = ast.parse(source, str(path))
    docstrings = _docstring_nodes(tree)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings:
            if ALLOW in lines[node.lineno - 1]:
                continue
            text = node.value
            if text in VALUES or any(p.search(text) for p in PATTERNS):
                found.append((node.lineno, text))
    return sorted(found)


def test_the_literal_check_finds_what_it_should():
    sample = ROOT / "test" / "_literal_sample.py"
    sample.write_text('"""/joint_states in a docstring is fine."""\nA = "/joint_states"\n'
                      'B = f"on {A} and /uarm/joint2/brake"\n'
                      'C = "none"\nD = "nonetheless /joint_states_x"\nE = "none"  # not a contract name: the word\n')
    try:
        assert [line for line, _ in literal_spellings(sample)] == [2, 3, 4]
    finally:
        sample.unlink()


def test_no_contract_name_is_spelled_as_a_literal_outside_the_contract():
    offenders = {str(path.relative_to(ROOT)): literal_spellings(path)
                 for path in sorted(PACKAGE.rglob("*.py")) if path not in OWNERS}
    offenders = {path: found for path, found in offenders.items() if found}
    assert not offenders, f"contract names spelled as literals (import them from uarm_control.contract): {offenders}"


def test_phase_values_are_the_contracts():
    assert {p.name: int(p) for p in contract.Phase} == {"IDLE": 0, "PHASE1": 1, "PHASE2": 2, "DONE": 3, "FAULT": 255}


@pytest.mark.parametrize("document", [ROOT / "README.md", INTERFACES], ids=["README", "INTERFACES"])
def test_every_name_is_documented(document):
    if not document.exists():
        assert document == INTERFACES, f"{document} is missing"
        pytest.fail(f"{document} (the external contract) must sit beside the project, as in CI")
    text = document.read_text()
    ours = {contract.ACTUATORS, contract.START_SERVICE, contract.PLANT_SERVICES_NODE, contract.SQUARE,
            contract.STEPS_CHIRPS}
    for name in TOPICS + NODES + [contract.RESET_SERVICE, contract.START_SERVICE, *contract.LAWS,
                                  *contract.DISTURBANCE_PROFILES, *contract.PLANT_MODES, *contract.MODELS,
                                  *contract.EXECUTABLES.values()]:
        if document == INTERFACES and name in ours:
            continue
        assert name in text, f"{name!r} is not in {document.name}"
    for msgtype in contract.TOPIC_TYPES.values():
        assert msgtype.replace("/msg/", "/") in text or msgtype in text, msgtype


def test_array_stamp_label_round_trip():
    assert contract.array_stamp_label(5_000_000) == "stamp_ns=5000000"  # the wire format (README)
    assert contract.parse_array_stamp_label("stamp_ns=5000000") == 5_000_000
    for label in ("", "stamp_ns=", "stamp_ns=12x", "x=5"):
        assert contract.parse_array_stamp_label(label) is None
