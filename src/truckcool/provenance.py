"""Provenance of an output folder (``run.json``) and the guard against silent overwrites.

Every command that writes an output folder (``simulate``, ``compare``, ``study horizons`` /
``weights``, ``identify``) records in ``DIR/run.json`` how the folder was made:

* ``command``: the command line (``sys.argv``, see :func:`set_command_line`);
* ``truckcool``: the package version and :func:`source_hash` of the installed package;
* ``identity``: what the results depend on: the full effective run configuration (every table
  of :class:`~truckcool.simulation.config.RunConfig`, ``model_dump``-ed), the run's options and
  the SHA-256 of each cycle file (``generated:<name>`` for generated cycles);
  ``identity_sha256`` is its hash and the first 8 hex digits name non-default ``simulate``
  folders;
* ``options``: every option of the command as given (for the reader; not compared);
* ``platform`` and ``created_utc``.

:func:`check_output_dir` refuses to write into a folder whose ``run.json`` records another
identity (or which holds results without a ``run.json``) unless ``--overwrite`` is given. Only
keys present in both identities are compared, so a study may grow by new cycles and a newer
version that adds a configuration key does not count as a change.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import platform
import sys
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from truckcool.errors import InputError
from truckcool.fileio import json_safe, json_text, write_json

RUN_JSON = "run.json"
RUN_FORMAT = 1
SHORT_HASH_LEN = 8
"""Hex digits of the configuration hash appended to a non-default output folder's name."""


_COMMAND_LINE: list[str] | None = None


def set_command_line(argv: list[str]) -> None:
    """Record the command line of this process's run (the CLI's entry point calls it; a
    program calling :func:`truckcool.cli.main.main` with its own arguments is recorded as
    ``truckcool <arguments>`` instead of its own ``sys.argv``).

    Parameters
    ----------
    argv : list of str
        The command line, program name first.
    """
    global _COMMAND_LINE
    _COMMAND_LINE = list(argv)


def command_line() -> list[str]:
    """The recorded command line, else ``sys.argv``.

    Returns
    -------
    list of str
        The arguments, program name first.
    """
    return list(_COMMAND_LINE if _COMMAND_LINE is not None else sys.argv)


def _canonical(obj: Any) -> str:
    return json.dumps(json_safe(obj), sort_keys=True, separators=(",", ":"), allow_nan=False)


def source_hash(root: str | Path | None = None) -> str:
    """SHA-256 of the truckcool package's code and shipped data (``root``: another copy).

    The one definition is :func:`truckcool.studies.scenario.code_fingerprint` (the studies'
    fingerprints use it too); for the installed package it is computed once per process.

    Parameters
    ----------
    root : str or pathlib.Path, optional
        Another copy of the package folder (default: the imported package, cached).

    Returns
    -------
    str
        64 hex digits.
    """
    from truckcool.studies.scenario import code_fingerprint

    if root is None:
        return code_fingerprint()
    return code_fingerprint.__wrapped__(Path(root).resolve())  # uncached: a copy may change


def platform_info() -> dict[str, str]:
    """Python, OS, machine and the numerical libraries' versions of this process.

    Returns
    -------
    dict
        ``{name: version or description}``.
    """
    import numpy

    try:
        import casadi

        casadi_version = casadi.__version__
    except ImportError:  # pragma: no cover - a core dependency
        casadi_version = "not installed"
    return {"python": sys.version.split()[0], "implementation": platform.python_implementation(),
            "os": platform.platform(), "machine": platform.machine(),
            "numpy": numpy.__version__, "casadi": casadi_version}


