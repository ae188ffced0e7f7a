"""Every learning check spells out its whole configuration: tuning a library default for a lecture cannot move a
threshold that was calibrated with the old value."""

from __future__ import annotations

import ast
import dataclasses

import pytest
from conftest import ROOT


@pytest.mark.parametrize(
    "path, config_class",
    [
        ("rlcourse/dqn/check.py", "rlcourse.dqn.train:DQNConfig"),
        ("rlcourse/navigation/check.py", "rlcourse.navigation.experiment:NavigationConfig"),
    ],
)
def test_a_learning_check_gives_every_field_of_its_configuration(path, config_class):
    import importlib

    module, name = config_class.split(":")
    fields = {f.name for f in dataclasses.fields(getattr(importlib.import_module(module), name))}
    tree = ast.parse((ROOT / path).read_text())
    call = next(
        node.value
        for node in tree.body
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "LEARNING_CONFIG"
    )
    assert isinstance(call, ast.Call) and call.func.id == name
    assert not call.args and {k.arg for k in call.keywords} == fields, "LEARNING_CONFIG must name every field"
