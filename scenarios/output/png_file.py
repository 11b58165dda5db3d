"""A figure as a PNG file: rendered by Agg, its pixels written without Pillow's row filters.

matplotlib's savefig hands Agg's RGBA buffer to Pillow, which tries the PNG row filters on every
row before it compresses: most of a run figure's PNG time, for no smaller a file. Here the
rows go to zlib unfiltered (filter type 0), at level 1: a run's six figures in about a third of
Pillow's time (95 against 279 ms on a busy 2-core VM, docs/benchmarks.md). The pixels a reader
decodes are Agg's, the same as savefig's; only the file's bytes differ (a run's six figures:
568 kB against savefig's 584 kB).
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

ZLIB_LEVEL = 1
"""zlib's fastest level: a figure is mostly flat colour, which every level packs well."""
METRES_PER_INCH = 0.0254
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
RGBA_8BIT = (8, 6)
"""PNG's bit depth and colour type (6: RGBA), as savefig writes a figure."""


def png_bytes(rgba: np.ndarray, dpi: float, software: str = "") -> bytes:
    """A PNG of an (height, width, 4) uint8 RGBA image: its pixels, its resolution (dpi, in a
    pHYs chunk, as savefig writes it) and, if given, a tEXt "Software" entry."""
    if rgba.ndim != 3 or rgba.shape[2] != 4 or rgba.dtype != np.uint8:
        raise ValueError(f"rgba must be (height, width, 4) uint8, got {rgba.shape} {rgba.dtype}")
    height, width = rgba.shape[:2]
    rows = np.zeros((height, 1 + 4 * width), dtype=np.uint8)  # column 0: filter type 0 (none)
    rows[:, 1:] = rgba.reshape(height, 4 * width)
    per_metre = round(dpi / METRES_PER_INCH)
    chunks = [
        _chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, *RGBA_8BIT, 0, 0, 0)),
        _chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1)),
    ]
    if software:
        chunks.append(_chunk(b"tEXt", b"Software\0" + software.encode("latin-1")))
    chunks += [_chunk(b"IDAT", zlib.compress(rows.data, ZLIB_LEVEL)), _chunk(b"IEND", b"")]
    return PNG_SIGNATURE + b"".join(chunks)


def write_png(path: Path, rgba: np.ndarray, dpi: float, software: str = "") -> None:
    """Write png_bytes(rgba, dpi, software) to path."""
    Path(path).write_bytes(png_bytes(rgba, dpi, software))


def save_png(figure, path: Path) -> None:
    """Render the figure with Agg (its own canvas, as savefig does with its defaults: the
    figure's dpi, face colour and size) and write its RGBA pixels with png_file (unfiltered
    rows: the same pixels as savefig's PNG, written faster)."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    software = f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/"
    write_png(path, np.asarray(canvas.buffer_rgba()), figure.dpi, software)


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
