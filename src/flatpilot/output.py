"""Output folders flatpilot owns: created by it, recognised by a marker file, never anything else.

Every folder flatpilot writes (a flight report, a plan, a tuning run, a team report) holds a
marker file, :data:`MARKER`, that lists the files flatpilot put there. flatpilot writes into a
folder, or replaces it, only when the folder

- does not exist yet (it is created, with its marker),
- is empty, or
- holds a marker and nothing but the files the marker lists.

Anything else (a file where the folder should be, a folder with a user's files in it, a folder
that cannot be created) is refused with :class:`~flatpilot.errors.InvalidInput` naming the
option and the path, before any work and without touching anything.

Examples
--------
>>> import pathlib, tempfile
>>> root = pathlib.Path(tempfile.mkdtemp())
>>> (root / "thesis").mkdir()
>>> _ = (root / "thesis" / "thesis.tex").write_text("work")
>>> try:
...     check_output_folder(root / "thesis")
... except InvalidInput as err:
...     print(str(err).split(":")[0], "|", str(err).split("; ")[-1])
--out | choose another folder
>>> folder = claim_output_folder(root / "run")
>>> _ = (folder / "a.txt").write_text("1")
>>> record_outputs(folder, ["a.txt"])
>>> check_output_folder(folder) == folder
True
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

from flatpilot.errors import InvalidInput

__all__ = ["MARKER", "check_output_folder", "claim_output_folder", "record_outputs", "owned_files",
           "check_name", "write_marker"]

#: Name of the marker file in every folder flatpilot writes.
MARKER = ".flatpilot-output"

_MARKER_FORMAT = "flatpilot-output-1"
_UNSAFE = re.compile(r'[\x00-\x1f/\\:*?"<>|]')


def check_name(name, what: str = "name") -> str:
    """Validate ``name`` as a single safe path component (it names an output folder).

    Parameters
    ----------
    name : str
        The candidate, e.g. a scenario's ``name``.
    what : str
        How to call it in the error message (e.g. ``"x.toml: name"``).

    Returns
    -------
    str
        ``name`` unchanged.

    Raises
    ------
    InvalidInput
        When ``name`` is empty, ``.`` or ``..``, starts with a dot or a space, ends with a space,
        is longer than 100 characters, or holds a path separator, a control character or one of
        ``: * ? " < > |``.
    """
    if not isinstance(name, str):
        raise InvalidInput(f"{what}: expected a string, got {name!r}")
    problem = None
    if not name:
        problem = "is empty"
    elif name.startswith(".") or name != name.strip():
        problem = "starts with a dot or has leading or trailing spaces"
    elif len(name) > 100:
        problem = "is longer than 100 characters"
    elif _UNSAFE.search(name):
        problem = "holds a path separator or a character not allowed in a folder name"
    if problem:
        raise InvalidInput(f"{what}: {name!r} {problem}; it names the report folder, so it must be one plain "
                           f"folder name (letters, digits, '-', '_', '.')")
    return name


def owned_files(folder) -> set[str] | None:
    """The file names the marker of ``folder`` lists, or None when it has no readable marker.

    Parameters
    ----------
    folder : str or Path
    """
    try:
        data = json.loads((Path(folder) / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format") != _MARKER_FORMAT or not isinstance(data.get("files"), list):
        return None
    return {str(f) for f in data["files"]}


def check_output_folder(path, option: str = "--out") -> Path:
    """Check that flatpilot may write the folder ``path``; touches nothing.

    Parameters
    ----------
    path : str or Path
        The folder (it need not exist).
    option : str
        The option or key that named it, for the error message.

    Returns
    -------
    Path
        ``path``, absolute.

    Raises
    ------
    InvalidInput
        When ``path`` is a file, a folder holding anything flatpilot did not write, or cannot be
        created or written (naming ``option``, the path and the reason).
    """
    out = Path(os.path.abspath(path))
    if out.exists() or out.is_symlink():
        if not out.is_dir() or out.is_symlink():
            raise InvalidInput(f"{option}: {out} exists and is not a folder; choose another folder")
        entries = set(os.listdir(out))
        owned = owned_files(out)
        foreign = sorted(entries - (owned or set()) - {MARKER}) if entries else []
        if foreign:
            why = "has no flatpilot marker" if owned is None else "holds files flatpilot did not write"
            raise InvalidInput(f"{option}: {out} {why} ({', '.join(foreign[:3])}{', ...' if len(foreign) > 3 else ''}); "
                               f"flatpilot only writes into folders it created; choose another folder")
        if not os.access(out, os.W_OK | os.X_OK):
            raise InvalidInput(f"{option}: {out} is not writable")
        return out
    parent = out.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise InvalidInput(f"{option}: cannot create {out}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InvalidInput(f"{option}: cannot create {out}: {parent} is not writable")
    return out


def write_marker(folder, files) -> None:
    """Write the marker of ``folder`` listing ``files`` (names inside it).

    Parameters
    ----------
    folder : str or Path
    files : iterable of str
    """
    data = {"format": _MARKER_FORMAT, "note": "written by flatpilot, which may replace this folder",
            "files": sorted(set(files))}
    (Path(folder) / MARKER).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")


def claim_output_folder(path, option: str = "--out") -> Path:
    """Check ``path`` (see :func:`check_output_folder`), create it and mark it as flatpilot's.

    Parameters
    ----------
    path : str or Path
    option : str
        The option or key that named it, for the error message.

    Returns
    -------
    Path
        The folder, absolute; its marker lists what it already listed (nothing when new).

    Raises
    ------
    InvalidInput
        As :func:`check_output_folder`, or when the folder cannot be created.
    """
    out = check_output_folder(path, option)
    try:
        out.mkdir(parents=True, exist_ok=True)
        write_marker(out, owned_files(out) or ())
    except OSError as exc:
        raise InvalidInput(f"{option}: cannot create {out} ({exc.strerror or exc})") from None
    return out


def record_outputs(folder, names) -> None:
    """Add file names to the marker of a folder claimed by :func:`claim_output_folder`.

    Parameters
    ----------
    folder : str or Path
    names : iterable of str or Path
        Files written into ``folder`` (only their names are kept).
    """
    write_marker(folder, (owned_files(folder) or set()) | {Path(n).name for n in names})
