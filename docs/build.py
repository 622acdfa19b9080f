"""Build the API reference of predforce from its docstrings (HTML, with pdoc).

    pip install ".[docs]"          # pdoc
    python docs/build.py           # writes docs/_build/ (open docs/_build/index.html)
    python docs/build.py --out DIR

Documents the installed ``predforce`` and all its subpackages (``predforce.control``,
``predforce.robots``, ``predforce.worlds``, ``predforce.viz``, the runner). Docstrings are
Google style with reST markup, which pdoc's ``google`` format renders. A module whose
optional dependency is missing (a gamepad or SpaceMouse library) is documented as far as
pdoc can import it, with a warning. ``docs/method.md`` (the method and the data contracts)
is a plain Markdown page beside this script and is not rebuilt here.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path

DEFAULT_OUT = Path(__file__).resolve().parent / "_build"
MODULES = (
    "predforce",
    "predforce.control",
    "predforce.robots",
    "predforce.worlds",
    "predforce.viz",
)
"""The packages documented, with every module under them (:func:`all_modules`). The
subpackages are named too: their sources live beside ``runner/`` (the package-dir mapping),
so in an editable install they are not on ``predforce.__path__`` to be walked."""


def all_modules(packages: tuple[str, ...] = MODULES) -> list[str]:
    """``packages`` and every module below them, ``__main__`` excepted.

    pdoc alone would skip a package's submodules that its ``__all__`` does not name (the
    subpackages re-export their classes), so each module is named explicitly.
    """
    import importlib
    import pkgutil

    names: list[str] = []
    for package in packages:
        names.append(package)
        module = importlib.import_module(package)
        for info in pkgutil.walk_packages(module.__path__, prefix=f"{package}."):
            if info.name.rsplit(".", 1)[-1] != "__main__" and info.name not in names:
                names.append(info.name)
    return names


def build(out_dir: Path = DEFAULT_OUT, modules: tuple[str, ...] = MODULES) -> Path:
    """Write the HTML reference of ``modules`` (and all below them) into ``out_dir``."""
    try:
        import pdoc
        import pdoc.render
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise SystemExit("pdoc is not installed: pip install 'predforce[docs]'") from exc
    pdoc.render.configure(
        docformat="google",
        footer_text="predforce: predictive-force control (docs/method.md: the method)",
        show_source=True,
    )
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # the gamepad module imports it
    # The MuJoCo world renders nothing; MuJoCo's OpenGL probe runs a subprocess that pdoc's
    # import sandbox refuses.
    os.environ.setdefault("MUJOCO_GL", "disable")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        # NamedTuple fields annotated under ``from __future__ import annotations`` cannot be
        # resolved in the generated __init__; pdoc shows them as written, which is right.
        warnings.filterwarnings("ignore", message="Error parsing type annotation")
        # pdoc walks a package it is given too, so most named modules come twice.
        warnings.filterwarnings("ignore", message="The module specification")
        pdoc.pdoc(*all_modules(modules), output_directory=out_dir)
    return out_dir


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    args = parser.parse_args(argv)
    out_dir = build(args.out)
    print(f"API reference written to {out_dir / 'index.html'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
