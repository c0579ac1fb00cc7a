"""Files in and out, each rule in one place.

Out: every stage writes to a temp name, then renames, so a killed job never
leaves a half-written file behind; a name derived from data (a design id)
goes through :func:`output_path`, which refuses to leave its folder.

In: every file the program reads goes through :func:`read_text`,
:func:`load_yaml`, :func:`load_json`, :func:`load_mapping` or
:func:`load_csv_rows`; whatever goes wrong (missing, a folder, unreadable,
not UTF-8, invalid YAML/JSON/CSV) is an
:class:`InputFileError` whose message names the file, the place in it and
the problem, never a traceback.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Iterable, Iterator, Sequence

from pipeline.errors import InputError, where_text  # noqa: F401 - where_text: re-exported


class InputFileError(InputError):
    """A file the program needs cannot be used: ``"FILE: WHERE: PROBLEM"``
    (``WHERE`` is a key, ``line L column C`` or ``<file>``)."""

    noun = ""


def closest_key(name: str, known: Iterable[str]) -> str | None:
    """The known key most like ``name`` (a typo's likely intent), or None."""
    import difflib

    known = list(known)
    norm = {k.strip().lower(): k for k in known}
    if str(name).strip().lower() in norm:
        return norm[str(name).strip().lower()]
    hit = difflib.get_close_matches(str(name).strip().lower(), list(norm), n=1, cutoff=0.6)
    return norm[hit[0]] if hit else None


def yaml_key_lines(text: str) -> dict[tuple, int]:
    """Line (1-based) of every mapping key in a YAML document, keyed by its
    path: ``("images", 0, "file")``. Empty when the text does not compose."""
    import yaml

    out: dict[tuple, int] = {}
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return out

    def walk(node: Any, path: tuple) -> None:
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                key = (path + (k.value,))
                out[key] = k.start_mark.line + 1
                walk(v, key)
        elif isinstance(node, yaml.SequenceNode):
            for i, v in enumerate(node.value):
                out[path + (i,)] = v.start_mark.line + 1
                walk(v, path + (i,))

    walk(root, ())
    return out


def read_text(path: str | os.PathLike) -> str:
    """The whole text of a UTF-8 file (a BOM is dropped).

    Raises :class:`InputFileError` for a missing file, a folder, an
    unreadable file and bytes that are not UTF-8 (naming the line and the
    byte offset of the first bad byte)."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise InputFileError(p, "<file>", "no such file") from None
    except IsADirectoryError:
        raise InputFileError(p, "<file>", "is a folder, not a file") from None
    except OSError as exc:
        raise InputFileError(p, "<file>", f"cannot be read ({exc.strerror or exc})") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise InputFileError(p, f"line {line}", f"is not UTF-8 text (byte 0x{data[exc.start]:02x} at "
                                                f"offset {exc.start}); save the file as UTF-8") from None


def _yaml_where(exc: Exception) -> str:
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    return f"line {mark.line + 1} column {mark.column + 1}" if mark is not None else "<yaml>"


_LOADER: Any = None


def _loader() -> Any:
    """``yaml.SafeLoader`` that also reads ``5e6`` and ``1e-3`` as numbers
    (YAML 1.2, JSON); PyYAML's YAML 1.1 rules make them strings, and a
    modulus written ``E: 5e6`` would then be refused as "not a number"."""
    global _LOADER
    if _LOADER is None:
        import re

        import yaml

        class Loader(yaml.SafeLoader):
            pass

        Loader.add_implicit_resolver(
            "tag:yaml.org,2002:float",
            re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
            list("-+0123456789."))
        _LOADER = Loader
    return _LOADER


def parse_yaml(text: str, source: str | os.PathLike) -> Any:
    """YAML text to data (safe loading; ``5e6`` is a number); a syntax
    error becomes an :class:`InputFileError` naming ``source`` and the line."""
    import yaml

    try:
        return yaml.load(text, Loader=_loader())  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
        ctx = getattr(exc, "context", None)
        raise InputFileError(source, _yaml_where(exc), f"invalid YAML: {problem}"
                                                       + (f" ({ctx})" if ctx else "")) from None


def load_yaml(path: str | os.PathLike) -> Any:
    """Parsed content of a YAML file (see :func:`read_text`, :func:`parse_yaml`)."""
    return parse_yaml(read_text(path), path)


def load_json(path: str | os.PathLike) -> Any:
    """Parsed content of a JSON file; errors name the line and column."""
    text = read_text(path)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputFileError(path, f"line {exc.lineno} column {exc.colno}", f"invalid JSON: {exc.msg}") from None


def load_mapping(path: str | os.PathLike, *, empty_ok: bool = True) -> dict:
    """A YAML or JSON file (by suffix; ``.json`` is JSON, anything else YAML,
    of which JSON is a subset) whose top level is a mapping. An empty file
    is ``{}`` when ``empty_ok``."""
    p = Path(path)
    data = load_json(p) if p.suffix.lower() == ".json" else load_yaml(p)
    if data is None and empty_ok:
        return {}
    if not isinstance(data, dict):
        raise InputFileError(p, "<top level>", f"must be a mapping of keys to values, "
                                               f"not {type(data).__name__}")
    return data


def load_csv_rows(path: str | os.PathLike) -> list[dict[str, str]]:
    """Rows of a CSV file with a header line, as dicts (``csv.DictReader``);
    unreadable, non-UTF-8 or malformed CSV is an :class:`InputFileError`."""
    import io as _io

    text = read_text(path)
    try:
        return list(csv.DictReader(_io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise InputFileError(path, "<csv>", f"not valid CSV: {exc}") from None


def output_path(folder: str | os.PathLike, name: str | os.PathLike) -> Path:
    """``folder / name``, refusing any ``name`` that would leave ``folder``
    (absolute, ``..``, or through a link), so a name taken from data (a
    design id, an organism folder) can never write elsewhere."""
    base = Path(folder)
    rel = Path(name)
    if not str(name) or rel.is_absolute() or ".." in rel.parts:
        raise InputFileError(base, "<output>", f"refusing to write {str(name)!r}: it would leave the folder")
    dest = base / rel
    root = base.resolve()
    if dest.resolve() != root and root not in dest.resolve().parents:
        raise InputFileError(base, "<output>", f"refusing to write {str(name)!r}: it resolves to "
                                               f"{dest.resolve()}, outside the folder")
    return dest


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` if the
    block succeeds, delete it if it raises. The temp name keeps the real
    suffix so libraries that pick a format by extension still work."""
    dest = Path(path)
    dest.parent.mkdir(parents=True, exist_ok=True)
    sfx = suffix if suffix is not None else "".join(dest.suffixes) or ".tmp"
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.stem}.", suffix=sfx, dir=dest.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, dest)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_json_atomic(path: str | os.PathLike, obj: Any, indent: int | None = None) -> Path:
    """JSON with sorted-free, stable formatting (same object -> same bytes)."""
    return write_text_atomic(path, json.dumps(obj, indent=indent, allow_nan=False) + "\n")


def write_csv_atomic(path: str | os.PathLike, header: Sequence[str],
                     rows: Iterable[Sequence[Any] | dict]) -> Path:
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for r in rows:
                if isinstance(r, dict):
                    w.writerow([r.get(h, "") for h in header])
                else:
                    w.writerow(list(r))
    return Path(path)