def file_sha256(path: str | Path) -> str:
    """SHA-256 hex digest of a file's content.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    str
        64 hex digits.
    """
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def cycle_digest(cycle: str, cycles_dir: str | Path | None = None) -> str:
    """SHA-256 of the cycle's file, or ``generated:<name>`` for a generated cycle.

    Raises
    ------
    InputError
        The cycle's file (or the cycles folder) cannot be found or read.

    Parameters
    ----------
    cycle : str
        A named cycle or the path of a cycle file.
    cycles_dir : str or pathlib.Path, optional
        Folder of the VECTO files (else ``$TRUCKCOOL_CYCLES_DIR``).

    Returns
    -------
    str
        The hex digest, or ``generated:<name>``.
    """
    from truckcool.studies.inputs import cycle_file

    path = cycle_file(cycle, cycles_dir)
    if path is None:
        return f"generated:{cycle}"
    try:
        return file_sha256(path)
    except OSError as err:
        raise InputError(f"cannot read cycle '{cycle}': {err.strerror}", path=path) from None


def config_dict(config) -> dict[str, Any]:
    """Every table of a :class:`~truckcool.simulation.config.RunConfig` as plain data.

    ``source`` (the file name) is left out: the content, not the name, defines a run.

    Parameters
    ----------
    config : RunConfig
        A validated run configuration.

    Returns
    -------
    dict
        ``{table: {key: value}}``, JSON-ready.
    """
    return {f.name: getattr(config, f.name).model_dump(mode="json")
            for f in dataclasses.fields(config) if f.name != "source"}


def identity_hash(identity: dict[str, Any]) -> str:
    """SHA-256 of an identity (canonical JSON: sorted keys, non-finite as null).

    Parameters
    ----------
    identity : dict
        What defines a run (configuration, options, cycle digest).

    Returns
    -------
    str
        64 hex digits.
    """
    return hashlib.sha256(_canonical(identity).encode()).hexdigest()


def run_record(kind: str, identity: dict[str, Any], options: dict[str, Any] | None = None,
               argv: list[str] | None = None) -> dict[str, Any]:
    """The content of ``run.json`` for a folder made by command ``kind``.

    Parameters
    ----------
    kind : str
        The command (``simulate``, ``compare``, ``identify``, ...).
    identity : dict
        What defines the run (checked against the folder's record on a rerun into it).
    options : dict, optional
        The command's options, as given.
    argv : list of str, optional
        The command line (default: :func:`command_line`).

    Returns
    -------
    dict
        The record: command line, version, source hash, identity and its hash, options,
        platform, UTC date.
    """
    from truckcool.studies.scenario import package_version

    return {"format": RUN_FORMAT, "kind": kind,
            "command": command_line() if argv is None else list(argv),
            "truckcool": {"version": package_version(), "source_sha256": source_hash()},
            "identity_sha256": identity_hash(identity), "identity": json_safe(identity),
            "options": json_safe({k: (str(v) if isinstance(v, Path) else v)
                                  for k, v in (options or {}).items()}),
            "platform": platform_info(),
            "created_utc": datetime.now(UTC).isoformat(timespec="seconds")}


def short_hash(record: dict[str, Any]) -> str:
    """The first :data:`SHORT_HASH_LEN` hex digits of the record's identity hash.

    Parameters
    ----------
    record : dict
        A record made by :func:`run_record`.

    Returns
    -------
    str
        :data:`SHORT_HASH_LEN` hex digits.
    """
    return record["identity_sha256"][:SHORT_HASH_LEN]


def read_run_json(out_dir: str | Path) -> dict[str, Any] | None:
    """``DIR/run.json`` parsed, or ``None`` when absent.

    Raises
    ------
    InputError
        The file exists but is not JSON.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        An output folder.

    Returns
    -------
    dict or None
        The record.
    """
    path = Path(out_dir) / RUN_JSON
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        return None
    except json.JSONDecodeError as err:
        raise InputError(f"corrupt {RUN_JSON}: {err}; pass --overwrite to replace the folder's "
                         "results", path=path) from None


