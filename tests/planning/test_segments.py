"""Segment rows made on first read (planning/segments.py) and the rows' polygons written in
place (planning/projection.row_polygons): the same numbers, bit for bit, as the eager
formulas they replace (issue 23), on random rows."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from torus_bench.errors import LimitError
from torus_bench.planning.projection import row_polygons
from torus_bench.planning.segments import segment_rows


def _rows(k: int, n: int = 30, r: int = 9, seed: int = 0) -> SimpleNamespace:
    """What segment_rows and row_polygons read of a PathDynamics, random."""
    rng = np.random.default_rng(seed)
    return SimpleNamespace(system="random", s=np.sort(rng.uniform(0.0, 3.0, n)), k=k, n=n, n_rows=r,
                           P=rng.normal(size=(n, r, 2 + k)), p0=rng.normal(size=(n, r)),
                           hi=rng.uniform(0.5, 20.0, r))


def _eager(pd: SimpleNamespace) -> tuple[np.ndarray, ...]:
    """The segment rows as segment_rows built them before (C, l, u, Cp, lp, up)."""
    Pn = pd.P / pd.hi[None, :, None]
    p0n = pd.p0 / pd.hi[None, :]
    k, r = pd.k, pd.n_rows
    delta = np.diff(pd.s)
    C = np.zeros((delta.size, 2 * r, 2 + 2 * k))
    a, b = Pn[:-1], Pn[1:]
    C[:, :r, 0] = a[:, :, 0]
    C[:, :r, 1] = a[:, :, 1]
    C[:, :r, 2:2 + k] = a[:, :, 2:]
    C[:, r:, 0] = b[:, :, 0] + 2.0 * delta[:, None] * b[:, :, 1]
    C[:, r:, 1] = b[:, :, 1]
    C[:, r:, 2 + k:] = b[:, :, 2:]
    off = np.concatenate([p0n[:-1], p0n[1:]], axis=1)
    return C, -1.0 - off, 1.0 - off, Pn, -1.0 - p0n, 1.0 - p0n


@pytest.mark.parametrize("k", [0, 3])
def test_segment_rows_as_before(k: int) -> None:
    pd = _rows(k, seed=k)
    rows = segment_rows(pd)  # type: ignore[arg-type]
    for new, old in zip((rows.C, rows.l, rows.u, rows.Cp, rows.lp, rows.up), _eager(pd), strict=True):
        assert new.shape == old.shape
        assert np.array_equal(new, old)
    assert rows.C is rows.C  # made once
    assert rows.n_segments == pd.n - 1 and rows.k == k


def test_segment_rows_follow_their_grid() -> None:
    """The check sees a wrong grid: the rows at s_i+1 carry 2 d_i x (other s, other C)."""
    pd = _rows(0)
    other = SimpleNamespace(**{**vars(pd), "s": pd.s * 1.5})
    assert not np.array_equal(segment_rows(other).C, _eager(pd)[0])  # type: ignore[arg-type]


def test_row_polygons_as_before() -> None:
    pd = _rows(0, seed=4)
    poly = row_polygons(pd)  # type: ignore[arg-type]
    Pn, p0n = pd.P / pd.hi[None, :, None], pd.p0 / pd.hi[None, :]
    assert np.array_equal(poly.F, np.concatenate([Pn, -Pn], axis=1))
    assert np.array_equal(poly.g, np.concatenate([1.0 - p0n, 1.0 + p0n], axis=1))
    assert poly.F.flags.c_contiguous and poly.g.flags.c_contiguous
    assert np.array_equal(poly.count, np.full(pd.n, 2 * pd.n_rows))
    with pytest.raises(LimitError, match="free"):
        row_polygons(_rows(3))  # type: ignore[arg-type]
