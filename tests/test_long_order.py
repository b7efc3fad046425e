"""The root conftest.py runs the ``long`` tests first, longest first, and checks the marker."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import SimpleNamespace

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _conftest():
    spec = importlib.util.spec_from_file_location("_root_conftest", ROOT / "conftest.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _item(nodeid: str, *args: object, marked: bool = True) -> SimpleNamespace:
    mark = SimpleNamespace(args=args) if marked else None
    return SimpleNamespace(nodeid=nodeid,
                           get_closest_marker=lambda name: mark if name == "long" else None)


def test_long_tests_run_first_longest_first_the_rest_keep_their_order() -> None:
    items = [_item("a", marked=False), _item("b", 4), _item("c", marked=False),
             _item("d", 35.5), _item("e", 4), _item("f", marked=False)]
    _conftest().pytest_collection_modifyitems(None, items)
    assert [i.nodeid for i in items] == ["d", "b", "e", "a", "c", "f"]


@pytest.mark.parametrize("args", [(), (0,), (-1.0,), ("10",), (True,), (4, 2)])
def test_long_marker_takes_one_positive_number(args: tuple) -> None:
    with pytest.raises(pytest.UsageError, match=r"t\.py::x: @pytest.mark.long takes one "
                                                r"positive number.*got"):
        _conftest().pytest_collection_modifyitems(None, [_item("t.py::x", *args)])


def test_this_session_runs_its_long_tests_first(request: pytest.FixtureRequest) -> None:
    secs = [item.get_closest_marker("long") for item in request.session.items]
    cpu = [m.args[0] if m is not None else 0 for m in secs]
    assert cpu == sorted(cpu, reverse=True)
