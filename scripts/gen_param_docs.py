"""Writes each node's parameter table (from its schema) into msgs_conventions.md, between the
markers ``<!-- params:NODE -->`` and ``<!-- /params:NODE -->``. ``--check`` only compares
(exit 1 if a table is out of date): tests/test_node_behaviour.py runs it.

    .venv/bin/python scripts/gen_param_docs.py [--check]
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from disturbance_injector.node import SCHEMA as DISTURBANCE
from plant_sim.node import SCHEMA as PLANT
from rnn_controller.node import SCHEMA as CONTROLLER
from trajectory_publisher.node import SCHEMA as TRAJECTORY

DOC = Path(__file__).resolve().parent.parent / "msgs_conventions.md"
SCHEMAS = {
    "trajectory_publisher": TRAJECTORY,
    "disturbance_injector": DISTURBANCE,
    "rnn_controller": CONTROLLER,
    "plant_sim": PLANT,
}


def render(text: str) -> str:
    for node, schema in SCHEMAS.items():
        pattern = re.compile(rf"(<!-- params:{node} -->\n).*?(<!-- /params:{node} -->)", re.S)
        if not pattern.search(text):
            raise SystemExit(f"gen_param_docs: no '<!-- params:{node} -->' block in {DOC.name}")
        text = pattern.sub(lambda m, s=schema: m.group(1) + s.markdown() + m.group(2), text)
    return text


def main(argv: list[str]) -> int:
    old = DOC.read_text(encoding="utf-8")
    new = render(old)
    if "--check" in argv:
        if new != old:
            print(
                f"gen_param_docs: {DOC.name}'s parameter tables are out of date; run "
                f"scripts/gen_param_docs.py",
                file=sys.stderr,
            )
            return 1
        return 0
    DOC.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
