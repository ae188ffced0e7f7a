"""rlcourse: library, exercises and autograder for 'TD-learning in continuous space'."""

from __future__ import annotations

from rlcourse.envs import register_envs

register_envs()

__all__ = ["check"]


def check(question: str, hidden: bool | None = None) -> None:
    """Grade one question of the saved exercise notebook and print its lines (nothing is returned, so a check
    cell shows only them). Hidden checks are included when ``hidden`` is true (the instructor's copy only)."""
    from rlcourse.grading.notebook_check import check as _check

    _check(question, hidden=hidden)
