"""Files written so that a crash or an error part-way never leaves a torn one."""

from __future__ import annotations

import os
import threading
from typing import IO, Any, Callable


def write_atomically(path: str, mode: str, write: Callable[[IO[Any]], Any]) -> None:
    """Calls ``write(f)`` on a temporary file in ``path``'s directory, then fsyncs it and
    renames it over ``path`` (:func:`os.replace`, atomic on POSIX and Windows). On any
    error the temporary file is removed and ``path`` is untouched."""
    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise FileNotFoundError(f"cannot write {path}: no directory {directory}")
    # unique per process and thread, so that concurrent saves never share a temporary
    tmp = os.path.join(directory, f".{os.path.basename(path)}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        with open(tmp, mode, **({"newline": ""} if "b" not in mode else {})) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.remove(tmp)
        except OSError:
            pass
        raise
