"""The vectorized CSV writer gives np.savetxt(fmt="%.12g")'s text byte for byte."""

from __future__ import annotations

import io

import numpy as np

from vdcgraph.simulation.csv_format import format_csv


def _savetxt(data: np.ndarray, header: str) -> bytes:
    f = io.StringIO()
    np.savetxt(f, data, delimiter=",", header=header, comments="", fmt="%.12g")
    return f.getvalue().encode()


def test_same_bytes_as_savetxt_on_hard_numbers():
    rng = np.random.default_rng(3)
    d = rng.standard_normal((4000, 7)) * 10.0 ** rng.integers(-30, 30, (4000, 7))
    special = [0.0, -0.0, np.nan, np.inf, -np.inf, 5e-324, 1e-310, 1.7976931348623157e308, 1e12, 999999999999.5,
               999999999999.4, 1e-4, 9.99999999999995e-5, 9.9999999999994e-5, 1e-5, 123456789012.0, 0.5, -2.5e-7,
               1e100, -1e-100, 0.1, 0.3, 1 / 3, 2 / 3, 1.25, 100.0, 1e11, 12345678901.25, 0.000123456789012345]
    d.ravel()[: len(special)] = special
    d[:, 0] = np.arange(4000) * 1e-3  # a time column: fixed notation, few digits
    d[-1] = [1.0, 10.0, 1e2, 1e3, 1e-1, 1e-2, 1e-3]
    assert format_csv(d, "a,b,c,d,e,f,g") == _savetxt(d, "a,b,c,d,e,f,g")


def test_same_bytes_on_a_run_and_on_no_rows():
    import vdcgraph

    r = vdcgraph.simulate(vdcgraph.load_robot("system1_robust"), duration=1.0)
    d = np.column_stack([r.t, *r.series.values()])
    header = ",".join(["t", *r.series])
    assert format_csv(d, header) == _savetxt(d, header)
    assert format_csv(np.zeros((0, 3)), "x,y,z") == _savetxt(np.zeros((0, 3)), "x,y,z")
    assert format_csv(np.array([[1.5]]), "x") == b"x\n1.5\n"


def test_written_in_pieces_of_whole_rows():
    from vdcgraph.simulation.csv_format import iter_csv

    d = np.random.default_rng(5).standard_normal((1001, 7)) * 1e-3
    pieces = list(iter_csv(d, "h", chunk=700))  # 100 rows a piece
    assert len(pieces) == 1 + 11 and all(p.endswith(b"\n") for p in pieces)
    assert b"".join(pieces) == _savetxt(d, "h")
