"""Block-based straight scans of Jump Point Search: the grid as 64-bit words.

A straight scan (`grid_kernels._jump_straight`) walks cell by cell until it meets a blocked
cell or a forced neighbour (a free cell beside it whose cell one step back is blocked).  Held
as bits, 64 cells of a line and of its two side lines answer that question at once: a word's
stop bits are ``blocked | (side_back & ~side)`` for both sides, ``side_back`` being the side
line shifted one cell against the direction of travel, and the scan's end is the first stop
bit past the start (count trailing zeros going east or south, leading zeros going west or
north).  This is the block-based scan of Harabor's JPS (Harabor & Grastien, "Improving Jump
Point Search", ICAPS 2014, section "Block-based Symmetry Breaking").

`bitboards` packs a padded grid (`grid_kernels.pad`: a border of blocked cells, which ends
every scan) twice: by rows for the east-west scans and by columns (the grid transposed) for
the north-south ones.  Line ``y``'s cell ``x`` is bit ``x % 64`` of word ``1 + x // 64``; the
first and last words of a line are zeros, so a word's neighbours always exist.  1 bit a cell
a board: 1000 x 1000 cells take 2 x 127 kB.
"""
from __future__ import annotations

import numpy as np
from numba import njit
from numba.cpython.unsafe.numbers import leading_zeros, trailing_zeros

ALL = np.uint64(0xFFFFFFFFFFFFFFFF)
ONE = np.uint64(1)
U63 = np.uint64(63)


def _pack(lines: np.ndarray) -> np.ndarray:
    n = (lines.shape[1] + 63) // 64
    cells = np.zeros((lines.shape[0], n * 64), np.uint8)
    cells[:, :lines.shape[1]] = lines != 0
    words = np.packbits(cells, axis=1, bitorder="little").view("<u8")   # cell x: bit x % 64 of word x // 64
    out = np.zeros((lines.shape[0], n + 2), np.uint64)
    out[:, 1:-1] = words
    return out


def bitboards(blocked_padded: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The padded blocked mask (uint8, 1 = blocked) as bits: (by rows, by columns), uint64 words."""
    return _pack(blocked_padded), _pack(np.ascontiguousarray(blocked_padded.T))


@njit(cache=True, inline="always")
def _bit(board, y, x):
    return (board[y, (x >> 6) + 1] >> np.uint64(x & 63)) & ONE


@njit(cache=True)
def _stop_after(board, y, x0):
    """The first cell x > x0 of line y that is blocked or has a forced neighbour on line y - 1 or
    y + 1 (free at x, blocked at x - 1).  Line y's padded border ends the loop."""
    x = x0 + 1
    k = (x >> 6) + 1
    mask = ALL << np.uint64(x & 63)
    while True:
        u, d = board[y - 1, k], board[y + 1, k]
        u_back = (u << ONE) | (board[y - 1, k - 1] >> U63)
        d_back = (d << ONE) | (board[y + 1, k - 1] >> U63)
        s = (board[y, k] | (u_back & ~u) | (d_back & ~d)) & mask
        if s != 0:
            return ((k - 1) << 6) + np.int64(trailing_zeros(s))
        k += 1
        mask = ALL


@njit(cache=True)
def _stop_before(board, y, x0):
    """`_stop_after` going the other way: the first cell x < x0 that is blocked or has a side cell
    free at x and blocked at x + 1."""
    x = x0 - 1
    k = (x >> 6) + 1
    mask = ALL >> np.uint64(63 - (x & 63))
    while True:
        u, d = board[y - 1, k], board[y + 1, k]
        u_back = (u >> ONE) | (board[y - 1, k + 1] << U63)
        d_back = (d >> ONE) | (board[y + 1, k + 1] << U63)
        s = (board[y, k] | (u_back & ~u) | (d_back & ~d)) & mask
        if s != 0:
            return ((k - 1) << 6) + 63 - np.int64(leading_zeros(s))
        k -= 1
        mask = ALL


@njit(cache=True)
def block_jump_straight(bits, r, c, dr, dc, gr, gc):
    """`grid_kernels._jump_straight` on `bitboards` (``bits``): the jump point's (row, col) from the
    free cell (r, c) along the straight (dr, dc), the goal if the scan reaches it, else (-1, -1)."""
    by_rows, by_cols = bits
    if dr == 0:
        board, y, x0, on_line, gx, step = by_rows, r + 1, c + 1, gr == r, gc + 1, dc
    else:
        board, y, x0, on_line, gx, step = by_cols, c + 1, r + 1, gc == c, gr + 1, dr
    if step > 0:
        x = _stop_after(board, y, x0)
        if on_line and x0 < gx <= x:
            return gr, gc
    else:
        x = _stop_before(board, y, x0)
        if on_line and x <= gx < x0:
            return gr, gc
    if _bit(board, y, x):
        return -1, -1
    if dr == 0:
        return r, x - 1
    return x - 1, c
