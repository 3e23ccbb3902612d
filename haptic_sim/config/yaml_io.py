"""Reading YAML input (scenario files, sweep files, ``--set`` values) within bounds.

PyYAML's ``safe_load`` survives no hostile file: it accepts duplicate keys (the last
one wins, silently), expands alias bombs (a few hundred bytes that stand for 10^9
nodes), recurses once per nesting level (``RecursionError`` at about 1000), decodes with
the locale's codec (``UnicodeDecodeError``) and takes tens of seconds on a 10 MB file in
pure Python.  Here a file is

- read as bytes, at most ``MAX_FILE_BYTES`` (a scenario is a few kB);
- decoded as UTF-8 (a UTF-8 BOM is dropped; UTF-16/32 are named as such), with the
  offset of the first bad byte in the message;
- scanned event by event (libyaml, no recursion) for anchors and aliases (refused: a
  scenario has no use for them and they are how alias bombs are built), for nesting
  deeper than ``MAX_DEPTH`` and for more than ``MAX_NODES`` nodes (where libyaml stops
  first, PyYAML's pure-Python parser scans again, so that these limits speak);
- only then built into Python objects, refusing a key given twice in one mapping.

Every failure is a ``YamlInputError`` whose text names the file (or the ``--set`` item),
the line and what to change; callers wrap it into their own error type.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

#: the largest scenario or sweep file read, bytes (the shipped ones are under 5 kB)
MAX_FILE_BYTES = 1 << 20
#: the deepest nesting of mappings and lists (a scenario needs 5)
MAX_DEPTH = 32
#: the most nodes (scalars, lists, mappings) in one document
MAX_NODES = 100_000

_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class YamlInputError(ValueError):
    """Input that is not a bounded, plain YAML document (the message says why and where)."""


def _line(mark) -> str:
    return f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""


class _StrictLoader(_Loader):
    """The safe loader, refusing a key given twice in one mapping."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                first = seen.setdefault(key, key_node)
            except TypeError:  # an unhashable key: the base class reports it
                break
            if first is not key_node:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {clipped(repr(key))} is given twice (first{_line(first.start_mark)}); "
                    "keep one", key_node.start_mark)
        return super().construct_mapping(node, deep=deep)




def clipped(text: str, n: int = 60) -> str:
    return text if len(text) <= n else text[: n - 3] + "..."


def decode(raw: bytes, what: str) -> str:
    """UTF-8 text of ``raw`` (a UTF-8 BOM dropped); other encodings are named in the error."""
    for bom, name in ((b"\xff\xfe\x00\x00", "UTF-32"), (b"\x00\x00\xfe\xff", "UTF-32"),
                      (b"\xff\xfe", "UTF-16"), (b"\xfe\xff", "UTF-16")):
        if raw.startswith(bom):
            raise YamlInputError(f"{what} is {name} text (it starts with a {name} byte-order mark): "
                                 "save it as UTF-8")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise YamlInputError(f"{what} is not UTF-8 text: byte 0x{raw[exc.start]:02x} at offset {exc.start} "
                             f"(line {line}); save it as UTF-8") from None


def _scan_events(loader_class, text: str, what: str) -> None:
    """Refuse anchors, aliases, deep nesting and too many nodes, reading the event stream
    of ``loader_class`` (iterative: no recursion, no construction)."""
    loader = loader_class(text)
    depth = nodes = 0
    try:
        while True:
            event = loader.get_event()
            if event is None or isinstance(event, yaml.StreamEndEvent):
                return
            if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None) is not None:
                raise YamlInputError(f"{what}{_line(event.start_mark)}: anchors and aliases (&name, *name) are "
                                     "not accepted; write the value out")
            if isinstance(event, (yaml.ScalarEvent, yaml.SequenceStartEvent, yaml.MappingStartEvent)):
                nodes += 1
                if nodes > MAX_NODES:
                    raise YamlInputError(f"{what}: more than {MAX_NODES} values; a scenario or sweep file is "
                                         "far smaller")
            if isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
                depth += 1
                if depth > MAX_DEPTH:
                    raise YamlInputError(f"{what}{_line(event.start_mark)}: nested deeper than {MAX_DEPTH} "
                                         "levels; a scenario needs about 5")
            elif isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
                depth -= 1
    finally:
        loader.dispose()


def _check_events(text: str, what: str) -> None:
    """:func:`_scan_events` with libyaml where there is one. libyaml stops some documents
    with limits of its own (a nesting depth, in some versions, well beyond MAX_DEPTH) that
    it can reach before this scan has counted to MAX_DEPTH: its parser reads ahead. On any
    libyaml error the document is scanned again by PyYAML's pure-Python parser, which has
    no such limit and stops within a few kB of a deep nesting, so that the reason given is
    this module's, whatever the PyYAML and libyaml versions; a document it finds no
    reason in keeps libyaml's error."""
    try:
        _scan_events(_Loader, text, what)
    except yaml.YAMLError:
        if _Loader is yaml.SafeLoader:
            raise
        _scan_events(yaml.SafeLoader, text, what)
        raise


def load_text(text: str, what: str) -> Any:
    """The YAML document in ``text`` (``what`` names it in messages: "scenario file 'x'")."""
    if len(text) > MAX_FILE_BYTES:
        raise YamlInputError(f"{what} has {len(text)} characters, more than {MAX_FILE_BYTES}: a scenario or "
                             "sweep file is a few kB")
    try:
        _check_events(text, what)
        loader = _StrictLoader(text)
        try:
            return loader.get_single_data()
        finally:
            loader.dispose()
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc)
        problem = " ".join(str(problem).split())
        raise YamlInputError(f"{what} is not valid YAML{_line(mark)}: {clipped(problem, 200)}") from None
    except (ValueError, OverflowError) as exc:  # e.g. an integer of more than 4300 digits
        if isinstance(exc, YamlInputError):
            raise
        raise YamlInputError(f"{what}: a value cannot be read: {clipped(str(exc), 200)}") from None


def load_file(path, what: str) -> Any:
    """The YAML document in the file ``path``, bounded and decoded as above."""
    path = Path(path)
    what = f"{what} '{clipped(str(path), 200)}'"
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise YamlInputError(f"cannot read {what}: {exc.strerror or exc}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise YamlInputError(f"{what} is larger than {MAX_FILE_BYTES >> 10} kB: a scenario or sweep file is a "
                             "few kB")
    return load_text(decode(raw, what), what)
