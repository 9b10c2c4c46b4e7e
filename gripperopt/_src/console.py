"""Progress lines on stderr, each written whole.

``print(line, file=sys.stderr)`` writes the text and its newline in two calls, and a Ctrl-C
between them left the next message ("interrupted ...") on the end of the progress line. One write
of the line with its newline is either all there or not there at all.
"""

from __future__ import annotations

import sys


def progress_line(line: str) -> None:
    """Writes ``line`` and its newline to stderr in one call, then flushes."""
    sys.stderr.write(line + "\n")
    sys.stderr.flush()
