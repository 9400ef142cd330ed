"""What a long command does around its work: the lock on its output and the journal that ``--resume`` reads.

:func:`guarded` holds ``OUT.lock`` while the command runs (a second run onto the same output is refused
in one line naming the first's process) and, for the commands that resume (sweep, pareto, robust),
keeps every finished task in ``OUT.journal`` (:mod:`mrcontrol.journal`). The journal goes once the
output is written; an interrupted run leaves it and says so, and the same command with ``--resume``
runs only the tasks it does not hold. The output of a resumed run is the uninterrupted run's, byte for
byte.
"""

from __future__ import annotations

import contextlib
import hashlib
import sys
from collections.abc import Iterator

from ..errors import UserError

__all__ = ["add_resume_option", "guarded", "run_identity"]

#: the options that do not change what a run computes: where and how it runs, what it prints, where it writes
_NOT_THE_RUN = {"run", "command_parsers", "workers", "executor", "quiet", "resume", "yes", "out", "out_dir", "plot",
                "indices", "plot_signal", "json"}


def add_resume_option(parser) -> None:
    """``--resume``: the commands that keep a journal of their finished tasks beside their output."""
    parser.add_argument("--resume", action="store_true",
                        help="continue an interrupted run: the tasks kept in OUT.journal (the same command, the "
                             "same files) are read back, only the others run; the output is the uninterrupted one")


def run_identity(command: str, args, study, compiled: bool) -> str:
    """A digest of what the run of ``command`` computes: the study's :meth:`~mrcontrol.study.Study.fingerprint`
    (the design file, its models, roads and overrides; a benchmark suite's
    :meth:`~mrcontrol.benchmark.suite.Suite.fingerprint`), every option that changes a result, and whether
    the loops are ``compiled``; what a journal is checked against."""
    settings = sorted((name, repr(value)) for name, value in vars(args).items() if name not in _NOT_THE_RUN)
    return hashlib.sha256(repr((command, study.fingerprint(), settings, bool(compiled))).encode()).hexdigest()


@contextlib.contextmanager
def guarded(command: str, out: str, identity: str | None = None, resume: bool = False,
            unit: str = "tasks") -> Iterator:
    """The lock on ``out`` for the block and, with ``identity``, the run's journal (yielded; None without).

    On success the journal is removed (the output is written in the block), and on any end before a task
    finished; on an interrupt it stays and one line says how many ``unit`` it keeps and that ``--resume``
    continues; a user's error after tasks finished (a full disk when the output is written) says so in its
    own line.
    """
    from ..journal import Journal, journal_path, output_lock

    with output_lock(out, f"mrcontrol {command}"):
        if identity is None:
            yield None
            return
        path = journal_path(out)
        existed = path.exists()
        journal = Journal.open(path, identity, resume=resume)   # a file there that is not a journal: refused
        if existed and not resume:
            print(f"mrcontrol {command}: note: {path} kept the tasks of an interrupted run; starting afresh "
                  f"(--resume continues it)", file=sys.stderr)
        elif resume and not existed:
            print(f"mrcontrol {command}: note: no {path} to resume from; every task runs", file=sys.stderr)
        try:
            yield journal
        except BaseException as error:
            if not journal.kept:   # nothing finished (a user error before the first task): no journal left
                journal.remove()
                raise
            journal.close()
            if not isinstance(error, Exception):
                print(f"mrcontrol {command}: {journal.kept} finished {unit} kept in {path}; the same command with "
                      f"--resume runs the rest", file=sys.stderr)
            elif isinstance(error, UserError) and str(path) not in str(error) and "--resume" not in str(error):
                # (a full disk when the output is written; an error that says the journal already is left as it is)
                raise UserError(f"{error.problem}; its {journal.kept} finished {unit} are kept in {path}: the same "
                                f"command with --resume uses them", parameter=error.parameter) from None
            raise
        journal.remove()
