"""Real-time lookup table of the fuzzy system: a grid precomputed in numpy, interpolated.

The nodes are evaluated by mamdani.evaluate, which computes what scikit-fuzzy computes, bit for
bit, in a fraction of a second (scikit-fuzzy itself takes ~1.5 ms per node, 8-15 s for the
default grid); scikit-fuzzy remains the reference the tests check the table against.

Why not a uniform bilinear grid: the Mamdani centroid bends sharply just past every set peak
(a rule whose output set lies far from the current centroid starts firing), and it has kinks
along the diagonals of every (e set, edot set) block (where min(mu_e, mu_edot) switches operand).
A uniform bilinear grid is 3.8 % of span off at 61x61 and still 0.8 % at 121x121 (measured at
1,500 random points). So the grid is
graded, with nodes clustered toward the set peaks (grid_nodes), and each cell is split into two
triangles along the diagonal parallel to the kink line through it, with linear interpolation on
each triangle: continuous, exact at nodes, and kinks on cell edges. The default 73x73 grid
stays within ~0.55 % of each output's span of scikit-fuzzy (checked at 4,500 points, 3,000 of
them next to set peaks). Inputs outside [-1, 1] are clipped to the grid.

Cached on disk as `fuzzy_table_<hash>.npz` in quadcosim.cache.cache_dir(), the hash covering the
whole FuzzyConfig (rule tables and grid included), the scikit-fuzzy version (the reference the
values equal) and TABLE_FORMAT_VERSION, so any change rebuilds it; an unreadable or
inconsistent cache file is rebuilt and replaced. `lookup` and `lookup_step` are pure Python
(a few µs) and never call scikit-fuzzy.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import tempfile
import zipfile
from collections.abc import Sequence
from importlib.metadata import version
from pathlib import Path
from typing import NamedTuple

import numpy as np

from quadcosim.cache import cache_dir as default_cache_dir
from quadcosim.cache import is_intact, write_checksum
from quadcosim.controller.fuzzy import (
    NORMALISED_LIMIT,
    OUTPUT_LABELS,
    SET_NAMES,
    FuzzyConfig,
    FuzzyGains,
)
from quadcosim.controller.mamdani import evaluate
from quadcosim.registry import OFFSET_FREE_SUFFIX

TABLE_FORMAT_VERSION = 1
"""Bump when the file layout or the table's values change. (Building with mamdani.evaluate
instead of scikit-fuzzy kept version 1: it computes the same values bit for bit.)"""
CACHE_PREFIX = "fuzzy_table_"
HASH_CHARS = 16
_LOAD_ERRORS = (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile)
_N_OUT = len(OUTPUT_LABELS)
ALPHA_INDEX = OUTPUT_LABELS.index("alpha")


def cache_key(config: FuzzyConfig) -> str:
    """Canonical JSON of everything the table depends on."""
    return json.dumps(
        {
            "format_version": TABLE_FORMAT_VERSION,
            "scikit_fuzzy": version("scikit-fuzzy"),
            "config": dataclasses.asdict(config),
        },
        sort_keys=True,
    )


def cache_path(config: FuzzyConfig, cache_dir: Path | str | None = None) -> Path:
    """Cache file for `config` in `cache_dir` (default: quadcosim.cache.cache_dir())."""
    return _path_of_key(cache_key(config), cache_dir)


def _path_of_key(key: str, cache_dir: Path | str | None) -> Path:
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    digest = hashlib.sha256(key.encode()).hexdigest()[:HASH_CHARS]
    return folder / f"{CACHE_PREFIX}{digest}.npz"


def grid_nodes(config: FuzzyConfig) -> np.ndarray:
    """Grid nodes on [-1, 1] for either normalised input, shape (6*m + 1,), m cells per interval.

    Between neighbouring set peaks (spacing 1/3) the nodes are graded geometrically toward both
    peaks: local position tau*expm1(2*k/m * log1p(0.5/tau)) for k = 0..m/2, mirrored, with
    tau = config.table_grading. Set peaks and interval midpoints are nodes.
    """
    m, tau = config.table_cells_per_interval, config.table_grading
    k = np.arange(m // 2 + 1) / m
    half = tau * np.expm1(2.0 * k * np.log1p(0.5 / tau))
    half[-1] = 0.5
    local = np.concatenate([half, 1.0 - half[-2::-1]])
    intervals = len(SET_NAMES) - 1
    spacing = 2.0 * NORMALISED_LIMIT / intervals
    inner = [-NORMALISED_LIMIT + (b + local[:-1]) * spacing for b in range(intervals)]
    return np.concatenate([*inner, [NORMALISED_LIMIT]])


def _anti_diagonal_cells(config: FuzzyConfig, cells_per_axis: int) -> np.ndarray:
    """(cells, cells) bool: split the cell along its anti-diagonal (else its main diagonal).

    Inside each (e set, edot set) block the kinks lie on the block's two diagonals; a cell is
    split along the one it is nearer to, so the kink lines run along cell diagonals.
    """
    m = config.table_cells_per_interval
    p = (np.arange(cells_per_axis) % m)[:, None]
    q = (np.arange(cells_per_axis) % m)[None, :]
    return np.abs(p - q) > np.abs(p + q - (m - 1))


class StepGains(NamedTuple):
    """One control step's fuzzy outputs (FuzzyTable.lookup_step), floats.

    delta_kp, delta_ki, delta_kd: the gain increments of the x, y and z axes; alpha: the fusion
    weight at the error norm (NaN when not asked for).
    """

    delta_kp: tuple[float, float, float]
    delta_ki: tuple[float, float, float]
    delta_kd: tuple[float, float, float]
    alpha: float


class FuzzyTable:
    """Interpolated (delta_kp, delta_ki, delta_kd, alpha) at normalised (e_n, edot_n)."""

    def __init__(self, config: FuzzyConfig, values: np.ndarray, source: str = "built") -> None:
        """values: (4, n, n) outputs (OUTPUT_LABELS order) at grid_nodes(config) [i_e, i_edot]."""
        nodes = grid_nodes(config)
        n = len(nodes)
        values = np.asarray(values, dtype=float)
        if values.shape != (_N_OUT, n, n) or not np.isfinite(values).all():
            raise ValueError(
                f"FuzzyTable values must be finite with shape {(_N_OUT, n, n)}, "
                f"got shape {values.shape}"
            )
        self.config = config
        self.values = values
        self.nodes = nodes
        self.source = source
        """'built' (computed here) or 'cache' (read from a cache file)."""
        self._inv_error_scale = 1.0 / config.error_scale_m
        self._inv_rate_scale = 1.0 / config.error_rate_scale_m_s
        cells = n - 1
        self._anti = _anti_diagonal_cells(config, cells)
        self._anti_list = self._anti.tolist()
        self._values_list = values.tolist()
        self._cells: list[tuple[bool, tuple[float, ...], tuple[float, ...]] | None]
        self._cells = [None] * (cells * cells)
        """Each cell's (anti-diagonal split, first triangle's and second triangle's (a, b, c)
        of the four outputs), made on its first look-up (_cell): a table is built in a
        millisecond and a flight visits a few of its cells."""
        self._n_cells = cells
        self._node_list = nodes.tolist()
        self._inv_width = (1.0 / np.diff(nodes)).tolist()
        # Buckets narrower than the narrowest cell: a bucket's cell is its left edge's or next.
        self._bucket_per_unit = math.ceil(1.0 / float(np.diff(nodes).min()))
        buckets = int(2 * NORMALISED_LIMIT * self._bucket_per_unit) + 1
        edges = -NORMALISED_LIMIT + np.arange(buckets) / self._bucket_per_unit
        first_cell = np.searchsorted(nodes, edges, side="right") - 1
        self._bucket_cell = np.clip(first_cell, 0, cells - 1).tolist()

    @classmethod
    def build(cls, config: FuzzyConfig) -> FuzzyTable:
        """Evaluate the fuzzy system at every grid node with mamdani.evaluate (numpy, the values
        scikit-fuzzy computes, bit for bit; the default 73x73 grid in a few tenths of a second)."""
        nodes = grid_nodes(config)
        e, edot = np.meshgrid(nodes, nodes, indexing="ij")
        return cls(config, np.stack(evaluate(config, e, edot)), source="built")

    @classmethod
    def load(cls, path: Path | str, config: FuzzyConfig, key: str | None = None) -> FuzzyTable:
        """Read a cache file; ValueError/OSError if it is unreadable or not built from `config`
        (key: cache_key(config), when the caller has it)."""
        with open(path, "rb") as stream:
            data = np.load(stream, allow_pickle=False)
            if not isinstance(data, np.lib.npyio.NpzFile):
                raise ValueError(f"fuzzy table cache {path} is not an .npz archive")
            with data:
                stored_key = str(data["key"])
                values = data["values"]
        if stored_key != (cache_key(config) if key is None else key):
            raise ValueError(f"fuzzy table cache {path} was built from another configuration")
        return cls(config, values, source="cache")

    def save(self, path: Path | str) -> None:
        """Write atomically (temporary file in the same folder, then rename)."""
        path = Path(path)
        handle, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
        try:
            with os.fdopen(handle, "wb") as stream:
                np.savez(stream, values=self.values, key=np.array(cache_key(self.config)))
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    @classmethod
    def load_or_build(
        cls, config: FuzzyConfig | None = None, cache_dir: Path | str | None = None
    ) -> FuzzyTable:
        """The table for `config` (default FuzzyConfig()): from the cache when the entry is intact
        (its checksum matches) and readable, else built and cached."""
        config = FuzzyConfig() if config is None else config
        key = cache_key(config)
        path = _path_of_key(key, cache_dir)
        if is_intact(path):
            try:
                return cls.load(path, config, key)
            except _LOAD_ERRORS:
                pass  # foreign or unreadable file: rebuilt and overwritten below
        table = cls.build(config)
        table.save(path)
        write_checksum(path)
        return table

    def _cell(self, i: int, j: int) -> tuple[bool, tuple[float, ...], tuple[float, ...]]:
        """Cell (i, j)'s entry of self._cells, made and kept: per output (a, b, c) of value =
        a + b*fe + c*fd on the cell's two triangles, fe, fd in [0, 1] locating the point in the
        cell. Main-diagonal split: first triangle fe >= fd; anti-diagonal: fe + fd <= 1."""
        anti = self._anti_list[i][j]
        first: list[float] = []
        second: list[float] = []
        for out in self._values_list:
            v00, v10, v01, v11 = out[i][j], out[i + 1][j], out[i][j + 1], out[i + 1][j + 1]
            if anti:
                first += (v00, v10 - v00, v01 - v00)
                second += (v10 + v01 - v11, v11 - v01, v11 - v10)
            else:
                first += (v00, v10 - v00, v11 - v10)
                second += (v00, v11 - v01, v01 - v00)
        cell = (anti, tuple(first), tuple(second))
        self._cells[i * self._n_cells + j] = cell
        return cell

    def _interpolate(self, e_n: float, edot_n: float) -> tuple[float, float, float, float]:
        """The four outputs at normalised inputs, clipped to [-1, 1]; NaN raises ValueError.

        The cell of each input: its bucket's first cell or the next; then the cell's triangle.
        """
        if e_n != e_n:
            raise ValueError(f"fuzzy input e_n is NaN, got {e_n!r}")
        if edot_n != edot_n:
            raise ValueError(f"fuzzy input edot_n is NaN, got {edot_n!r}")
        lim, nodes, per_unit = NORMALISED_LIMIT, self._node_list, self._bucket_per_unit
        x = -lim if e_n < -lim else (lim if e_n > lim else e_n)
        y = -lim if edot_n < -lim else (lim if edot_n > lim else edot_n)
        i = self._bucket_cell[int((x + lim) * per_unit)]
        if x > nodes[i + 1]:
            i += 1
        j = self._bucket_cell[int((y + lim) * per_unit)]
        if y > nodes[j + 1]:
            j += 1
        fx = (x - nodes[i]) * self._inv_width[i]
        fy = (y - nodes[j]) * self._inv_width[j]
        cell = self._cells[i * self._n_cells + j]
        anti, first, second = cell if cell is not None else self._cell(i, j)
        use_first = (fx + fy <= 1.0) if anti else (fx >= fy)
        a0, b0, c0, a1, b1, c1, a2, b2, c2, a3, b3, c3 = first if use_first else second
        return (
            a0 + b0 * fx + c0 * fy,
            a1 + b1 * fx + c1 * fy,
            a2 + b2 * fx + c2 * fy,
            a3 + b3 * fx + c3 * fy,
        )

    def c_layout(self) -> dict[str, np.ndarray | float | int]:
        """What a C twin of `_interpolate` needs (the timing calibration's kernels.c, the
        compiled step's scenarios/flight/c/compiled_step.c): the nodes, 1 / width per cell,
        each bucket's first cell, buckets per unit, the node values (4, n, n), cells per
        interval and the inverse scales of the inputs."""
        return {
            "nodes": self.nodes,
            "inv_width": np.array(self._inv_width),
            "bucket_cell": np.array(self._bucket_cell),
            "buckets_per_unit": self._bucket_per_unit,
            "values": self.values,
            "cells_per_interval": self.config.table_cells_per_interval,
            "inv_error_scale": self._inv_error_scale,
            "inv_rate_scale": self._inv_rate_scale,
        }

    def lookup(self, e_n: float, edot_n: float) -> FuzzyGains:
        """(delta_kp, delta_ki, delta_kd, alpha) at normalised inputs, clipped to [-1, 1].

        Pure Python, a few µs. NaN raises ValueError naming the input.
        """
        return FuzzyGains(*self._interpolate(e_n, edot_n))

    def lookup_error(self, error_m: float, error_rate_m_s: float) -> FuzzyGains:
        """`lookup` at an error [m] and its rate [m/s], normalised by the config's scales."""
        return FuzzyGains(
            *self._interpolate(
                error_m * self._inv_error_scale, error_rate_m_s * self._inv_rate_scale
            )
        )

    def lookup_step(
        self,
        error_m: Sequence[float],
        error_rate_m_s: Sequence[float],
        error_norm_m: float | None = None,
    ) -> StepGains:
        """Everything one control step takes from the fuzzy module, in one call (floats).

        error_m: e = p_ref - p (x, y, z) [m], error_rate_m_s: e_dot = v_ref - v [m/s]. The gain
        increments of each axis come from (e_i, e_dot_i). With error_norm_m = |e| [m], alpha
        comes from (|e|, d|e|/dt), d|e|/dt = (e . e_dot) / |e| [m/s] (0 at |e| = 0); without
        it alpha is NaN.
        """
        inv_error, inv_rate, interpolate = (
            self._inv_error_scale,
            self._inv_rate_scale,
            self._interpolate,
        )
        ex, ey, ez = error_m
        rx, ry, rz = error_rate_m_s
        x = interpolate(ex * inv_error, rx * inv_rate)
        y = interpolate(ey * inv_error, ry * inv_rate)
        z = interpolate(ez * inv_error, rz * inv_rate)
        alpha = math.nan
        if error_norm_m is not None:
            norm_rate = (ex * rx + ey * ry + ez * rz) / error_norm_m if error_norm_m > 0.0 else 0.0
            alpha = interpolate(error_norm_m * inv_error, norm_rate * inv_rate)[ALPHA_INDEX]
        return StepGains((x[0], y[0], z[0]), (x[1], y[1], z[1]), (x[2], y[2], z[2]), alpha)

    def lookup_many(self, e_n: np.ndarray, edot_n: np.ndarray) -> FuzzyGains:
        """Vectorised lookup: broadcastable arrays in, arrays of the broadcast shape out."""
        e_arr, edot_arr = np.broadcast_arrays(np.asarray(e_n, float), np.asarray(edot_n, float))
        for name, arr in (("e_n", e_arr), ("edot_n", edot_arr)):
            if np.isnan(arr).any():
                raise ValueError(f"fuzzy input {name} contains NaN")
        nodes, last = self.nodes, self._n_cells - 1
        x = np.clip(e_arr, -NORMALISED_LIMIT, NORMALISED_LIMIT)
        y = np.clip(edot_arr, -NORMALISED_LIMIT, NORMALISED_LIMIT)
        i = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, last)
        j = np.clip(np.searchsorted(nodes, y, side="right") - 1, 0, last)
        fx = (x - nodes[i]) / (nodes[i + 1] - nodes[i])
        fy = (y - nodes[j]) / (nodes[j + 1] - nodes[j])
        v = self.values
        v00, v10, v01, v11 = v[:, i, j], v[:, i + 1, j], v[:, i, j + 1], v[:, i + 1, j + 1]
        anti = self._anti[i, j]
        main = np.where(
            fx >= fy,
            v00 + (v10 - v00) * fx + (v11 - v10) * fy,
            v00 + (v11 - v01) * fx + (v01 - v00) * fy,
        )
        skew = np.where(
            fx + fy <= 1.0,
            v00 + (v10 - v00) * fx + (v01 - v00) * fy,
            v10 + v01 - v11 + (v11 - v01) * fx + (v11 - v10) * fy,
        )
        return FuzzyGains(*np.where(anti, skew, main))


def needed_by(controller_name: str, fuzzy_adaptive: bool) -> bool:
    """Whether a controller of this name uses the table: the parallel ones always (alpha), the
    PID when its gains adapt (ControllerConfig.fuzzy_adaptive)."""
    return controller_name.removesuffix(OFFSET_FREE_SUFFIX) == "parallel" or (
        controller_name == "pid" and fuzzy_adaptive
    )
