"""png_file: the pixels a reader decodes are the ones written, with savefig's resolution; a
figure saved through it has savefig's pixels."""

import io

import numpy as np
import pytest
from PIL import Image

from quadcosim.scenarios.output.plots import DPI
from quadcosim.scenarios.output.png_file import png_bytes, save_png


def decoded(data: bytes) -> tuple[np.ndarray, dict]:
    with Image.open(io.BytesIO(data)) as image:
        return np.asarray(image.convert("RGBA")), dict(image.info)


def test_a_reader_decodes_the_pixels_written_with_their_resolution() -> None:
    rgba = np.random.default_rng(3).integers(0, 256, size=(7, 5, 4), dtype=np.uint8)
    pixels, info = decoded(png_bytes(rgba, 120.0, "quadcosim"))
    assert np.array_equal(pixels, rgba)
    assert info["Software"] == "quadcosim"
    assert info["dpi"] == pytest.approx((120.0, 120.0), abs=0.02)  # pHYs: whole dots per metre


def test_a_figure_has_savefigs_pixels(tmp_path) -> None:
    from matplotlib.figure import Figure

    figure = Figure(figsize=(2.0, 1.5), dpi=DPI)
    axes = figure.add_subplot()
    axes.plot([0.0, 1.0, 3.0], [1.0, -2.0, 0.5], label="a line")
    axes.legend()
    axes.set_title("α − title")
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    save_png(figure, tmp_path / "ours.png")
    theirs, their_info = decoded(buffer.getvalue())
    ours, our_info = decoded((tmp_path / "ours.png").read_bytes())
    assert np.array_equal(ours, theirs)
    assert our_info["dpi"] == their_info["dpi"]
    # Negative control: the comparison sees one pixel changed.
    ours = ours.copy()
    ours[0, 0, 0] ^= 1
    assert not np.array_equal(ours, theirs)


def test_an_image_that_is_not_rgba_bytes_is_refused() -> None:
    with pytest.raises(ValueError, match=r"\(height, width, 4\) uint8, got \(3, 3\) uint8"):
        png_bytes(np.zeros((3, 3), dtype=np.uint8), 120.0)
