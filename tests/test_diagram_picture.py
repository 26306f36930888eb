"""docs/walking_diagram.svg is the default walking diagram as it is built now.

Notebook 03 shows that picture where Graphviz is missing. Regenerate it with

    python -c "from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram; \\
print(build_walking_diagram(WalkConfig(terrain='bumps')).diagram.GetGraphvizString(max_depth=1))" \\
        | dot -Tsvg > docs/walking_diagram.svg
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram

PICTURE = Path(__file__).resolve().parents[1] / "docs" / "walking_diagram.svg"


def _labels(svg: str) -> set[str]:
    """The text labels of an SVG drawn by Graphviz (system and port names)."""
    return set(re.findall(r">(?:name=)?([A-Za-z_][A-Za-z0-9_ ]*)</text>", svg))


def _default_dot() -> str:
    return build_walking_diagram(WalkConfig(terrain="bumps")).diagram.GetGraphvizString(max_depth=1)


def test_the_kept_picture_names_every_system_and_port_of_the_default_diagram():
    walking = build_walking_diagram(WalkConfig(terrain="bumps"))
    labels = _labels(PICTURE.read_text())
    names = {s.get_name() for s in walking.diagram.GetSystems()}
    ports = {s.get_output_port(i).get_name() for s in walking.diagram.GetSystems() for i in range(s.num_output_ports())}
    missing = sorted((names | ports) - labels)
    assert not missing, f"docs/walking_diagram.svg lacks {missing}: regenerate it (see this module's docstring)"


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz's dot is not installed (apt-get install graphviz)")
def test_the_kept_picture_equals_a_fresh_drawing():
    fresh = subprocess.run(["dot", "-Tsvg"], input=_default_dot().encode(), capture_output=True, check=True).stdout
    assert _labels(fresh.decode()) == _labels(PICTURE.read_text())
