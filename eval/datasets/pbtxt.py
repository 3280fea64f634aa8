"""Protocol-buffer text format (`.pbtxt`), as KeyPose's data files use it, without protobuf.

`parse(text)` reads the subset those files need: `name: value` scalars (numbers, quoted strings,
bare words such as `true`) and `name { ... }` nested messages, with `#` comments. Every field
becomes a list of its values in file order (a repeated field has several), so

    kp_target { transform { element: 1.0 element: 0.0 ... } keypoints { u: 417.0 v: 412.0 } }

parses to {"kp_target": [{"transform": [{"element": [1.0, 0.0, ...]}], "keypoints": [{...}]}]}.
Malformed text raises `PbtxtError` with the line number.
"""
from __future__ import annotations

import re

_TOKEN = re.compile(r"""\s*(?:(\#[^\n]*)|("(?:[^"\\\n]|\\.)*"|'(?:[^'\\\n]|\\.)*')|([{}:<>;,])|([^\s{}:<>;,"'#]+))""")


class PbtxtError(ValueError):
    """Text that is not protocol-buffer text format; the message names the line."""


def _tokens(text: str) -> list[tuple[str, int]]:
    """(token, line) pairs; comments dropped."""
    out, pos, line = [], 0, 1
    while text[pos:].strip():
        match = _TOKEN.match(text, pos)
        if match is None:
            line += text.count("\n", pos, len(text) - len(text[pos:].lstrip()))
            raise PbtxtError(f"line {line}: unexpected character {text[pos:].lstrip()[0]!r}")
        token = next(g for g in match.groups() if g is not None)
        line += text.count("\n", pos, match.end() - len(token))
        if not token.startswith("#"):
            out.append((token, line))
        pos = match.end()
    return out


def _scalar(token: str, line: int):
    if token[0] in "\"'":
        return bytes(token[1:-1], "utf-8").decode("unicode_escape")
    if token in ("true", "True"):
        return True
    if token in ("false", "False"):
        return False
    try:
        return int(token)
    except ValueError:
        pass
    try:
        return float(token)
    except ValueError:
        pass
    if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", token):
        return token  # an enum value
    raise PbtxtError(f"line {line}: {token!r} is not a number, a string or a name")


def parse(text: str) -> dict[str, list]:
    """{field: [values]} of a text-format message (nested messages are dicts of the same form)."""
    tokens = _tokens(text)
    root: dict[str, list] = {}
    stack: list[tuple[dict, str, int]] = []
    current, i = root, 0
    while i < len(tokens):
        token, line = tokens[i]
        if token in ("}", ">"):
            if not stack:
                raise PbtxtError(f"line {line}: '{token}' closes nothing")
            parent, closer, _ = stack.pop()
            if token != closer:
                raise PbtxtError(f"line {line}: '{token}' where '{closer}' was expected")
            current, i = parent, i + 1
            continue
        if token in (";", ","):
            i += 1
            continue
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.]*", token):
            raise PbtxtError(f"line {line}: expected a field name, got {token!r}")
        if i + 1 >= len(tokens):
            raise PbtxtError(f"line {line}: field {token!r} has no value")
        nxt, nline = tokens[i + 1]
        if nxt == ":":
            if i + 2 >= len(tokens):
                raise PbtxtError(f"line {nline}: field {token!r} has no value")
            value, vline = tokens[i + 2]
            if value in ("{", "<"):
                i += 1  # `name: { ... }` is a message too
                nxt, nline = value, vline
            else:
                if value in "{}<>:;,":
                    raise PbtxtError(f"line {vline}: field {token!r} has no value before {value!r}")
                current.setdefault(token, []).append(_scalar(value, vline))
                i += 3
                continue
        if nxt in ("{", "<"):
            child: dict[str, list] = {}
            current.setdefault(token, []).append(child)
            stack.append((current, "}" if nxt == "{" else ">", nline))
            current, i = child, i + 2
            continue
        raise PbtxtError(f"line {nline}: expected ':' or '{{' after field {token!r}, got {nxt!r}")
    if stack:
        raise PbtxtError(f"line {stack[-1][2]}: message opened here is never closed")
    return root
