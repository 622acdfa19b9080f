"""QP back-ends for the QP of :mod:`predforce.control.qp.problem` (a box and optional
inequality rows ``G v <= h``), chosen by name: the registry.

Every back-end keeps the contract of :mod:`predforce.control.qp.backend` (never raises on
a bad problem; a failure is ``success=False`` and ``v = 0``), with or without rows.

- ``"osqp"`` (default), ``"daqp"``, ``"quadprog"``: the native fast paths
  (:mod:`predforce.control.qp.native`); ``"proxqp"``: ProxQP's dense API, set up once and
  warm-started (:mod:`predforce.control.qp.proxqp_backend`).
- ``"qpsolvers:<name>"``: any solver installed for qpsolvers (proxqp, clarabel, piqp, ...),
  the general path, rebuilt every call (:mod:`predforce.control.qp.qpsolvers_backend`).

Measured on the Panda controller's QP with 8 collision rows (``experiments/
bench_qp_solvers.py``, 2 shared cores): DAQP is the fastest, then quadprog and ProxQP, then
OSQP; a qpsolvers back-end costs 2-12x its native counterpart.

``osqp``, ``daqp`` and ``qpsolvers`` are dependencies of predforce; ``quadprog`` is the
extra ``quadprog``; proxsuite (``proxqp``), clarabel and piqp are the extra ``solvers``. A
back-end whose package is missing is a :class:`~predforce.errors.ConfigError` naming
``solver`` and what to install (:func:`require_solver`), raised when the solver is made,
not a traceback mid-run.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any

from predforce.control.qp.backend import QPResult, QPSolver
from predforce.control.qp.native import DaqpSolver, OsqpSolver, QuadprogSolver
from predforce.control.qp.proxqp_backend import ProxqpSolver
from predforce.control.qp.qpsolvers_backend import QPSOLVERS_PREFIX, QpsolversSolver
from predforce.errors import ConfigError

__all__ = [
    "QPSOLVERS_PREFIX",
    "SOLVER_CHOICES",
    "SOLVER_NAMES",
    "DaqpSolver",
    "OsqpSolver",
    "ProxqpSolver",
    "QPResult",
    "QPSolver",
    "QpsolversSolver",
    "QuadprogSolver",
    "SolverChoices",
    "installed_solver_names",
    "is_solver_name",
    "make_solver",
    "require_solver",
]

SOLVER_NAMES: tuple[str, ...] = ("osqp", "daqp", "quadprog", "proxqp")
"""The native back-ends."""

_SOLVERS: dict[str, type[QPSolver]] = {
    "osqp": OsqpSolver,
    "daqp": DaqpSolver,
    "quadprog": QuadprogSolver,
    "proxqp": ProxqpSolver,
}

_MODULES: dict[str, str] = {"proxqp": "proxsuite"}
"""The package a native back-end imports, where it is not the back-end's name."""


_INSTALL_HINTS: dict[str, str] = {
    "osqp": "it is a dependency of predforce: pip install osqp (or reinstall predforce)",
    "daqp": "it is a dependency of predforce: pip install daqp (or reinstall predforce)",
    "quadprog": "install the extra: pip install 'predforce[quadprog]' (or choose osqp, daqp)",
    "proxqp": "install the extra: pip install 'predforce[solvers]' (or choose osqp, daqp)",
    "qpsolvers": "it is a dependency of predforce: pip install qpsolvers (or reinstall predforce)",
}
"""What to install for each back-end, named in the error when its package is missing."""

_MORE_QPSOLVERS = "more: pip install 'predforce[solvers]' (proxqp, clarabel, piqp)"


def is_solver_name(value: object) -> bool:
    """Whether ``value`` is a native back-end name or ``qpsolvers:<name>`` with a non-empty
    name (syntax only: :func:`require_solver` checks that the solver is installed)."""
    if not isinstance(value, str):
        return False
    if value.startswith(QPSOLVERS_PREFIX):
        return len(value) > len(QPSOLVERS_PREFIX)
    return value in _SOLVERS


