"""The pins install from the public package index alone, on any machine."""

import re

from conftest import ROOT


def test_constraints_pin_exact_public_versions():
    pins = [
        line.strip()
        for line in (ROOT / "constraints.txt").read_text().splitlines()
        if line.strip() and not line.startswith("#")
    ]
    assert pins
    for pin in pins:
        name, _, version = pin.partition("==")
        assert name and version, f"{pin!r} is not an exact pin NAME==VERSION"
        # a local version label (torch==2.13.0+cpu) is served by no public index
        assert "+" not in version, f"{pin!r} has a local version label; pin the public version"
        assert re.fullmatch(r"[0-9][0-9A-Za-z.!]*", version), pin
