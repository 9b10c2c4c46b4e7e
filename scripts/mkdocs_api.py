"""mkdocs hook: the API page's entries, one per public name of ``gripperopt/__init__.py``.

The public surface is that file's list (its eager imports and its ``_LAZY`` table, in groups under
their comments); this hook reads it as text (nothing is imported) and puts one mkdocstrings entry
per name, ``::: <module>.<attribute>`` under the heading ``gripperopt.<name>``, where the API page
says ``<!-- public names -->``. A name whose object mkdocstrings cannot find fails the strict
build, so the page cannot fall behind the package.
"""

import ast
import re
from pathlib import Path

MARKER = "<!-- public names -->"
INIT = Path(__file__).resolve().parents[1] / "gripperopt" / "__init__.py"


def public_names(text: str) -> list[tuple[str, list[tuple[str, str, str | None]]]]:
    """[(group, [(name, module, attribute or None for a module)])] in the file's order."""
    groups: list[tuple[str, list[tuple[str, str, str | None]]]] = []
    group = "gripperopt"
    in_lazy = False
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("_LAZY = {"):
            in_lazy = True
            continue
        if in_lazy and s == "}":
            in_lazy = False
            continue
        if s.startswith("# ") and (in_lazy or not line.startswith(" ")):
            group = s[2:].strip()
            continue
        entry = None
        m = re.match(r"from (gripperopt\._src[\w.]*) import (\w+)(?:\s+as\s+(\w+))?", s)
        if m and not line.startswith(" "):
            module, attr, alias = m.groups()
            if attr.startswith("_"):
                continue
            is_module = (INIT.parent / "/".join(module.split(".")[1:]) / f"{attr}.py").exists()
            entry = (alias or attr, f"{module}.{attr}", None) if is_module else (alias or attr, module, attr)
        elif in_lazy and s.startswith('"'):
            key, value = s.rstrip(",").split(":", 1)
            module, attr = ast.literal_eval(value.strip())
            entry = (ast.literal_eval(key), module, attr)
        if entry is None:
            continue
        if not groups or groups[-1][0] != group:
            groups.append((group, []))
        groups[-1][1].append(entry)
    return groups


def markdown() -> str:
    out = []
    for group, names in public_names(INIT.read_text()):
        out.append(f"## {group[0].upper()}{group[1:]}\n")
        for name, module, attr in names:
            target = module if attr is None else f"{module}.{attr}"
            options = [f'        heading: "gripperopt.{name}"', f'        toc_label: "{name}"']
            if attr is None:  # a module: its docstring, not every member
                options.append("        members: false")
            out.append(f"::: {target}\n    options:\n" + "\n".join(options) + "\n")
    return "\n".join(out)


def on_page_markdown(markdown_text, page, config, files):  # the mkdocs hook's signature
    if page.file.src_uri == "api.md":
        if MARKER not in markdown_text:
            raise ValueError(f"docs/api.md lacks the marker {MARKER!r} where the names go")
        return markdown_text.replace(MARKER, markdown())
    return markdown_text
