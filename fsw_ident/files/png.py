"""A matplotlib figure written as a PNG by the rule of every output
(:mod:`fsw_ident.files.atomic_write`)."""

from __future__ import annotations

import io
from pathlib import Path

from matplotlib.figure import Figure

from fsw_ident.files.atomic_write import write_bytes_atomic


def save_png(figure: Figure, path: Path, option: str = "--plot") -> Path:
    """Write ``figure`` as a PNG at ``path`` by the rule of every output (atomically, never over
    a file or through a link; ``option`` names the flag in a refusal)."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110)
    return write_bytes_atomic(path, buffer.getvalue(), option=option)
