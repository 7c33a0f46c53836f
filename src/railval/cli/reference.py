"""The CLI reference (docs/cli.md), generated from the commands' rendered ``--help``.

Regenerate with ``uv run python -m railval.cli.reference > docs/cli.md``; a test fails
when the committed file differs from what ``--help`` prints, and another runs every
``Example:`` line of the help texts.
"""

from __future__ import annotations

import re
from typing import Any

import typer.main
from typer.testing import CliRunner

from railval.cli import app

WIDTH = 88  # columns of the rendered help in the reference
EXAMPLE = re.compile(r"^\s*Example: (railval .+?)\s*$", re.MULTILINE)


def commands(group: Any = None, prefix: tuple[str, ...] = ()) -> list[tuple[tuple[str, ...], Any]]:
    """Every command and group below ``group`` (default: the root), depth first."""
    group = group if group is not None else typer.main.get_command(app)
    found: list[tuple[tuple[str, ...], Any]] = []
    for name in sorted(getattr(group, "commands", {})):
        command = group.commands[name]
        found.append(((*prefix, name), command))
        found.extend(commands(command, (*prefix, name)))
    return found


def rendered_help(path: tuple[str, ...]) -> str:
    """``railval PATH --help`` as a terminal of :data:`WIDTH` columns shows it."""
    result = CliRunner().invoke(
        app, [*path, "--help"], env={"COLUMNS": str(WIDTH), "TERM": "dumb"}, color=False
    )
    if result.exit_code != 0:
        raise RuntimeError(f"railval {' '.join(path)} --help exits {result.exit_code}")
    return "\n".join(line.rstrip() for line in result.output.splitlines()).strip()


def examples() -> list[str]:
    """Every ``Example:`` command line of the help texts, root included."""
    found = EXAMPLE.findall(typer.main.get_command(app).help or "")
    for _, command in commands():
        found += EXAMPLE.findall(command.help or "")
    return list(dict.fromkeys(found))


def reference() -> str:
    """Markdown reference of every command: its help exactly as rendered."""
    lines = [
        "# Command-line reference",
        "",
        "Generated from the commands' rendered `--help` "
        f"(`python -m railval.cli.reference`, {WIDTH} columns).",
        "Exit codes: see `docs/exit-codes.md`.",
        "",
        "## railval",
        "",
        "```text",
        rendered_help(()),
        "```",
        "",
    ]
    for path, _ in commands():
        lines += [f"## railval {' '.join(path)}", "", "```text", rendered_help(path), "```", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    print(reference(), end="")
