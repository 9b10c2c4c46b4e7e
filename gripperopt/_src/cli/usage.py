"""The command line's words for what the parser (typer on click) says: help with plain metavars,
and every usage error as one line naming the flag, the value and what is allowed."""

from __future__ import annotations

import importlib
from typing import Any


def plain_argument_help() -> None:
    """Arguments in help as a user types them: 'RUN_DIR...' and 'DIR', not typer 0.29's
    '{RUN_DIR}...' and 'RUN_DIR <list[Path]>' (its type shown beside a metavar we chose)."""
    from typer.core import TyperArgument

    def usage_name(self) -> str:
        name = self.display_name_raw if self.required else f"[{self.display_name_raw}]"
        return name + ("..." if self.nargs != 1 else "")

    if hasattr(TyperArgument, "_usage_display_name"):
        setattr(TyperArgument, "_usage_display_name", usage_name)
    if hasattr(TyperArgument, "display_type_rich"):
        setattr(TyperArgument, "display_type_rich", lambda self, ctx: None if self.metavar else self.display_type(ctx))


def _param_flag(param) -> str:
    opts = list(getattr(param, "opts", []) or [])
    if getattr(param, "param_type_name", "") == "argument":
        return (getattr(param, "metavar", None) or param.name).strip("[]").upper() if opts else "argument"
    return "/".join(opts) or str(getattr(param, "name", "?"))


def _given_value(param, argv: list[str]) -> str | None:
    """The text given on the command line for ``param``'s flag, if it is there."""
    for i, tok in enumerate(argv):
        for opt in getattr(param, "opts", []) or []:
            if not opt.startswith("-"):
                continue
            if tok == opt and i + 1 < len(argv):
                return argv[i + 1]
            if tok.startswith(opt + "="):
                return tok[len(opt) + 1 :]
    return None


_TYPE_WORDS = {"<int>": "an integer", "<float>": "a number", "<path>": "a path", "<str>": "a text"}


def usage_error_line(e: Any, argv: list[str]) -> str:
    """One line for a command-line usage error of the parser: the flag, the value, what is allowed."""
    ctx = getattr(e, "ctx", None)
    where = ctx.command_path if ctx is not None else "gripperopt"
    kind = type(e).__name__
    message = e.format_message() if hasattr(e, "format_message") else str(e)
    see = f"see '{where} --help'"
    if kind == "NoSuchOption":
        names = []
        if ctx is not None:
            for p in ctx.command.get_params(ctx):
                if getattr(p, "param_type_name", "") == "option" and not getattr(p, "hidden", False):
                    names.append("/".join(p.opts))
        allowed = f"allowed: {', '.join(names)}" if names else see
        return f"{where}: {e.option_name} is not an option; {allowed}"
    if kind == "MissingParameter" and getattr(e, "param", None) is not None:
        p = e.param
        help_text = f" ({p.help})" if getattr(p, "help", None) else ""
        return f"{where}: {_param_flag(p)} is missing{help_text}; it is required"
    if kind == "BadParameter" and getattr(e, "param", None) is not None:
        p = e.param
        value = _given_value(p, argv)
        try:
            wanted = _TYPE_WORDS.get(p.display_type(ctx)) if ctx is not None else None
        except Exception:  # noqa: BLE001  (other typer versions)
            wanted = None
        what = f"it must be {wanted}" if wanted else (getattr(e, "message", "") or message)
        shown = f" = {value!r}" if value is not None else ""
        return f"{where}: {_param_flag(p)}{shown} is not allowed; {what}"
    if message.startswith("No such command") and ctx is not None and hasattr(ctx.command, "list_commands"):
        name = message.split("'")[1] if "'" in message else message
        return f"'{name}' is not a command of {where}; allowed: {', '.join(ctx.command.list_commands(ctx))}"
    return f"{where}: {message.rstrip('.')}; {see}"


def parser_errors() -> tuple[type[Exception], ...]:
    """The usage-error base classes of the click that typer runs on (vendored or not)."""
    out: list[type[Exception]] = []
    for mod in ("typer._click.exceptions", "click.exceptions"):
        try:
            out.append(importlib.import_module(mod).ClickException)
        except (ImportError, AttributeError):
            pass
    return tuple(out)
