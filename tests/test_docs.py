"""The project's documents: the API reference builds from the docstrings, and the method
document (docs/method.md) names every log column and metric the code writes."""

from __future__ import annotations

import html
import importlib.util
import inspect
import re
import sys
from pathlib import Path

import pytest

from predforce.control.ground import GroundStation
from predforce.control.onboard import OnboardLoop
from predforce.logschema import log_columns
from predforce.metrics import METRIC_KEYS

REPO = Path(__file__).resolve().parents[1]
METHOD = (REPO / "docs" / "method.md").read_text()


def _load_build_script():
    spec = importlib.util.spec_from_file_location("docs_build", REPO / "docs" / "build.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _text(page: Path) -> str:
    """The page's text with tags dropped and entities decoded, whitespace collapsed."""
    return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", page.read_text())).split())


def _sentence(obj: object) -> str:
    """The first line of an object's docstring, whitespace collapsed."""
    doc = inspect.getdoc(obj)
    assert doc, f"{obj} has no docstring"
    return " ".join(doc.splitlines()[0].split())


def test_api_reference_has_the_controller_pages(tmp_path: Path) -> None:
    pytest.importorskip("pdoc", reason="pdoc is not installed (pip install 'predforce[docs]')")
    out = _load_build_script().build(tmp_path / "api")
    for cls, page in (
        (OnboardLoop, out / "predforce" / "control" / "onboard.html"),
        (GroundStation, out / "predforce" / "control" / "ground.html"),
    ):
        assert page.is_file(), f"no page {page.relative_to(out)}"
        text = _text(page)
        assert f"class {cls.__name__}" in text
        assert _sentence(cls) in text  # the class docstring
        assert _sentence(cls.step) in text  # and a method's
    assert (out / "index.html").is_file()
    # Sub-subpackages whose __all__ does not list their modules are documented too.
    assert (out / "predforce" / "control" / "devices" / "gamepad.html").is_file()


def test_method_document_names_every_log_column_and_metric() -> None:
    for column in log_columns(nq=0):
        assert f"`{column}`" in METHOD, f"docs/method.md does not describe log column {column}"
    assert "`q0` .. `q{n-1}`" in METHOD
    for key in METRIC_KEYS:
        assert f"`{key}`" in METHOD, f"docs/method.md does not define metric {key}"


def test_method_document_glossary_has_the_patent_symbols() -> None:
    for symbol, name in (
        ("Pt", "p_act"),
        ("Pc", "p_cmd"),
        ("Pd", "p_target"),
        ("D", "d"),
        ("T", "tangent"),
        ("fp", "stiffness_n_per_m"),
        ("Fd", "target_force_n"),
    ):
        assert re.search(rf"^\| {symbol} \| `{name}`", METHOD, flags=re.MULTILINE), symbol
    assert "| Dt, Dv | `d_tan`, `d_cross` |" in METHOD


def test_no_reference_to_a_missing_method_file() -> None:
    """Code, tests and README cite docs/method.md, which exists, not the old METHOD.md."""
    sources = [REPO / "README.md", *REPO.glob("*/**/*.py"), *REPO.glob("experiments/**/*.yaml")]
    stale = [
        str(path.relative_to(REPO))
        for path in sources
        if ".venv" not in path.parts
        and "build" not in path.parts
        and path != Path(__file__).resolve()
        and re.search(r"\bMETHOD(\.md| \d)", path.read_text(errors="replace"))
    ]
    assert stale == []
