"""Draws the closed-loop Diagram from the Diagram itself into docs/.

Drake's ``GetGraphvizString`` describes the systems and their connections; Graphviz's
``dot`` (Debian package ``graphviz``) renders it. Run after changing the loop's wiring:

    python scripts/draw_diagram.py [--out-dir docs]
"""

import argparse
import shutil
import subprocess
from pathlib import Path

from wbimp_drake import build_closed_loop, load_scenario, preset

DRAWINGS = {
    "closed_loop": lambda: load_scenario(),  # the 3-DOF robot of Fig. 3
    "closed_loop_justin": lambda: preset("justin"),
}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", type=Path, default=Path(__file__).parents[1] / "docs")
    args = parser.parse_args(argv)
    if shutil.which("dot") is None:
        parser.error("Graphviz's dot is not installed (apt-get install graphviz)")
    for name, scenario in DRAWINGS.items():
        loop = build_closed_loop(scenario())
        graph = loop.diagram.GetGraphvizString(max_depth=1)
        svg = subprocess.run(
            ["dot", "-Tsvg"], input=graph, capture_output=True, text=True, check=True
        ).stdout
        (args.out_dir / f"{name}.svg").write_text(svg)
        print(args.out_dir / f"{name}.svg")


if __name__ == "__main__":
    main()