def first_difference(old: Any, new: Any, prefix: str = "") -> str | None:
    """Dotted key of the first difference between two identities, ``None`` if they agree.

    Mappings are compared on their common keys only (see the module docstring); numbers equal
    as floats agree (``40`` and ``40.0``).

    Parameters
    ----------
    old, new : object
        Two identities (nested dicts, lists and scalars).
    prefix : str
        Dotted key of ``old`` and ``new`` inside a larger identity.

    Returns
    -------
    str or None
        The dotted key (``nmpc.k1``), or None.
    """
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(set(old) & set(new)):
            found = first_difference(old[key], new[key], f"{prefix}.{key}" if prefix else key)
            if found is not None:
                return found
        return None
    if isinstance(old, list | tuple) and isinstance(new, list | tuple):
        if len(old) != len(new):
            return prefix
        for i, (a, b) in enumerate(zip(old, new, strict=True)):
            found = first_difference(a, b, f"{prefix}[{i}]")
            if found is not None:
                return found
        return None
    if isinstance(old, int | float) and isinstance(new, int | float) \
            and not isinstance(old, bool) and not isinstance(new, bool):
        return None if float(old) == float(new) else prefix
    same = old == new and isinstance(old, bool) == isinstance(new, bool)
    return None if same else prefix


def _lookup(identity: dict[str, Any], dotted: str) -> Any:
    value: Any = identity
    for part in dotted.replace("[", ".[").split("."):
        if part.startswith("["):
            value = value[int(part[1:-1])]
        elif part:
            value = value[part]
    return value


def check_output_dir(out_dir: str | Path, record: dict[str, Any], *, marker: str,
                     overwrite: bool) -> None:
    """Refuse to mix results of different inputs in one folder (unless ``overwrite``).

    Parameters
    ----------
    out_dir : path
        The output folder (may not exist yet).
    record : dict
        The new run's :func:`run_record`.
    marker : str
        A file every finished run of this kind leaves in the folder (``summary.json``,
        ``study.json``, ``parameters.json``): its presence without ``run.json`` means results
        of unknown provenance.
    overwrite : bool
        ``--overwrite``: accept any existing folder.

    Raises
    ------
    InputError
        One line naming the folder, the differing key (old and new value) and the fix.
    """
    out = Path(out_dir)
    if overwrite or not out.exists():
        return
    old = read_run_json(out)
    if old is None:
        if (out / marker).exists():
            raise InputError(f"holds results without {RUN_JSON} (unknown provenance); pass "
                             "--overwrite to replace them or choose another --out", path=out)
        return
    if old.get("kind") != record["kind"]:
        raise InputError(f"holds '{old.get('kind')}' results, not '{record['kind']}'; choose "
                         "another --out (or pass --overwrite)", path=out)
    where = first_difference(old.get("identity", {}), record["identity"])
    if where is None:
        return
    was, now = _lookup(old["identity"], where), _lookup(record["identity"], where)
    raise InputError(f"was made with a different {where} ({_short(was)}, now {_short(now)}); "
                     "pass --overwrite to replace its results or choose another --out",
                     path=out)


def _short(value: Any, limit: int = 40) -> str:
    text = json_text(value, indent=None) if not isinstance(value, str) else value
    return text if len(text) <= limit else text[:limit - 3] + "..."


def write_run_json(out_dir: str | Path, record: dict[str, Any]) -> Path:
    """Write ``record`` to ``DIR/run.json`` (atomically, through the one JSON policy).

    Parameters
    ----------
    out_dir : str or pathlib.Path
        The output folder (created).
    record : dict
        The record (:func:`run_record`).

    Returns
    -------
    pathlib.Path
        The path of ``run.json``.
    """
    return write_json(Path(out_dir) / RUN_JSON, record)


def recorded_config(out_dir: str | Path):
    """The :class:`~truckcool.simulation.config.RunConfig` a folder's ``run.json`` records.

    ``None`` when the folder has no ``run.json`` or it records no run configuration
    (``identify``); a recorded configuration that no longer validates (an older schema) is
    also ``None``: figures then fall back to the defaults.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        An output folder.

    Returns
    -------
    RunConfig or None
        The recorded configuration.
    """
    from truckcool.simulation.config import run_config_from_dict

    try:
        record = read_run_json(out_dir)
    except InputError:
        return None
    data = (record or {}).get("identity", {}).get("config")
    if not isinstance(data, dict):
        return None
    try:
        return run_config_from_dict(data, source=str(Path(out_dir) / RUN_JSON))
    except InputError:
        return None
