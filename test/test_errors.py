"""One base for the package's own errors (issue 23.5), and what a tool does with one."""
from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import uarm_control
from uarm_control.cli.common import USER_ERROR, command
from uarm_control.errors import UarmError


def _package_exceptions() -> list[type]:
    """Every exception class defined in a module of the package."""
    found = []
    for info in pkgutil.walk_packages(uarm_control.__path__, "uarm_control."):
        if info.name.startswith("uarm_control.nodes") or info.name.startswith("uarm_control.harness"):
            continue  # rclpy shells (they define no exception class: checked by the AST scan below)
        module = importlib.import_module(info.name)
        found += [obj for _, obj in inspect.getmembers(module, inspect.isclass)
                  if issubclass(obj, BaseException) and obj.__module__ == info.name]
    return found


def test_every_error_of_the_package_is_a_uarm_error_and_keeps_its_builtin_base():
    errors = _package_exceptions()
    assert len(errors) >= 16, errors
    assert all(issubclass(e, UarmError) for e in errors), [e for e in errors if not issubclass(e, UarmError)]
    from uarm_control.scoring.bagdata import BagError
    from uarm_control.synthesis.bounded import SynthesisTimeout
    from uarm_control.wire import MalformedMessage
    assert issubclass(BagError, ValueError) and issubclass(MalformedMessage, ValueError)
    assert issubclass(SynthesisTimeout, TimeoutError)


def test_the_rclpy_shells_define_no_exception_class():
    import ast
    from pathlib import Path
    root = Path(uarm_control.__file__).parent
    for path in [*sorted((root / "nodes").glob("*.py")), *sorted((root / "harness").glob("*.py"))]:
        classes = [n for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.ClassDef)]
        bases = {ast.unparse(b) for c in classes for b in c.bases}
        assert not bases & {"Exception", "ValueError", "RuntimeError", "TimeoutError", "OSError"}, path


def test_a_tool_reports_a_uarm_error_in_one_line_with_exit_status_2(capsys):
    class Infeasible(UarmError, RuntimeError):
        pass

    @command
    def main(argv=None):
        raise Infeasible("the LMIs have no solution")

    assert main([]) == USER_ERROR == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith(": error: Infeasible: the LMIs have no solution"), err


def test_any_other_error_is_not_swallowed():
    @command
    def main(argv=None):
        raise ZeroDivisionError("a bug")

    with pytest.raises(ZeroDivisionError):
        main([])
