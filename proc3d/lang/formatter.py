"""`pcgc fmt`: the canonical text of a PCG program. Idempotent; keeps comments and paragraph breaks.

Canonical means: one statement per line, single spaces around binary operators and `=`, none inside
brackets, `, ` between arguments, numbers exactly as written, at most one blank line in a row, and
parentheses only where precedence needs them. Columns are not aligned, so that changing one line
never rewrites its neighbours in a diff.
"""

from __future__ import annotations

from proc3d.diagnostics import source_lines
from proc3d.lang import ast

# Binding strength, loosest first; mirrors the grammar in pcg.lark.
_PIPE, _OR, _AND, _NOT, _CMP, _SUM, _PROD, _UNARY, _POW, _POSTFIX, _ATOM = range(1, 12)
_BIN_PREC = {"or": _OR, "and": _AND, "+": _SUM, "-": _SUM, "*": _PROD, "/": _PROD, "%": _PROD, "**": _POW}
_CMP_OPS = {"==", "!=", "<", "<=", ">", ">="}


def _prec(e: ast.Expr) -> int:
    if isinstance(e, ast.Pipe):
        return _PIPE
    if isinstance(e, ast.BinOp):
        return _CMP if e.op in _CMP_OPS else _BIN_PREC[e.op]
    if isinstance(e, ast.UnaryOp):
        return _NOT if e.op == "not" else _UNARY
    if isinstance(e, ast.Attr):
        return _POSTFIX
    return _ATOM


def _string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\t", "\\t") + '"'


def expr(e: ast.Expr, min_prec: int = 0) -> str:
    text = _expr(e)
    return f"({text})" if _prec(e) < min_prec else text


def _expr(e: ast.Expr) -> str:
    if isinstance(e, ast.Number):
        return e.text
    if isinstance(e, ast.Bool):
        return "true" if e.value else "false"
    if isinstance(e, ast.String):
        return _string(e.value)
    if isinstance(e, ast.Name):
        return e.id
    if isinstance(e, ast.Vector):
        return f"({expr(e.x)}, {expr(e.y)}, {expr(e.z)})"
    if isinstance(e, ast.Attr):
        base = expr(e.value, _POSTFIX)
        return f"({base}).{e.name}" if isinstance(e.value, ast.Number) else f"{base}.{e.name}"  # 0.x lexes as 0. x
    if isinstance(e, ast.UnaryOp):
        if e.op == "not":
            return f"not {expr(e.operand, _NOT)}"
        return f"-{expr(e.operand, _UNARY)}"
    if isinstance(e, ast.BinOp):
        if e.op in _CMP_OPS:
            return f"{expr(e.left, _SUM)} {e.op} {expr(e.right, _SUM)}"
        if e.op == "**":
            return f"{expr(e.left, _POSTFIX)} ** {expr(e.right, _UNARY)}"
        p = _BIN_PREC[e.op]
        return f"{expr(e.left, p)} {e.op} {expr(e.right, p + 1)}"
    if isinstance(e, ast.Pipe):
        t = e.target
        rest = ast.Call(t.func, t.args[1:], t.kwargs, span=t.span, func_span=t.func_span)
        right = t.func if e.bare and not rest.args and not rest.kwargs else _call(rest)
        return f"{expr(e.left, _PIPE)} |> {right}"
    return _call(e)


def _call(c: ast.Call) -> str:
    parts = [expr(a) for a in c.args] + [f"{k.name}={expr(k.value)}" for k in c.kwargs]
    return f"{c.func}({', '.join(parts)})"


def statement(s: ast.Stmt) -> str:
    if isinstance(s, ast.Output):
        return f"out {expr(s.value)}"
    if isinstance(s, ast.Assign):
        return f"{s.name} = {expr(s.value)}"
    parts = [f"in {s.name} = {expr(s.default)}"]
    if s.range is not None:
        parts.append(f"[{expr(s.range[0])}, {expr(s.range[1])}]")
    if s.label is not None:
        parts.append(_string(s.label.value))
    if s.description is not None:
        parts.append(_string(s.description.value))
    if s.group is not None:
        parts.append(f"@{s.group}")
    return " ".join(parts)


def format_module(module: ast.Module, source_text: str) -> str:
    """Format a parsed module. `source_text` tells where the blank lines were."""
    blank = {i for i, line in enumerate(source_lines(source_text), 1) if not line.strip()}
    trailing: dict[int, str] = {}  # statement index -> its end-of-line comment
    leading: dict[int, list[str]] = {}  # statement index -> comments inside it, moved above
    standalone: list[ast.Comment] = []
    for c in module.comments:
        owner = next((i for i, s in enumerate(module.statements) if s.span.line <= c.line <= s.span.end_line), None)
        if owner is None:
            standalone.append(c)
        elif c.line == module.statements[owner].span.end_line and owner not in trailing:
            trailing[owner] = c.text
        else:
            leading.setdefault(owner, []).append(c.text)

    # Items in source order: (first line, last line, lines of text).
    items: list[tuple[int, int, list[str]]] = [(c.line, c.line, [c.text]) for c in standalone]
    for i, s in enumerate(module.statements):
        text = statement(s) + (f"  {trailing[i]}" if i in trailing else "")
        items.append((s.span.line, s.span.end_line, [*leading.get(i, []), text]))
    items.sort(key=lambda it: it[0])

    out: list[str] = []
    prev_end = 0
    for first, last, lines in items:
        if out and any(n in blank for n in range(prev_end + 1, first)):
            out.append("")
        out.extend(lines)
        prev_end = last
    return "\n".join(out) + "\n" if out else ""


def format_source(text: str, filename: str = "<input>") -> str:
    from proc3d.lang.parser import parse

    return format_module(parse(text, filename), text)
