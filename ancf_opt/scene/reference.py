"""The scene reference page (``docs/scene-reference.md``), generated from the key table
(:mod:`.keys`): ``python -m ancf_opt.scene.reference > docs/scene-reference.md``."""
from __future__ import annotations

import math
from typing import Any

from .keys import Key, all_keys


def reference_markdown() -> str:
    """The scene reference page, one table per scene table."""
    def shown(value: Any) -> str:
        if isinstance(value, bool):
            return "true" if value else "false"
        if isinstance(value, float) and math.isinf(value):
            return "none (-inf)" if value < 0 else "none (inf)"
        return "" if value == "" else f"`{value}`" if not isinstance(value, str) else value

    lines = ["# Scene reference", "",
             "Generated from `ancf_opt/scene/keys.py` by "
             "`python -m ancf_opt.scene.reference > docs/scene-reference.md`; the tests check that "
             "this page, that table and the scene reader agree. A scene is a TOML file; "
             "`ancf-opt check SCENE` checks it without solving. Unknown keys are errors. "
             "Units are SI. A design study is a scene with a `[study]` table (last below; "
             "[design studies](studies.md)).", ""]
    groups: dict[str, list[Key]] = {}
    for key in all_keys():
        table = key.name.split(".")[0] if "." in key.name else "(top level)"
        groups.setdefault(table, []).append(key)
    for table, keys in groups.items():
        heading = table if table == "(top level)" else (
            f"[[{table[:-2]}]]" if table.endswith("[]") else f"[{table}]")
        lines += [f"## {heading}", "", "| key | type | unit | default | accepted | meaning |",
                  "|---|---|---|---|---|---|"]
        for key in keys:
            name = key.name.split(".", 1)[1] if "." in key.name else key.name
            lines.append(f"| `{name}` | {key.kind} | {key.unit} | {shown(key.default)} | "
                         f"{key.accepted_text} | {key.meaning} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    print(reference_markdown(), end="")
