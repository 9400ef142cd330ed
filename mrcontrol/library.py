"""The model library that travels with the package: design, vehicle and damper files and measured records, by name.

The files live in the package (``mrcontrol/files/``: ``designs/``, ``models/``, ``models/dampers/``, ``data/``,
the speed benchmark's C reference in ``benchmarks/``), so that an installed wheel has them; a clone sees the
same folders at its root (``designs/``, ``models/``, ``data/`` are links into the package). Each collection
finds a file by its name (its file name without the suffix), and :func:`resolved` lets every reader take a name
wherever it takes a path: ``mrcontrol report stutz2011 --out report`` reads the built-in
``designs/stutz2011.toml``. A path (with a folder or a suffix, or naming a file that exists) is always itself.
:func:`copy_examples` copies the library out for a user to edit (``mrcontrol examples DIR``).

Examples
--------
>>> designs.path("stutz2011").name, models.path("stutz2011_rigid").parent.name
('stutz2011.toml', 'models')
>>> "shen2005" in dampers.names()
True
>>> resolved("designs/stutz2011.toml", designs)
PosixPath('designs/stutz2011.toml')
>>> designs.path("stutz")
Traceback (most recent call last):
...
mrcontrol.errors.UserError: no built-in design file 'stutz'; built-in design files: ajayi, ...
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from .errors import UserError

__all__ = ["FOLDER", "Collection", "copy_examples", "dampers", "designs", "models", "records", "resolved"]

#: where the package keeps its files
FOLDER = Path(__file__).resolve().parent / "files"
#: the folders of the library that ``mrcontrol examples`` copies out
EXAMPLES = ("designs", "models", "data")


@dataclass(frozen=True)
class Collection:
    """The files of one kind in the library.

    Parameters
    ----------
    folder : str
        Its folder, relative to :data:`FOLDER`.
    suffix : str
        Its files' suffix.
    what : str
        What a file of it is, for messages.
    """

    folder: str
    suffix: str
    what: str

    @property
    def root(self) -> Path:
        """The collection's folder."""
        return FOLDER / self.folder

    def names(self) -> list[str]:
        """The names of its files, sorted."""
        return sorted(path.stem for path in self.root.glob(f"*{self.suffix}") if path.is_file())

    def path(self, name: str) -> Path:
        """The file of ``name``, refused in one line naming the collection's names where there is none."""
        found = self.root / f"{name}{self.suffix}"
        if not found.is_file():
            raise UserError(f"no built-in {self.what} '{name}'; built-in {self.what}s: {', '.join(self.names())}")
        return found


designs = Collection("designs", ".toml", "design file")
models = Collection("models", ".toml", "vehicle model")
dampers = Collection("models/dampers", ".toml", "damper file")
records = Collection("data", ".csv", "measured record")


def resolved(path: str | os.PathLike, collection: Collection) -> Path:
    """``path`` itself where it is one (a file that exists, or a name with a folder or a suffix), else the
    built-in file of ``collection`` of that name (refused in one line where there is none)."""
    given = Path(path)
    if given.exists() or given.suffix or len(given.parts) != 1:
        return given
    return collection.path(str(given))


def copy_examples(out: str | os.PathLike) -> list[Path]:
    """Copy the library's design and model files and records into the folder ``out`` (made; refused where it
    exists and holds anything), whole or not at all (:func:`mrcontrol.fileio.atomic_directory`); the copies'
    relative paths still hold (a design file names its model as ``../models/...``). Returns the files written,
    relative to ``out``."""
    from .fileio import atomic_directory

    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise UserError(f"{out}: exists and is not an empty folder; give a new one for the examples")
    with atomic_directory(out) as folder:
        for name in EXAMPLES:
            shutil.copytree(FOLDER / name, folder / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return sorted(path.relative_to(out) for path in out.rglob("*") if path.is_file())
