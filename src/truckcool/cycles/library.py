"""Named cycles and where to find them.

``vecto-long-haul``, ``vecto-regional-delivery``, ``vecto-urban-delivery`` are the VECTO files
``LongHaul.vdri``, ``RegionalDelivery.vdri``, ``UrbanDelivery.vdri`` in the cycles folder (given
explicitly, or by the ``TRUCKCOOL_CYCLES_DIR`` environment variable; the files are never copied
into the repository). ``selv-like`` is generated (:mod:`truckcool.cycles.selv`). Anything else is
read as a path to a ``.vdri`` or ``.csv`` file.
"""

from __future__ import annotations

import os
from pathlib import Path

from truckcool.cycles.model import Cycle
from truckcool.cycles.readers import check_plausible, read_cycle_file
from truckcool.errors import InputError
from truckcool.tabular import Dialect

CYCLES_DIR_ENV = "TRUCKCOOL_CYCLES_DIR"

VECTO_FILES = {
    "vecto-long-haul": "LongHaul.vdri",
    "vecto-regional-delivery": "RegionalDelivery.vdri",
    "vecto-urban-delivery": "UrbanDelivery.vdri",
}
GENERATED = ("selv-like",)
CYCLE_NAMES: tuple[str, ...] = ("selv-like", *VECTO_FILES)
"""Every named cycle :func:`load_cycle` knows."""


def resolve_cycles_dir(cycles_dir: str | Path | None = None) -> Path:
    """The cycles folder: the argument, else ``$TRUCKCOOL_CYCLES_DIR``; it must exist.

    Parameters
    ----------
    cycles_dir : path, optional
        Folder of the VECTO ``.vdri`` files.

    Returns
    -------
    pathlib.Path
        The existing folder.

    Raises
    ------
    InputError
        Neither given nor set, or the folder does not exist.
    """
    if cycles_dir is None:
        env = os.environ.get(CYCLES_DIR_ENV)
        if not env:
            raise InputError(f"no cycles folder given: pass --cycles-dir DIR or set "
                             f"{CYCLES_DIR_ENV} to the folder holding the VECTO .vdri files")
        cycles_dir = env
    path = Path(cycles_dir).expanduser()
    if not path.is_dir():
        raise InputError(f"cycles folder {path} not found: pass --cycles-dir DIR or set "
                         f"{CYCLES_DIR_ENV} to the folder holding the VECTO .vdri files")
    return path


def load_cycle(name_or_path: str, cycles_dir: str | Path | None = None, *,
               allow_implausible: bool = False, dialect: Dialect | None = None,
               mapping: dict[str, str] | None = None) -> Cycle:
    """A cycle by registered name (see :data:`CYCLE_NAMES`) or file path.

    Parameters
    ----------
    name_or_path : str
        ``selv-like``, ``vecto-long-haul``, ``vecto-regional-delivery``,
        ``vecto-urban-delivery``, or the path of a ``.vdri`` / ``.csv`` cycle file.
    cycles_dir : path, optional
        Folder of the VECTO files (else ``$TRUCKCOOL_CYCLES_DIR``).
    allow_implausible : bool
        Let the plausibility warnings pass (speeds that look like m/s, CLI ``--force``); see
        :func:`truckcool.cycles.readers.check_plausible`.
    dialect : truckcool.tabular.Dialect, optional
        Separator, decimal mark, encoding of a cycle file (else detected).
    mapping : dict, optional
        Column names of a cycle file read as cycle columns (``{"Speed": "v_kmh"}``).

    Returns
    -------
    Cycle
        The validated cycle (distance or time based), named after the registered name or the
        file.

    Raises
    ------
    InputError
        Unknown name, missing folder or file, malformed file, implausible speeds.
    """
    key = str(name_or_path).strip()
    if key.lower() in GENERATED:
        from truckcool.cycles.selv import selv_like_cycle

        cycle = selv_like_cycle()
        check_plausible(cycle, allow_implausible=allow_implausible)  # same rules as a file
        return cycle
    if key.lower() in VECTO_FILES:
        folder = resolve_cycles_dir(cycles_dir)
        path = folder / VECTO_FILES[key.lower()]
        if not path.is_file():
            raise InputError(f"cycle file {VECTO_FILES[key.lower()]} not found in {folder}: "
                             f"pass --cycles-dir DIR or set {CYCLES_DIR_ENV}")
        return read_cycle_file(path, name=key.lower(), allow_implausible=allow_implausible,
                               dialect=dialect, mapping=mapping)
    path = Path(key).expanduser()
    if path.is_file():
        return read_cycle_file(path, allow_implausible=allow_implausible, dialect=dialect,
                               mapping=mapping)
    raise InputError(f"unknown cycle '{key}': not a file; named cycles are "
                     f"{', '.join(CYCLE_NAMES)}")