class SolverChoices(tuple[str, ...]):
    """The valid values of a ``solver`` field, for ``in`` checks and messages: the native
    names and ``qpsolvers:<name>``; ``in`` accepts any :func:`is_solver_name`."""

    def __contains__(self, value: object) -> bool:
        return is_solver_name(value)


SOLVER_CHOICES = SolverChoices((*SOLVER_NAMES, QPSOLVERS_PREFIX + "<name>"))
"""What a scenario's ``solver`` (and ``--solver``) accepts, checked by syntax."""


def _qpsolvers_module(field: str, name: str) -> Any:
    try:
        return importlib.import_module("qpsolvers")
    except ImportError as error:
        raise ConfigError(
            field,
            name,
            f"the qpsolvers package is not installed ({error}); {_INSTALL_HINTS['qpsolvers']}",
        ) from None


def installed_solver_names() -> tuple[str, ...]:
    """Every back-end that can be made here: the native names whose package imports, then
    ``qpsolvers:<name>`` for each of ``qpsolvers.available_solvers``."""
    native = tuple(n for n in SOLVER_NAMES if importlib.util.find_spec(_MODULES.get(n, n)))
    try:
        import qpsolvers
    except ImportError:
        return native
    return native + tuple(QPSOLVERS_PREFIX + n for n in qpsolvers.available_solvers)


def require_solver(name: str, field: str = "solver") -> None:
    """Check that the back-end ``name`` exists and its package can be imported.

    ``name`` is a native back-end (:data:`SOLVER_NAMES`) or ``qpsolvers:<name>`` with
    ``<name>`` one of ``qpsolvers.available_solvers`` (the solvers installed here).

    Raises:
        ConfigError: naming ``field``: an unknown name, or a back-end whose package is not
            installed (the message says what to install, or the installed choices).
    """
    if isinstance(name, str) and name.startswith(QPSOLVERS_PREFIX):
        installed = _qpsolvers_module(field, name).available_solvers
        if name[len(QPSOLVERS_PREFIX) :] not in installed:
            choices = ", ".join(QPSOLVERS_PREFIX + n for n in installed)
            raise ConfigError(
                field,
                name,
                f"not an installed qpsolvers solver; installed: {choices}; {_MORE_QPSOLVERS}",
            )
        return
    if not isinstance(name, str) or name not in _SOLVERS:
        raise ConfigError(
            field,
            name,
            f"valid: {', '.join(SOLVER_CHOICES)} (installed: "
            f"{', '.join(installed_solver_names())})",
        )
    package = _MODULES.get(name, name)
    try:
        importlib.import_module(package)
    except ImportError as error:
        raise ConfigError(
            field,
            name,
            f"the {package} package is not installed ({error}); {_INSTALL_HINTS[name]}",
        ) from None


def make_solver(name: str, nv: int, **options: Any) -> QPSolver:
    """Create a QP solver by name.

    Args:
        name: one of :data:`SOLVER_NAMES`, or ``qpsolvers:<name>`` for any solver installed
            for qpsolvers (``qpsolvers.available_solvers``).
        nv: number of variables (joint velocities).
        **options: back-end options (OSQP: ``eps_abs``, ``eps_rel``, ``max_iter``,
            ``polishing``; a qpsolvers solver: its own settings).

    Raises:
        ConfigError: unknown name, a back-end whose package is not installed (naming
            ``solver`` and what to install, or the installed choices), or a bad option.
    """
    require_solver(name)
    if name.startswith(QPSOLVERS_PREFIX):
        return QpsolversSolver(nv, name[len(QPSOLVERS_PREFIX) :], **options)
    try:
        return _SOLVERS[name](nv, **options)
    except TypeError as exc:
        raise ConfigError("solver_options", options, str(exc)) from exc
