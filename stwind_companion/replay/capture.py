"""Collect what pymavlink's log readers print while parsing a damaged log.

pymavlink reports each bad byte of a corrupt log on stderr, some of it from its Cython
indexer (C level, so ``contextlib.redirect_stderr`` cannot catch it): thousands of lines
for one damaged block. The replay reads with both the Python streams and the process's
file descriptors 1 and 2 redirected to a temporary file, then reports one summarising
warning instead. The redirection lasts only as long as the parse.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
from collections.abc import Iterator


@contextlib.contextmanager
def captured_output(lines: list[str]) -> Iterator[None]:
    """Redirect stdout/stderr (Python and C level); append the captured lines."""
    py_buffer = io.StringIO()
    sys.stdout.flush()
    sys.stderr.flush()
    with tempfile.TemporaryFile() as tmp:
        saved = (os.dup(1), os.dup(2))
        try:
            os.dup2(tmp.fileno(), 1)
            os.dup2(tmp.fileno(), 2)
            with contextlib.redirect_stdout(py_buffer), contextlib.redirect_stderr(py_buffer):
                yield
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
            tmp.seek(0)
            lines.extend(tmp.read().decode("utf-8", errors="replace").splitlines())
            lines.extend(py_buffer.getvalue().splitlines())
