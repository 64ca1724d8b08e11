"""Reading a participant's table of the scenario file (``[fem]`` or ``[dem]``) with errors that
name the file, the line and the key, as the Rust participants' do.

``load(path, role)`` parses the TOML file and returns the role's table with a :class:`Context`
that points at lines; the checkers below take that context first and raise
:class:`cosim_kit.errors.ConfigError` (failure code 1, Config) with the message
``<file>:<line>: <key>: <what>``. Keys are written in full, e.g. ``fem.fixed[0].set``.
"""

import math
import os
import re
import tomllib

from .errors import ConfigError


class Context:
    """Error helper that knows the file text, to point at the line of a key of table ``root``
    (``"fem"`` or ``"dem"``)."""

    def __init__(self, path, text, root):
        self.path = path
        self.root = root
        self.lines = text.splitlines()

    def line_of(self, key):
        """Best-effort line number of the last path component of ``key`` inside the root table.
        For a key in an array entry (``fem.surface_loads[1].function``) the entries are assumed one
        per line (or one ``[[fem.x]]`` table each): the leaf is looked for from the array's entry on."""
        m = re.match(re.escape(self.root) + r"\.(\w+)\[(\d+)\]\.", key)
        if m:
            line = self._line_in_array(m.group(1), int(m.group(2)), self._leaf(key))
            if line:
                return line
        return self._first_line(self._leaf(key))

    def _leaf(self, key):
        leaf = re.split(r"[.\[]", key.replace(self.root + ".", "", 1))[-1].rstrip("]")
        if not leaf or leaf.isdigit():
            leaf = key.split(".")[1] if "." in key else key
        return leaf

    def _first_line(self, leaf, start=0, stop=None, nth=0):
        """The line (1-based) of the ``nth`` (0-based) ``leaf =`` (or ``[root.leaf]``) in the
        root table, among lines start+1 .. stop."""
        inside = False
        root = re.escape(self.root)
        pat = re.compile(r"(^|[\s{,])" + re.escape(leaf) + r"\s*=")
        for i, s in enumerate(self.lines, 1):
            t = s.strip()
            if t.startswith("["):
                inside = bool(re.match(r"\[\[?\s*" + root + r"(\s*\]|\.)", t))
                if i > start and inside and re.match(r"\[\[?\s*" + root + r"\." + re.escape(leaf) + r"\s*\]", t):
                    if nth == 0:
                        return i
                    nth -= 1
                continue
            if (stop is None or i <= stop) and i > start and inside and pat.search(s):
                if nth == 0:
                    return i
                nth -= 1
        return None

    def _line_in_array(self, top, index, leaf):
        first = self._first_line(top)
        if first is None:
            return None
        if self.lines[first - 1].strip().startswith("["):  # [[root.top]] tables: the index-th one
            entry = self._first_line(top, nth=index)
            return self._first_line(leaf, start=entry) if entry else None
        pat = re.compile(r"(^|[\s{,])" + re.escape(leaf) + r"\s*=")
        for i in range(first - 1, len(self.lines)):
            s = self.lines[i]
            if i == first - 1:
                s = s.split("=", 1)[1]
            elif s.strip().startswith("["):
                break
            n = len(pat.findall(s))
            if n > index:
                return i + 1
            index -= n
        return None

    def error(self, key, what):
        """A ConfigError ``<file>:<line>: <key>: <what>`` (the line when it can be found)."""
        line = self.line_of(key)
        where = f"{self.path}:{line}" if line else self.path
        return ConfigError(f"{where}: {key}: {what}")


def load(path, root):
    """Reads the scenario file at ``path`` and returns ``(table, ctx, doc)``: its ``[root]``
    table (a dict), a :class:`Context` for errors and the whole parsed document."""
    path = os.path.abspath(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as e:
        raise ConfigError(f"{path}: cannot read: {e}") from e
    text = raw.decode("utf-8", "replace")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: {e}") from e
    ctx = Context(path, text, root)
    if root not in doc:
        raise ConfigError(f"{path}: missing [{root}] table")
    return table(ctx, doc[root], root), ctx, doc


def table(ctx, v, key):
    """``v`` if it is a table (dict)."""
    if not isinstance(v, dict):
        raise ctx.error(key, f"must be a table, got {type(v).__name__}")
    return v


def check_keys(ctx, t, allowed, key):
    """Refuses any key of table ``t`` (at ``key``) outside ``allowed``."""
    for k in t:
        if k not in allowed:
            raise ctx.error(f"{key}.{k}", f"unknown key (allowed: {', '.join(sorted(allowed))})")


def number(ctx, v, key, lo=None, hi=None, lo_open=False, hi_open=False):
    """``v`` as a finite float within the given bounds (open or closed)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ctx.error(key, f"must be a finite number, got {v!r}")
    v = float(v)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ctx.error(key, f"must be {'>' if lo_open else '>='} {lo}, got {v}")
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise ctx.error(key, f"must be {'<' if hi_open else '<='} {hi}, got {v}")
    return v


def vec3(ctx, v, key):
    """``v`` as a list of 3 finite floats."""
    if not isinstance(v, list) or len(v) != 3:
        raise ctx.error(key, f"must be an array of 3 numbers, got {v!r}")
    return [number(ctx, x, f"{key}[{i}]") for i, x in enumerate(v)]


def string(ctx, v, key):
    """``v`` as a non-empty string."""
    if not isinstance(v, str) or not v:
        raise ctx.error(key, f"must be a non-empty string, got {v!r}")
    return v


def boolean(ctx, v, key):
    """``v`` as a bool (TOML true or false)."""
    if not isinstance(v, bool):
        raise ctx.error(key, f"must be true or false, got {v!r}")
    return v


def list_of_tables(ctx, v, key):
    """``v`` as a list of tables."""
    if not isinstance(v, list):
        raise ctx.error(key, "must be an array of tables")
    return [table(ctx, x, f"{key}[{i}]") for i, x in enumerate(v)]


def integer(ctx, v, key, lo):
    """``v`` as an integer >= ``lo``."""
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ctx.error(key, f"must be an integer >= {lo}, got {v!r}")
    return v
