"""Tile binning: the (tile, splat) entries of every tile, sorted front to back by (depth, index)
inside each tile, and the splat-major slots of their per-entry outputs.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .common import _OPTS, PROJECT_CHUNK, TILE_H_BITS, TILE_W_BITS


@njit(**_OPTS)
def _radix_sort_by_key(keys, vals, vals2, n_bytes):  # pragma: no cover - compiled
    """Stable in-place sort of (keys, vals, vals2) by unsigned keys of ``n_bytes`` bytes: LSD
    radix, 8-bit digits, passes whose digit is the same for every key skipped."""
    n = keys.shape[0]
    if n < 2:
        return
    count = np.empty(257, np.int64)
    src_k, src_v, src_w = keys, vals, vals2
    dst_k = np.empty_like(keys)
    dst_v = np.empty_like(vals)
    dst_w = np.empty_like(vals2)
    for byte in range(n_bytes):
        shift = 8 * byte
        count[:] = 0
        for j in range(n):
            count[((src_k[j] >> shift) & 255) + 1] += 1
        if count[((src_k[0] >> shift) & 255) + 1] == n:
            continue  # one digit value for all keys: this pass would not move anything
        for d in range(256):
            count[d + 1] += count[d]
        for j in range(n):
            d = (src_k[j] >> shift) & 255
            pos = count[d]
            count[d] = pos + 1
            dst_k[pos] = src_k[j]
            dst_v[pos] = src_v[j]
            dst_w[pos] = src_w[j]
        src_k, src_v, src_w, dst_k, dst_v, dst_w = dst_k, dst_v, dst_w, src_k, src_v, src_w
    if src_k is not keys:
        keys[:] = src_k
        vals[:] = src_v
        vals2[:] = src_w


@njit(**_OPTS)
def _radix_sort_packed(packed, tmp):  # pragma: no cover - compiled
    """Stable LSD radix sort of uint64 words by their upper 32 bits (8-bit digits; the four
    histograms in one pass; passes whose digit is the same for every word skipped). Returns the
    array (``packed`` or ``tmp``) that holds the result. One word per element moves half the
    bytes of a (key, value, value) triple and issues one store instead of three."""
    n = packed.shape[0]
    count = np.zeros((4, 256), np.int32)
    for j in range(np.uint64(n)):  # unsigned indices: no wrap-around selects
        x = np.uint32(packed[j] >> np.uint64(32))
        count[0, x & np.uint32(255)] += 1
        count[1, (x >> np.uint32(8)) & np.uint32(255)] += 1
        count[2, (x >> np.uint32(16)) & np.uint32(255)] += 1
        count[3, x >> np.uint32(24)] += 1
    src = packed
    dst = tmp
    for b in range(4):
        shift = np.uint64(32 + 8 * b)
        if n == 0 or count[b, np.uint32(src[0] >> shift) & np.uint32(255)] == n:
            continue  # one digit value for all keys: this pass would not move anything
        total = np.int32(0)
        for d in range(256):
            c = count[b, d]
            count[b, d] = total
            total += c
        for j in range(np.uint64(n)):
            x = src[j]
            d = np.uint32(x >> shift) & np.uint32(255)
            pos = count[b, d]
            count[b, d] = pos + np.int32(1)
            dst[np.uint32(pos)] = x
        src, dst = dst, src
    return src


@njit(inline="always", **_OPTS)
def _sort_tile(depth_keys, raw_splat, raw_slot, slot_splat, e0, e1, packed, tmp, entry_key,
               entry_splat, entry_slot):  # pragma: no cover - compiled
    """Entries e0 .. e1 - 1 of one tile (in index order) into entry_splat / entry_slot, stably
    sorted by depth key. 32-bit keys: the placing pass wrote each entry as one uint64 word,
    depth bits << 32 | slot, into ``packed``; they are sorted by their upper half and the splat
    is read back through slot_splat. 64-bit keys (float64 depths): the (splat, slot) pairs in
    raw_splat / raw_slot, by the three-array sort."""
    n = e1 - e0
    if depth_keys.itemsize == 4:
        b = np.uint64(e0)
        res = _radix_sort_packed(packed[e0:e1], tmp[e0:e1])
        for j in range(np.uint64(n)):  # unsigned indices: no wrap-around selects
            slot = res[j] & np.uint64(0xFFFFFFFF)
            entry_slot[b + j] = slot
            entry_splat[b + j] = slot_splat[slot]
    else:
        for j in range(e0, e1):
            entry_splat[j] = raw_splat[j]
            entry_slot[j] = raw_slot[j]
            entry_key[j] = depth_keys[raw_splat[j]]
        _radix_sort_by_key(entry_key[e0:e1], entry_splat[e0:e1], entry_slot[e0:e1],
                           depth_keys.itemsize)


@njit(inline="always", **_OPTS)
def _tile_span(boxes, visible, i):  # pragma: no cover - compiled
    """(tx0, tx1, ty0, ty1, v): the tiles splat i's box touches and v = 1 if it is visible;
    (0, 0, 0, 0, 0) if it is not, so that callers can use the span without a branch (boxes of
    visible splats are non-negative: shifts, not floor division)."""
    v = visible[i]
    return ((boxes[i, 0] >> TILE_W_BITS) if v else 0, (boxes[i, 1] >> TILE_W_BITS) if v else 0,
            (boxes[i, 2] >> TILE_H_BITS) if v else 0, (boxes[i, 3] >> TILE_H_BITS) if v else 0,
            np.int64(v))


@njit(**_OPTS)
def _count_chunk(boxes, visible, i0, i1, n_tiles_x, n_tiles_y, cells,
                 counts):  # pragma: no cover - compiled
    """counts[t] = entries of splats i0 .. i1 - 1 in tile t; returns their total. Each splat adds
    +-1 at the four corners of its tile rectangle in a (n_tiles_y + 1) x (n_tiles_x + 1)
    difference grid ``cells`` (four increments, no loop over its tiles: no mispredicted trip
    counts), and a 2-D prefix sum turns the grid into counts."""
    grid_w = np.uint64(n_tiles_x + 1)
    cells[:] = 0
    run = 0
    one = np.uint64(1)
    for i in range(np.uint64(i0), np.uint64(i1)):  # unsigned indices: no wrap-around selects
        tx0, tx1, ty0, ty1, v = _tile_span(boxes, visible, i)
        top = np.uint64(ty0) * grid_w
        bottom = np.uint64(ty1 + 1) * grid_w
        cells[top + np.uint64(tx0)] += v
        cells[top + np.uint64(tx1) + one] -= v
        cells[bottom + np.uint64(tx0)] -= v
        cells[bottom + np.uint64(tx1) + one] += v
        run += v * (tx1 - tx0 + 1) * (ty1 - ty0 + 1)
    for ty in range(n_tiles_y):
        acc = 0
        for tx in range(n_tiles_x):
            acc += cells[ty * (n_tiles_x + 1) + tx]
            above = counts[(ty - 1) * n_tiles_x + tx] if ty > 0 else 0
            counts[ty * n_tiles_x + tx] = acc + above
    return run


@njit(**_OPTS)
def _place_chunk(boxes, visible, depth_keys, i0, i1, n_tiles_x, slot0, offsets, packed,
                 raw_splat, raw_slot, slot_splat, splat_start):  # pragma: no cover - compiled
    """Writes the entries of splats i0 .. i1 - 1 (tile by tile, row-major) at offsets[t] of
    their tiles (advancing them), and their slots from slot0 on: for 32-bit depth keys one word
    per entry, depth bits << 32 | slot, into ``packed`` (one scattered store per entry; the
    (splat, slot) pairs of two arrays were two, to two cache lines), for 64-bit keys the pair
    into raw_splat / raw_slot. (A fixed, branch-free loop of four steps for the 98% of splats
    touching at most four tiles measured 1.3x slower on one thread, a single loop over the
    splat's tiles the same: this pass is not bound by its mispredicted trip counts.)"""
    narrow = depth_keys.itemsize == 4
    slot = np.uint64(slot0)
    one = np.uint64(1)
    for i in range(np.uint64(i0), np.uint64(i1)):  # unsigned indices: no wrap-around selects
        splat_start[i] = slot
        tx0, tx1, ty0, ty1, v = _tile_span(boxes, visible, i)
        if not v:
            continue
        key = np.uint64(depth_keys[i]) << np.uint64(32)  # used for 32-bit keys only
        for ty in range(ty0, ty1 + 1):
            for tx in range(tx0, tx1 + 1):
                t = np.uint64(ty * n_tiles_x + tx)
                e = np.uint64(offsets[t])
                offsets[t] = e + one
                if narrow:
                    packed[e] = key | slot
                else:
                    raw_splat[e] = i
                    raw_slot[e] = slot
                slot_splat[slot] = i
                slot += one


@njit(parallel=True, **_OPTS)
def bin_tiles(boxes, visible, depth_keys, n_tiles_x, n_tiles_y, counts,
              chunk_entries):  # pragma: no cover - compiled
    """Entries grouped by tile and sorted front to back inside a tile by (depth, index).

    ``depth_keys`` are unsigned keys that order like the depths (the bit patterns of positive
    float depths); counts [C, T] and chunk_entries [C + 1] are :func:`project_and_cull`'s
    per-chunk entry counts (C chunks of PROJECT_CHUNK splats). Returns tile_start [T + 1],
    entry_splat [E] (input index of each entry's splat), splat_start [N + 1], slot_splat [E]
    (the splat of each slot) and entry_slot [E]: where each entry's per-entry outputs go in
    splat-major order (splat i owns slots splat_start[i] .. splat_start[i + 1] - 1, tile by
    tile), so that the per-splat sums read contiguous memory. The chunks are placed
    (:func:`_place_chunk`) in parallel, then each tile is sorted. splat_start is written by the
    placing pass from each chunk's entry count, not by a serial prefix sum over the splats."""
    n = boxes.shape[0]
    n_tiles = n_tiles_x * n_tiles_y
    n_chunks = counts.shape[0]
    chunk = PROJECT_CHUNK
    chunk_entries[0] = 0
    tile_start = np.zeros(n_tiles + 1, np.int64)
    offsets = np.empty((n_chunks, n_tiles), np.int64)  # where chunk c starts writing in tile t
    total = 0
    for t in range(n_tiles):
        tile_start[t] = total
        for c in range(n_chunks):
            offsets[c, t] = total
            total += counts[c, t]
    tile_start[n_tiles] = total
    for c in range(n_chunks):  # where each chunk's slots start (splat-major order)
        chunk_entries[c + 1] += chunk_entries[c]
    splat_start = np.empty(n + 1, np.int64)  # filled by the placing pass: no serial prefix sum
    splat_start[n] = total
    narrow = depth_keys.itemsize == 4
    # Entries in index order inside each tile: packed words (32-bit keys) or pairs (64-bit)
    packed = np.empty(total if narrow else 0, np.uint64)
    raw_splat = np.empty(0 if narrow else total, np.int32)
    raw_slot = np.empty(0 if narrow else total, np.int32)
    slot_splat = np.empty(total, np.int32)
    for c in prange(n_chunks):
        _place_chunk(boxes, visible, depth_keys, min(n, c * chunk), min(n, (c + 1) * chunk),
                     n_tiles_x, chunk_entries[c], offsets[c], packed, raw_splat, raw_slot,
                     slot_splat, splat_start)
    tmp = np.empty(total if narrow else 0, np.uint64)
    entry_key = np.empty(0 if narrow else total, depth_keys.dtype)
    entry_splat = np.empty(total, np.int32)
    entry_slot = np.empty(total, np.int32)
    for t in prange(n_tiles):  # stable sort by depth: ties keep the index order
        _sort_tile(depth_keys, raw_splat, raw_slot, slot_splat, tile_start[t], tile_start[t + 1],
                   packed, tmp, entry_key, entry_splat, entry_slot)
    return tile_start, entry_splat, splat_start, slot_splat, entry_slot


@njit(**_OPTS)
def interleaved_tiles(n_tiles, n_threads):  # pragma: no cover - compiled
    """A tile order whose equal contiguous chunks (Numba's static schedule) hand each thread
    every n_threads-th tile, which balances busy and empty image regions."""
    order = np.empty(n_tiles, np.int64)
    j = 0
    for k in range(n_threads):
        for t in range(k, n_tiles, n_threads):
            order[j] = t
            j += 1
    return order
