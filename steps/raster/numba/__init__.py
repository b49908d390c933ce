"""The Numba CPU backend of :mod:`steps.raster`: culling, depth sort, tile binning, forward and
backward compositing, one module per kernel family.

- :mod:`.backend`: the autograd glue (``rasterize_numba``, ``phase_times``).
- :mod:`.projection`: activations, projection, culling and the per-splat table
  (``project_and_cull``), and the projection's chain rule for the backward.
- :mod:`.binning`: (tile, splat) entries grouped by tile and depth-sorted (``bin_tiles``,
  ``interleaved_tiles``).
- :mod:`.forward` / :mod:`.backward`: the tile loops (``forward_tiles``, ``backward_tiles``).
- :mod:`.sums`: per-splat sums of the per-entry outputs (``splat_gradients``, ``sum_stats``).
- :mod:`.tiles`: the per-pixel tile state and the per-splat setup shared by the two tile loops.
- :mod:`.common`: tile size, table and output layouts, compile options, the float32 falloff
  (``fexp``, ``falloff``), prefetch intrinsics.
- :mod:`.math`: the projection's vectorisable activations; :mod:`.simd`: explicit float vectors.

Layout. The image is cut into TILE_W x TILE_H tiles; every (tile, splat) pair whose cutoff box
touches the tile is an *entry*; entries are grouped by tile and sorted inside a tile front to back
by (depth, index), which is the order of a global stable depth sort (there is none: sorting
inside tiles needs no gather of the splat table).
A tile is composited by one thread, splat after splat, over the tile rows the splat's box covers
(clipped to the range of rows that still have unfinished pixels, updated every LIVE_CHECK entries).
Per-pixel state lives in flat per-tile arrays indexed q = row * TILE_W + column, so that the rows of
one splat form one contiguous run of q. The splat loops step through a run with explicit vectors
(:mod:`steps.raster.numba.simd`) of ROWS_PER_VECTOR tile rows: two rows (16 float32 lanes, one
AVX-512 register) where the machine has AVX-512, one row (8 lanes) elsewhere. A run is widened to
whole vectors. The extra row changes nothing: it lies outside the splat's box (no pixel there
passes the cut-off and alpha tests), or it is a row that the clipping left out because all its
pixels were finished (forward) or finished in front of the splat (backward).

Gradients are written once per entry (no two threads ever write the same place) and summed per
splat afterwards in a fixed order: results are deterministic and do not depend on the number of
threads. Entries that reached no pixel leave their slot unwritten (the sums skip them), which
saves a random store per such entry. Memory is O(entries + pixels): nothing is ever allocated per
(splat, pixel) pair. The backward walks each tile's entries back to front (see
:mod:`.backward`).

Vectorisation notes (checked with ``inspect_asm``): the projection, the boxes and the softmax are
left to LLVM's vectoriser; every loop over the pixels of a run (colour, depth and semantic
channels, forward and backward) uses explicit vectors, and so does every sum over pixels: an
auto-vectorised float reduction (the reassociation flag) once summed in a different order in a
freshly compiled kernel and in the same kernel loaded from Numba's cache. The auto-vectorised
loops index arrays with unsigned integers (a signed index costs a wrap-around select that stops
the vectoriser; the other kernels index unsigned too, for the selects alone), loops that should
vectorise are sequential functions called per chunk from a prange loop (a prange loop itself was
not vectorised), ``error_model="numpy"`` removes the division-by-zero exit, and every float
scalar keeps the array dtype (an int - float32 expression is float64 in Numba and halves the
vector width).
pip's Numba has no vector ``exp``:
float32 kernels use a polynomial (on scalars and vectors alike), float64 kernels (for checking)
``math.exp``. The colour and depth channels are fused into the splat loops; semantic channels get
their own loops. The splat loops are inlined into the tile loops, and the table rows of entries a
few steps ahead are prefetched.

Importing this package imports no kernel module (nor Numba); every kernel is compiled on first
call and cached next to its module (``cache=True``).
"""
