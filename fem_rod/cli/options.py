"""Every command-line value is validated here, with the rules of the scene fields (type, range, finite).

Each option's ``type=`` is made by :func:`number`: the text is read like a
``--set`` value (a TOML number, so ``nan``, ``inf`` and ``1e3`` are understood
and then judged), checked by pydantic against the same kind of constraints as a
scene field (``strict``: no float for an integer, no NaN or infinity), and a bad
value ends in argparse's usage error (exit code 2, nothing run) with a message
that names the option, the value and the allowed range. Options that mirror a
scene field (``--periods``) take that field's own constraints. Checks that need
the scene (``convergence --head-time`` within the run, the levels of a
convergence study) are in :func:`head_time_problems` and :func:`level_problems`.
"""
from __future__ import annotations

import argparse
import tomllib
from typing import Annotated, Any, Callable, Optional
from urllib.parse import urlsplit

import annotated_types
from pydantic import ConfigDict, Field, TypeAdapter, ValidationError
from pydantic.fields import FieldInfo


STRICT = ConfigDict(strict=True, allow_inf_nan=False)
SCHEDULER_SCHEMES = ("tcp", "tls", "inproc", "ucx", "ws", "wss")


def number(kind: type, *, field: Optional[FieldInfo] = None, **limits) -> Callable[[str], Any]:
    """An argparse ``type``: a finite ``kind`` (int or float) within ``limits`` (gt, ge, lt, le) or ``field``'s."""
    constraint = field if field is not None else Field(**limits)
    adapter = TypeAdapter(Annotated[kind, constraint], config=STRICT)
    allowed = _range_text(constraint)

    def parse(text: str):
        value = _toml_scalar(text)
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        try:
            return adapter.validate_python(value)
        except ValidationError:
            what = "an integer" if kind is int else "a finite number"
            raise argparse.ArgumentTypeError(f"{text!r}: must be {what}{allowed}") from None

    parse.__name__ = kind.__name__   # argparse names the type in some messages
    return parse


def number_list(kind: type, **limits) -> Callable[[str], list]:
    """A comma-separated list of :func:`number` values (at least one)."""
    item = number(kind, **limits)

    def parse(text: str) -> list:
        parts = [p.strip() for p in text.split(",")]
        if not parts or any(not p for p in parts):
            raise argparse.ArgumentTypeError(f"{text!r}: must be comma-separated numbers, e.g. 13,25,49")
        try:
            return [item(p) for p in parts]
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentTypeError(f"must be comma-separated numbers; item {exc}") from None

    return parse


def path(text: str):
    """A file or folder path; an empty one (an unset shell variable) is refused rather than read as '.'."""
    from pathlib import Path

    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path; give a file or folder name")
    return Path(text)


def scheduler_address(text: str) -> str:
    """A Dask scheduler address: ``SCHEME://HOST:PORT`` (tcp, tls, ucx, ws, wss, inproc) or ``HOST:PORT``."""
    example = "e.g. tcp://127.0.0.1:8786"
    parts = urlsplit(text if "://" in text else f"tcp://{text}")
    if parts.scheme not in SCHEDULER_SCHEMES:
        raise argparse.ArgumentTypeError(f"{text!r}: unknown protocol {parts.scheme!r}; allowed: "
                                         f"{', '.join(SCHEDULER_SCHEMES)} ({example})")
    if parts.scheme == "inproc":
        return text
    try:
        port = parts.port
    except ValueError:
        port = None
    if not parts.hostname or port is None or not 0 < port < 65536 or parts.path not in ("", "/"):
        raise argparse.ArgumentTypeError(f"{text!r}: not a scheduler address; give SCHEME://HOST:PORT ({example})")
    return text


def choice_list(allowed: tuple[str, ...]) -> Callable[[str], list[str]]:
    """A comma-separated list of names from ``allowed``, each at most once."""

    def parse(text: str) -> list[str]:
        names = [p.strip() for p in text.split(",")]
        unknown = [n for n in names if n not in allowed]
        if unknown or len(set(names)) != len(names):
            problem = f"unknown {', '.join(map(repr, unknown))}" if unknown else "a name given twice"
            raise argparse.ArgumentTypeError(f"{text!r}: {problem}; allowed: {', '.join(allowed)}")
        return names

    return parse


def head_time_problems(head_time: Optional[float], duration: float) -> list[str]:
    """``convergence --head-time`` must fall within the run (0 < t <= duration)."""
    if head_time is not None and head_time > duration * (1 + 1e-12):
        return [f"--head-time = {head_time:g}: beyond the end of the run (t = {duration:g}); give a time "
                f"within it, or more --periods"]
    return []


def increasing_problems(option: str, values: list) -> list[str]:
    """Refinement levels must increase strictly, coarse to fine: a repeated or smaller level gives a
    difference of zero or of the wrong sign, and the observed order from it means nothing."""
    bad = [(a, b) for a, b in zip(values, values[1:]) if not b > a]
    if not bad:
        return []
    a, b = bad[0]
    return [f"{option} {','.join(f'{v:g}' for v in values)}: the levels must increase strictly, coarse to fine "
            f"({b:g} after {a:g}; allowed: each level > the one before)"]


def level_problems(scene, nodes: list[int], steps: list[float]) -> list[str]:
    """The levels of a convergence study (each N with the base dt, each dt with the base N), checked by the
    scene's own resolution rules (:mod:`fem_rod.validation.resolution`)."""
    from fem_rod.validation.resolution import resolution_problems

    problems = []
    for n in nodes:
        level = scene.model_copy(update={"numerics": scene.numerics.model_copy(update={"N": n})})
        problems += [f"--nodes {n}: {p}" for p in resolution_problems(level) if p.startswith("numerics.N")]
    for dt in steps:
        level = scene.model_copy(update={"numerics": scene.numerics.model_copy(update={"dt": dt})})
        problems += [f"--steps-per-period {scene.period / dt:g}: {p}" for p in resolution_problems(level)
                     if not p.startswith("numerics.N")]
    return problems


def _toml_scalar(text: str):
    try:
        return tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _range_text(constraint: FieldInfo) -> str:
    low = high = ""
    for item in constraint.metadata:
        if isinstance(item, annotated_types.Gt):
            low = f"{item.gt:g} < "
        elif isinstance(item, annotated_types.Ge):
            low = f"{item.ge:g} <= "
        elif isinstance(item, annotated_types.Lt):
            high = f" < {item.lt:g}"
        elif isinstance(item, annotated_types.Le):
            high = f" <= {item.le:g}"
    return f" (allowed: {low}value{high})" if low or high else ""


__all__ = ["number", "number_list", "path", "scheduler_address", "choice_list", "head_time_problems", "level_problems",
           "increasing_problems"]
