"""Numba flags in one place (after ``stumpy/config.py``).

``cache=True`` keeps warm start-up around 1-2 s instead of ~30 s of cold JIT. Each kernel is
its own Python function: never wrap one function as two dispatchers with ``cache=True``
(they share a cache entry; see FACTS.md). ``NUMBA_CACHE_DIR`` redirects the cache when the
package folder is read-only.
"""

from __future__ import annotations

NJIT_FLAGS = dict(cache=True, nogil=True, fastmath=False, boundscheck=False, error_model="numpy")
