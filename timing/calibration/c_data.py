"""C source text for the harness's data: constants and arrays as single-precision literals."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

import numpy as np

VALUES_PER_LINE = 6


def float_literal(value: float) -> str:
    """A C float literal of the value rounded to single precision (INFINITY for inf)."""
    single = float(np.float32(value))
    if math.isinf(single):
        return "INFINITY" if single > 0 else "(-INFINITY)"
    if math.isnan(single):
        raise ValueError("a NaN has no place in the calibration's data")
    return f"{single:.9e}f"


def float_array(name: str, values: Iterable[float]) -> str:
    """`static const float NAME[n] = {...};` of the values, flattened."""
    flat = np.asarray(list(values) if not isinstance(values, np.ndarray) else values, float)
    literals = [float_literal(v) for v in flat.ravel()]
    lines = [
        "    " + ", ".join(literals[i : i + VALUES_PER_LINE])
        for i in range(0, len(literals), VALUES_PER_LINE)
    ]
    return f"static const float {name}[{len(literals)}] = {{\n" + ",\n".join(lines) + "\n};\n"


def int_array(name: str, values: Iterable[int]) -> str:
    """`static const int NAME[n] = {...};`."""
    items = [str(int(v)) for v in values]
    lines = [", ".join(items[i : i + 16]) for i in range(0, len(items), 16)]
    return f"static const int {name}[{len(items)}] = {{\n    " + ",\n    ".join(lines) + "\n};\n"


def header(guard: str, floats: Mapping[str, float], ints: Mapping[str, int], body: str) -> str:
    """A header: `#define` of each integer, `static const float` of each scalar, then body."""
    lines = [f"#ifndef {guard}", f"#define {guard}", "#include <math.h>"]
    lines += [f"#define {name} {value}" for name, value in ints.items()]
    lines += [f"static const float {name} = {float_literal(v)};" for name, v in floats.items()]
    return "\n".join(lines) + "\n" + body + f"#endif /* {guard} */\n"
