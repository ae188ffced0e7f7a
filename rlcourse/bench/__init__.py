"""Benchmarks: ``rlcourse bench NAME`` runs ``rlcourse.NAME.bench.run()`` for a course topic (a package of
rlcourse with a ``bench`` module: ``input_space``, ``semi_gradient``, ``backgammon``, ...), or
``rlcourse.bench.NAME.run()`` for the course-wide ones here (``grading``, ``class_grading``, ``lectures``).

A benchmark module defines ``run(quick: bool = False) -> list[Figure]``; ``quick`` shrinks the
configuration for a smoke test. Each :class:`Figure` prints its measured value beside its goal
and the reference it compares to.
"""

from __future__ import annotations

import importlib
import json
import pkgutil
from dataclasses import asdict, dataclass
from pathlib import Path


@dataclass
class Figure:
    name: str  # what was measured, e.g. "steps/episode, episodes 1-50 (mean of 20 seeds)"
    value: float
    unit: str = ""
    goal: str = ""  # e.g. "<= 180"
    reference: str = ""  # e.g. "Sutton & Barto Fig. 10.2: ~222"
    ok: bool | None = None  # whether the goal is met (None: no goal)


LIBRARY = Path(__file__).resolve().parent.parent


def _topics() -> list[str]:
    return [
        m.name for m in pkgutil.iter_modules([str(LIBRARY)]) if m.ispkg and (LIBRARY / m.name / "bench.py").is_file()
    ]


def available() -> list[str]:
    return sorted([*_topics(), *(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_"))])


def run(name: str, quick: bool = False) -> list[Figure]:
    if name not in available():
        raise KeyError(f"no benchmark named {name!r}; available: {', '.join(available())}")
    module = f"rlcourse.{name}.bench" if name in _topics() else f"{__name__}.{name}"
    return importlib.import_module(module).run(quick=quick)


def format_table(name: str, figures: list[Figure]) -> str:
    lines = [f"== benchmark {name} =="]
    for f in figures:
        status = "" if f.ok is None else ("  OK" if f.ok else "  MISSED")
        value = f"{f.value:.4g} {f.unit}".strip()
        lines.append(f"{f.name}: {value}   goal {f.goal or '-'}   reference {f.reference or '-'}{status}")
    return "\n".join(lines)


def _plain(figure: Figure) -> dict:
    """A figure as JSON types: a numpy float or bool (``ok`` of a numpy comparison) becomes a Python one."""
    data = asdict(figure)
    data["value"] = float(data["value"])
    data["ok"] = None if data["ok"] is None else bool(data["ok"])
    return data


def to_json(name: str, figures: list[Figure]) -> str:
    """One benchmark's figures as one JSON object ``{"benchmark": NAME, "figures": [...]}``."""
    return json.dumps({"benchmark": name, "figures": [_plain(f) for f in figures]})
