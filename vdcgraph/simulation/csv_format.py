"""Vectorized ``%.12g`` CSV formatting: the text ``np.savetxt(fmt="%.12g", delimiter=",")`` writes, byte for
byte, with numpy's vectorized operations instead of one Python format per number.

Each number's twelve significant digits come from one floating-point scaling, ``m = rint(|x| 10^(11 - e))``.
That is the correctly rounded decimal unless the scaled value lies within 1e-3 of a rounding tie (or the
decimal exponent ``e`` is off by one next to a power of ten): those few numbers (about 2 in 10^4), and
non-finite ones, are formatted by Python's own ``%.12g``. The digits are then laid out as C's ``%g`` does
(fixed notation for exponents -4 .. 11, else ``d.ddde+XX``; trailing zeros removed) into a byte matrix, one
row per number, and the padding is squeezed out.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

__all__ = ["format_csv", "iter_csv"]

_P = 12  # significant digits of %.12g
_ZERO, _DOT, _E, _MINUS, _PLUS = (ord(c) for c in "0.e-+")
# "000" .. "999" packed in a uint32 each (4th byte 0), in memory order
_DIGITS3 = np.frombuffer(b"".join(f"{i:03d}".encode() + b"\0" for i in range(1000)), dtype=np.uint32)
_TZ3 = np.array([3] + [len(f"{i:03d}") - len(f"{i:03d}".rstrip("0")) for i in range(1, 1000)])  # trailing 0s


def _template(X: int, nd: int) -> list[int]:
    """The ``%.12g`` body of a number with decimal exponent X and nd significant digits: entries >= 0 are
    digit indices, entries < 0 literal bytes (negated)."""
    digits = list(range(nd))
    if -4 <= X < _P:  # fixed notation
        if X >= 0:
            out = list(range(X + 1))
            return out + ([-_DOT] + digits[X + 1 :] if nd > X + 1 else [])
        return [-_ZERO, -_DOT] + [-_ZERO] * (-X - 1) + digits
    mant = [0] + ([-_DOT] + digits[1:] if nd > 1 else [])
    exp = f"{abs(X):02d}"
    return mant + [-_E, -(_MINUS if X < 0 else _PLUS)] + [-ord(c) for c in exp]


def format_csv(data: NDArray[np.float64], header: str) -> bytes:
    """``header`` and the rows of ``data`` as ``%.12g`` joined by commas, one row per line (``\\n``).

    Parameters
    ----------
    data : ndarray, shape (n_rows, n_cols)
    header : str
        The first line, without its newline.
    """
    return b"".join(iter_csv(data, header))


def iter_csv(data: NDArray[np.float64], header: str, chunk: int = 1 << 18) -> Iterator[bytes]:
    """:func:`format_csv` in pieces of about ``chunk`` numbers (whole rows), so that a long run's file is
    written with a few tens of MB of scratch memory, not ~100 bytes per number at once."""
    data = np.ascontiguousarray(data, dtype=float)
    yield (header + "\n").encode()
    n_cols = max(1, data.shape[1] if data.ndim == 2 else 1)
    rows = max(1, chunk // n_cols)
    flat = data.reshape(-1, n_cols)
    for r0 in range(0, flat.shape[0], rows):
        yield _rows(flat[r0 : r0 + rows], n_cols)


def _rows(data: NDArray[np.float64], n_cols: int) -> bytes:
    """The CSV lines of ``data`` (no header), C-contiguous rows of ``n_cols`` numbers."""
    x = np.ascontiguousarray(data).ravel()
    if not x.size:
        return b""
    ax = np.abs(x)
    nz = np.isfinite(x) & (ax > 0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        e = np.floor(np.log10(np.where(nz, ax, 1.0))).astype(np.int64)
        scaled = ax * np.power(10.0, (_P - 1) - e)  # the twelve digits before the point (exact 10^k, k <= 22)
        m = np.rint(scaled)
        frac = np.where(nz, scaled - np.floor(scaled), 0.0)
    # Python's own %.12g where the scaled value is near a tie, the exponent is off by one, or not finite
    slow = ~np.isfinite(x) | (nz & ((np.abs(frac - 0.5) < 1e-3) | ~(m >= 10.0 ** (_P - 1)) | ~(m < 10.0**_P)
                                    | (np.abs(e) > 290)))
    fast = nz & ~slow
    m = np.where(fast, m, 0.0)
    # four 3-digit chunks of m (exact in doubles: m < 10^12), their digits and trailing zeros by table
    chunks = np.empty((x.size, 4), dtype=np.intp)
    for i, scale in enumerate((1e9, 1e6, 1e3)):
        c = np.floor(m / scale)
        chunks[:, i] = c
        m = m - c * scale
    chunks[:, 3] = m
    # (n, 16) bytes: digit i of the twelve at byte 4 (i // 3) + i % 3 (each chunk's 4th byte is padding)
    digits = _DIGITS3.take(chunks).view(np.uint8)
    tz = np.zeros(x.size, dtype=np.int64)
    done = np.zeros(x.size, dtype=bool)
    for i in (3, 2, 1, 0):
        c = chunks[:, i]
        tz = np.where(done, tz, tz + _TZ3.take(c))
        done |= c != 0
    nd = _P - tz
    # layout class of every fast number: (X, nd); zeros are class "0"
    X = np.where(fast, e, 0)
    key = np.where(fast, (X + 300) * 16 + nd, 0).astype(np.int16)
    neg = np.signbit(x) & ~slow
    classes = np.flatnonzero(np.bincount(key, minlength=1))
    templates = {c: [-_ZERO] if c == 0 else _template(c // 16 - 300, c % 16) for c in classes.tolist()}
    width = 24  # sign, the widest body ("1.23456789012e-100", 18), separator; 0 bytes are padding
    order = np.argsort(key, kind="stable")  # radix sort of small integers: the numbers of one layout together
    bounds = np.append(np.searchsorted(key[order], classes), x.size)
    ds = digits[order]
    srt = np.zeros((x.size, width), dtype=np.uint8)  # rows in the sorted order, built a class at a time
    for c, lo, hi in zip(classes.tolist(), bounds[:-1].tolist(), bounds[1:].tolist()):
        t = np.array(templates[c])
        d = t >= 0
        body = srt[lo:hi, 1 : 1 + t.size]
        if d.any():
            body[:, d] = ds[lo:hi][:, 4 * (t[d] // 3) + t[d] % 3]
        body[:, ~d] = -t[~d]
    out = np.empty_like(srt)
    out.view(f"V{width}")[order, 0] = srt.view(f"V{width}")[:, 0]  # back to the original order
    out[neg, 0] = _MINUS
    for i in np.flatnonzero(slow).tolist():
        txt = ("%.12g" % float(x[i])).encode()  # noqa: UP031  (exactly what np.savetxt writes)
        out[i] = 0
        out[i, : len(txt)] = np.frombuffer(txt, dtype=np.uint8)
    out[:, -1] = ord(",")
    out[n_cols - 1 :: n_cols, -1] = ord("\n")
    return out[out != 0].tobytes()
